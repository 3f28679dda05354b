//! A scenario's durations checked at load (issue 24), in time linear in its size: every
//! leaf's duration model evaluated once per kind of platform that can do it, so that a bad
//! model is an error now rather than in the middle of a search, and the scenario refused
//! if some allocation could have a time beyond [`MAX_TIME`] (in any allocation a task ends
//! no later than the sum of the durations of the tasks before it and its own, so the sum
//! over leaves of each one's longest duration bounds every time).
//!
//! The longest duration is bounded without trying every place a platform can be: a
//! platform is always at its start or where an action ended (a named place), so inside
//! the box that holds every start and every place, and `travel(X)` and `distance(X)` are
//! at most the distance from `X` to that box's farthest corner. The model is evaluated
//! over intervals with those two functions at `[0, farthest]` (exact arithmetic in
//! `i128`), which bounds it for any shape of expression; only a division by an interval
//! holding 0 falls back to evaluating at every start and place. The bound is a little
//! looser than the old check's (the corner, not the farthest place): a scenario within a
//! corner's flight of 2^40 steps may be refused that was taken before.
//!
//! Platforms alike in attributes and capabilities give the same bound and the same errors
//! (their starts are in the box), and leaves alike in action and arguments the same
//! duration, so each pair is evaluated once: the cost is that of reading the file plus
//! one evaluation per distinct (leaf, kind of platform), linear when leaves or platforms
//! repeat (as in the benchmark and the shipped scenarios), leaves x kinds at worst.

use std::collections::{BTreeMap, HashMap};

use rade_constraints::expr::{evaluate, Env, Expr, Op};
use rade_constraints::limits::MAX_TIME;
use rade_tst::{Node, Task};

use super::{Loaded, ScenarioError, StateEnv};

/// Checks `loaded`'s durations (see the module doc).
pub(crate) fn check(loaded: &Loaded) -> Result<(), ScenarioError> {
    let s = &loaded.scenario;
    let leaves: Vec<&Node> = loaded
        .tst
        .walk()
        .into_iter()
        .filter(|n| n.is_leaf())
        .collect();
    let (positions, corners) = map_box(loaded);
    // One platform of each kind (attributes and capabilities alike).
    let mut kinds: BTreeMap<String, usize> = BTreeMap::new();
    for (p, spec) in s.platforms.iter().enumerate() {
        let mut caps = spec.capabilities.clone();
        caps.sort();
        let attrs: Vec<(&String, u64)> = spec
            .attributes
            .iter()
            .map(|(k, v)| (k, v.to_bits()))
            .collect();
        kinds.entry(format!("{caps:?}{attrs:?}")).or_insert(p);
    }
    let kinds: Vec<usize> = kinds.into_values().collect();
    let mut longest: HashMap<(String, usize), i64> = HashMap::new();
    let mut total: i64 = 0;
    for n in &leaves {
        let Task::Action {
            name: action, args, ..
        } = &n.task
        else {
            continue;
        };
        let signature = format!("{action}{args:?}");
        let mut worst = 0;
        for &p in &kinds {
            if !loaded.can(p, n) {
                continue;
            }
            let d = match longest.get(&(signature.clone(), p)) {
                Some(&d) => d,
                None => {
                    let d = longest_of(loaded, p, n, &corners, &positions)?;
                    longest.insert((signature.clone(), p), d);
                    d
                }
            };
            worst = worst.max(d);
        }
        total = total.saturating_add(worst);
        if total > MAX_TIME {
            return Err(ScenarioError::Limits(format!(
                "the schedules of this scenario could reach {total} time steps (the sum of \
                 each action's longest duration, up to node {}), beyond rade's limit of \
                 {MAX_TIME} (2^40)",
                n.name
            )));
        }
    }
    Ok(())
}

/// Every position a platform can be at (each start and each place), and the corners of the
/// box that holds them.
fn map_box(loaded: &Loaded) -> (Vec<[f64; 2]>, [[f64; 2]; 4]) {
    let s = &loaded.scenario;
    let mut positions: Vec<[f64; 2]> = s.platforms.iter().map(|p| p.start).collect();
    positions.extend(s.places.values().map(|p| p.at));
    let (lo, hi) = positions.iter().fold(
        ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]),
        |(lo, hi), p| {
            (
                [lo[0].min(p[0]), lo[1].min(p[1])],
                [hi[0].max(p[0]), hi[1].max(p[1])],
            )
        },
    );
    (positions, [lo, [lo[0], hi[1]], [hi[0], lo[1]], hi])
}

/// The longest `n` can take on platform `p` (or any platform of its kind) from anywhere
/// in the box, at least its duration from `p`'s start, which is evaluated for real so that
/// the model's errors are found.
fn longest_of(
    loaded: &Loaded,
    p: usize,
    n: &Node,
    corners: &[[f64; 2]; 4],
    positions: &[[f64; 2]],
) -> Result<i64, ScenarioError> {
    let spec = &loaded.scenario.platforms[p];
    let model_error = |at: [f64; 2], reason: String| ScenarioError::Model {
        context: format!(
            "node {} on {}, starting at [{}, {}]",
            n.name, spec.id, at[0], at[1]
        ),
        reason,
    };
    let from_start = loaded
        .duration_from(p, spec.start, n)
        .map_err(|r| model_error(spec.start, r))?;
    let Some(expr) = loaded.durations.get(n.kind()) else {
        return Ok(from_start);
    };
    let (args, numbers) = loaded.bindings(n);
    let env = StateEnv {
        loaded,
        platform: spec,
        pos: spec.start,
        args,
        numbers,
    };
    let bound = Bounds { env: &env, corners };
    match bound.of(expr) {
        Some((_, hi)) => Ok(i64::try_from(hi.max(0)).unwrap_or(i64::MAX).max(from_start)),
        // A division the intervals cannot bound: every position for real.
        None => {
            let mut worst = from_start;
            for &at in positions {
                let d = loaded
                    .duration_from(p, at, n)
                    .map_err(|r| model_error(at, r))?;
                worst = worst.max(d);
            }
            Ok(worst)
        }
    }
}

/// Interval evaluation of a duration model with the platform anywhere in the box.
struct Bounds<'a> {
    env: &'a StateEnv<'a>,
    corners: &'a [[f64; 2]; 4],
}

/// Values past this are beyond any limit: the intervals stop growing there, so that no
/// product can overflow `i128`.
const CAP: i128 = 1 << 80;

impl Bounds<'_> {
    /// `[lo, hi]` holding every value of `e` over the box, or `None` if a division's
    /// divisor may be 0 or a name is unknown.
    fn of(&self, e: &Expr) -> Option<(i128, i128)> {
        let clamp = |(a, b): (i128, i128)| (a.clamp(-CAP, CAP), b.clamp(-CAP, CAP));
        Some(clamp(match e {
            Expr::Num(x) => (i128::from(*x), i128::from(*x)),
            Expr::Name(n) => {
                let v = i128::from(self.env.constant(n)?);
                (v, v)
            }
            Expr::Neg(a) => {
                let (lo, hi) = self.of(a)?;
                (-hi, -lo)
            }
            Expr::Bin(op, a, b) => {
                let (a, b) = (self.of(a)?, self.of(b)?);
                match op {
                    Op::Add => (a.0 + b.0, a.1 + b.1),
                    Op::Sub => (a.0 - b.1, a.1 - b.0),
                    Op::Mul => corners_of(a, b, |x, y| Some(x * y))?,
                    Op::Div if b.0 <= 0 && b.1 >= 0 => return None,
                    // Either rounding of the quotient: one step of slack each way.
                    Op::Div => {
                        let (lo, hi) = corners_of(a, b, |x, y| x.checked_div(y))?;
                        (lo - 1, hi + 1)
                    }
                }
            }
            Expr::Call(name, args) => match (name.as_str(), args.as_slice()) {
                ("travel" | "distance", [Expr::Name(place)]) => {
                    let place = self.env.args.get(place).unwrap_or(place);
                    let at = self.env.loaded.scenario.places.get(place)?.at;
                    let far = self
                        .corners
                        .iter()
                        .map(|c| (c[0] - at[0]).hypot(c[1] - at[1]))
                        .fold(0.0, f64::max);
                    let far = if name == "travel" {
                        far / self.env.platform.attributes.get("max_speed").copied()?
                    } else {
                        far
                    };
                    let far = far.ceil();
                    if !far.is_finite() || far < 0.0 {
                        return None;
                    }
                    (0, (far as i128).saturating_add(1))
                }
                // Anything else does not depend on where the platform is.
                _ => {
                    let v = i128::from(evaluate(e, self.env).ok()?);
                    (v, v)
                }
            },
        }))
    }
}

/// The least and greatest of `f` over the corners of two intervals.
fn corners_of(
    a: (i128, i128),
    b: (i128, i128),
    f: impl Fn(i128, i128) -> Option<i128>,
) -> Option<(i128, i128)> {
    let v = [f(a.0, b.0)?, f(a.0, b.1)?, f(a.1, b.0)?, f(a.1, b.1)?];
    Some((*v.iter().min()?, *v.iter().max()?))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;

    /// The bound is a bound: for every shipped scenario, every leaf, capable platform and
    /// position a platform can be at, the real duration is at most the interval's.
    #[test]
    fn the_interval_bound_covers_every_real_duration() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/data/scenarios");
        let mut checked = 0;
        for f in std::fs::read_dir(dir).expect("reads") {
            let text = std::fs::read_to_string(f.expect("entry").path()).expect("reads");
            let loaded = Scenario::load_planned(&text).expect("loads");
            let s = &loaded.scenario;
            let (positions, corners) = map_box(&loaded);
            for n in loaded.tst.walk().into_iter().filter(|n| n.is_leaf()) {
                for p in 0..s.platforms.len() {
                    if !loaded.can(p, n) {
                        continue;
                    }
                    let bound = longest_of(&loaded, p, n, &corners, &[]).expect("a bound");
                    for &at in &positions {
                        let d = loaded.duration_from(p, at, n).expect("evaluates");
                        assert!(d <= bound, "{}: {d} > {bound}", n.name);
                        checked += 1;
                    }
                }
            }
        }
        assert!(checked > 100, "{checked}");
    }

    /// A model whose value falls with the distance (`1000 - travel(Area)`) is bounded by
    /// its value at the target, one that falls then rises by its value at either end.
    #[test]
    fn falling_and_dividing_models_are_bounded_too() {
        let text = |duration: &str| {
            format!(
                r#"{{"format": "rade-scenario/1", "name": "t",
                  "places": {{"A": {{"at": [1000, 0]}}}},
                  "platforms": [{{"id": "U", "start": [0, 0],
                    "attributes": {{"max_speed": 10, "k": 0}}, "capabilities": ["go"]}}],
                  "capabilities": {{"go": {{"params": ["TS", "TE", "Dest"],
                    "duration": "{duration}", "ends_at": "Dest"}}}},
                  "tst": "g(TS, TE) = go(TS, TE, A)"}}"#
            )
        };
        for (duration, at_least) in [
            ("1000 - travel(Dest)", 1000),
            ("(travel(Dest) - 50) * (travel(Dest) - 50)", 2500),
        ] {
            let loaded = Scenario::load(&text(duration)).expect("loads");
            let n = &loaded.tst;
            let corners = [[0.0, 0.0], [0.0, 0.0], [1000.0, 0.0], [1000.0, 0.0]];
            let positions = [[0.0, 0.0], [1000.0, 0.0]];
            let bound = longest_of(&loaded, 0, n, &corners, &positions).expect("a bound");
            assert!(bound >= at_least, "{duration}: {bound}");
        }
    }
}
