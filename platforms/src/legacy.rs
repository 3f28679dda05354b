//! Simulated legacy systems: the platforms' own software that runs elementary actions
//! ([`rade_tst::LegacySystem`]), in virtual time, with faults.
//!
//! A simulated UAV ([`SimulatedUav`]) takes each action's duration from its own resource
//! model (a scenario's duration expressions, the carrier benchmark's legs), at the speed it
//! booked the action with; it keeps its position and the path it flew as `nalgebra` points.
//! Faults ([`Fault`], `--fault` on the command line): `slow:ACTION:F` makes every `ACTION`
//! take `F` times its model's duration (a head wind), which the UAV absorbs by flying
//! faster within its speed range when it can still end by its booked end, and otherwise
//! ends late ([`LeafRun::Late`]: the execution agent asks the mission's monitor whether
//! the delay can stand); `lose:PLATFORM@T` makes the platform stop answering from virtual
//! time `T` on. `disturb:SEED:SPREAD` (`--disturb SEED:SPREAD`) makes every action's
//! duration vary around its model's, by a factor in `1 ± SPREAD` drawn from the seed, the
//! platform and the node ([`disturbance`]): the same run every time, and actions that end
//! neither exactly when planned nor all late.

use std::sync::Arc;

use nalgebra::Point2;
use rade_tst::{LeafRun, LegacySystem, Node, PlatformModel};

use crate::scenario::Loaded;

/// A fault to simulate.
#[derive(Debug, Clone, PartialEq)]
pub enum Fault {
    /// `lose:PLATFORM@T`: the platform stops answering from virtual time `T`; with
    /// `--distributed` also `kill:PLATFORM@T` (its process gets SIGKILL then) and
    /// `pause:PLATFORM@T:S` (its process is stopped, SIGSTOP, for S seconds of wall time).
    Lose {
        platform: String,
        at: i64,
        how: Loss,
    },
    /// `slow:ACTION:F`: every `ACTION` takes `F` times its model's duration.
    Slow { action: String, factor: f64 },
    /// `disturb:SEED:SPREAD` (`--disturb SEED:SPREAD`): every action takes its model's
    /// duration times a factor in `1 - SPREAD ..= 1 + SPREAD` ([`disturbance`]).
    Disturb { seed: u64, spread: f64 },
}

/// The largest spread `disturb:` takes: an action never takes less than a tenth of its
/// model's duration.
pub const MAX_SPREAD: f64 = 0.9;

/// The factor `disturb:SEED:SPREAD` gives node `node` on platform `platform`: uniform in
/// `1 - spread ..= 1 + spread`, a function of the three alone (splitmix64 of the seed and
/// the names' FNV-1a hashes), so that every process, every thread and every rerun draws
/// the same one; exactly 1 for a spread of 0.
pub fn disturbance(seed: u64, spread: f64, platform: &str, node: &str) -> f64 {
    if spread == 0.0 {
        return 1.0;
    }
    fn fnv(s: &str) -> u64 {
        s.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
            (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
        })
    }
    fn mix(mut z: u64) -> u64 {
        z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    let h = mix(seed ^ mix(fnv(platform) ^ mix(fnv(node))));
    // 53 random bits as a number in [0, 1], then in [-1, 1].
    let u = (h >> 11) as f64 / ((1u64 << 53) - 1) as f64;
    1.0 + spread * (2.0 * u - 1.0)
}

/// How a lost platform goes.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Loss {
    /// It stops answering and beating (`lose:`), its process running on.
    #[default]
    Silent,
    /// Its process is killed (`kill:`, distributed only).
    Kill,
    /// Its process is stopped for this many seconds of wall time (`pause:`, distributed
    /// only), then goes on: the others have found it lost and fence it.
    Pause { seconds: f64 },
}

/// Why a fault's text is not one.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("fault {text:?}: {why} (expected lose:PLATFORM@T, kill:PLATFORM@T, pause:PLATFORM@T:S, slow:ACTION:F or disturb:SEED:SPREAD)")]
pub struct FaultError {
    pub text: String,
    pub why: String,
}

impl std::str::FromStr for Fault {
    type Err = FaultError;
    fn from_str(s: &str) -> Result<Fault, FaultError> {
        let err = |why: &str| FaultError {
            text: s.to_string(),
            why: why.to_string(),
        };
        let lost = [("lose:", 0), ("kill:", 1), ("pause:", 2)]
            .into_iter()
            .find_map(|(p, k)| s.strip_prefix(p).map(|r| (r, k)));
        if let Some((rest, kind)) = lost {
            let (platform, at) = rest.split_once('@').ok_or_else(|| err("no @T"))?;
            let (at, how) = match kind {
                0 => (at, Loss::Silent),
                1 => (at, Loss::Kill),
                _ => {
                    let (at, secs) = at.split_once(':').ok_or_else(|| err("no :S"))?;
                    let seconds: f64 = secs.parse().map_err(|_| err("S is not a number"))?;
                    if !seconds.is_finite() || !(0.01..=3600.0).contains(&seconds) {
                        return Err(err("S outside 0.01..3600 seconds"));
                    }
                    (at, Loss::Pause { seconds })
                }
            };
            let at: i64 = at.parse().map_err(|_| err("T is not an integer"))?;
            if platform.is_empty() || !(0..=rade_constraints::limits::MAX_TIME).contains(&at) {
                return Err(err("an empty platform, or T outside 0..2^40"));
            }
            return Ok(Fault::Lose {
                platform: platform.to_string(),
                at,
                how,
            });
        }
        if let Some(rest) = s.strip_prefix("slow:") {
            let (action, f) = rest.rsplit_once(':').ok_or_else(|| err("no :F"))?;
            let factor: f64 = f.parse().map_err(|_| err("F is not a number"))?;
            if action.is_empty() || !factor.is_finite() || !(1.0..=1000.0).contains(&factor) {
                return Err(err("an empty action, or F outside 1..1000"));
            }
            return Ok(Fault::Slow {
                action: action.to_string(),
                factor,
            });
        }
        if let Some(rest) = s.strip_prefix("disturb:") {
            let (seed, spread) = rest.split_once(':').ok_or_else(|| err("no :SPREAD"))?;
            let seed: u64 = seed
                .parse()
                .map_err(|_| err("SEED is not a whole number from 0 to 2^64-1"))?;
            let spread: f64 = spread.parse().map_err(|_| err("SPREAD is not a number"))?;
            if !spread.is_finite() || !(0.0..=MAX_SPREAD).contains(&spread) {
                return Err(err(&format!("SPREAD outside 0..{MAX_SPREAD}")));
            }
            return Ok(Fault::Disturb { seed, spread });
        }
        Err(err("unknown kind"))
    }
}

/// How a simulated UAV's durations come from its model.
enum Durations {
    /// A scenario: durations at any speed within the platform's range.
    Scenario(Arc<Loaded>),
    /// Any other model: the duration at the platform's one speed profile.
    Fixed(Arc<dyn PlatformModel + Send + Sync>),
}

/// A simulated UAV: its legacy system in virtual time.
pub struct SimulatedUav {
    durations: Durations,
    p: usize,
    slow: Vec<(String, f64)>,
    /// `disturb:` (seed, spread), if the run has one.
    disturb: Option<(u64, f64)>,
    /// Its platform's name (what `disturb:` draws from).
    name: String,
    lost: Option<i64>,
    position: Point2<f64>,
    path: Vec<Point2<f64>>,
    /// Every task it did, over all missions: where it is depends on them, not only on
    /// the current mission's.
    done: Vec<Node>,
}

impl std::fmt::Debug for SimulatedUav {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SimulatedUav")
            .field("p", &self.p)
            .field("position", &self.position)
            .finish()
    }
}

impl SimulatedUav {
    /// Platform `p` of a scenario, with the faults that concern it.
    pub fn of_scenario(loaded: Arc<Loaded>, p: usize, faults: &[Fault]) -> SimulatedUav {
        let start = loaded.scenario.platforms[p].start;
        let name = loaded.scenario.platforms[p].id.clone();
        let mut u = SimulatedUav::new(Durations::Scenario(loaded), p, &name, faults);
        u.position = Point2::new(start[0], start[1]);
        u.path = vec![u.position];
        u
    }

    /// Platform `p` of any model (the carrier benchmark's), with the faults that concern it.
    pub fn of_model(
        model: Arc<dyn PlatformModel + Send + Sync>,
        p: usize,
        faults: &[Fault],
    ) -> SimulatedUav {
        let name = model.name(p).to_string();
        SimulatedUav::new(Durations::Fixed(model), p, &name, faults)
    }

    fn new(durations: Durations, p: usize, name: &str, faults: &[Fault]) -> SimulatedUav {
        let mut slow = Vec::new();
        let mut lost = None;
        let mut disturb = None;
        for f in faults {
            match f {
                Fault::Slow { action, factor } => slow.push((action.clone(), *factor)),
                Fault::Disturb { seed, spread } => disturb = Some((*seed, *spread)),
                Fault::Lose { platform, at, .. } if platform == name => {
                    lost = Some(lost.map_or(*at, |l: i64| l.min(*at)))
                }
                Fault::Lose { .. } => {}
            }
        }
        SimulatedUav {
            durations,
            p,
            slow,
            disturb,
            name: name.to_string(),
            lost,
            position: Point2::origin(),
            path: Vec::new(),
            done: Vec::new(),
        }
    }

    /// Where the UAV is.
    pub fn position(&self) -> Point2<f64> {
        self.position
    }

    /// The points it flew through, from its start (scenario UAVs).
    pub fn path(&self) -> &[Point2<f64>] {
        &self.path
    }

    /// The factor on `node`'s model duration: its action's slowdowns times its
    /// disturbance.
    fn factor(&self, node: &Node) -> f64 {
        let slow: f64 = self
            .slow
            .iter()
            .filter(|(a, _)| a == node.kind())
            .map(|(_, f)| *f)
            .product();
        match self.disturb {
            Some((seed, spread)) => slow * disturbance(seed, spread, &self.name, &node.name),
            None => slow,
        }
    }
}

impl SimulatedUav {
    /// `node` was done: where the UAV is now, and its history.
    fn record(&mut self, node: &Node) {
        if let Durations::Scenario(loaded) = &self.durations {
            let mut h: Vec<&Node> = self.done.iter().collect();
            h.push(node);
            let [x, y] = loaded.position_after(self.p, &h);
            let next = Point2::new(x, y);
            if nalgebra::distance(&self.position, &next) > 0.0 {
                self.path.push(next);
            }
            self.position = next;
        }
        self.done.push(node.clone());
    }
}

/// `d` time steps slowed by `f`, rounded up.
fn slowed(d: i64, f: f64) -> i64 {
    if f == 1.0 {
        d
    } else {
        ((d as f64) * f).ceil() as i64
    }
}

impl LegacySystem for SimulatedUav {
    fn run(
        &mut self,
        node: &Node,
        _history: &[Node],
        start: i64,
        window: i64,
        planned: i64,
        booked: &[(String, String)],
    ) -> LeafRun {
        let f = self.factor(node);
        let hist: Vec<&Node> = self.done.iter().collect();
        let fail = |reason: String| LeafRun::Failed {
            at: start + window.max(0),
            reason,
        };
        let (took, parameters) = match &self.durations {
            Durations::Fixed(model) => {
                let d = slowed(model.duration(self.p, &hist, node).max(0), f);
                (d, booked.to_vec())
            }
            Durations::Scenario(loaded) => {
                let spec = &loaded.scenario.platforms[self.p];
                let max = spec.attributes.get("max_speed").copied();
                let var = booked.first().map(|(v, _)| v.clone());
                let booked_speed = booked
                    .first()
                    .and_then(|(_, v)| v.parse::<f64>().ok())
                    .or(max);
                let at = |v: Option<f64>| -> Option<i64> {
                    match v {
                        Some(v) => loaded.duration_at(self.p, &hist, node, v).ok(),
                        None => Some(loaded.duration(self.p, &hist, node)),
                    }
                    .map(|d| slowed(d, f))
                };
                let Some(d) = at(booked_speed) else {
                    return fail("its duration model cannot be evaluated".into());
                };
                match (var, max, booked_speed) {
                    (Some(var), Some(max), Some(v)) if d > window => {
                        // Fly faster, within range: the lowest whole speed that fits.
                        // Durations fall as the speed rises, so bisect (as the booking's
                        // `speed_for` does): a scan of every whole speed took seconds at a
                        // `max_speed` of 1e7, and the platform looked lost meanwhile.
                        let fits = |s: i64| at(Some(s as f64)).is_some_and(|d| d <= window);
                        let (mut lo, mut hi) =
                            ((v.floor() as i64).saturating_add(1), max.floor() as i64);
                        let faster = if lo > hi || !fits(hi) {
                            None
                        } else {
                            while lo < hi {
                                let mid = lo + (hi - lo) / 2;
                                if fits(mid) {
                                    hi = mid;
                                } else {
                                    lo = mid + 1;
                                }
                            }
                            Some(lo)
                        };
                        match faster {
                            Some(s) => {
                                (at(Some(s as f64)).unwrap_or(d), vec![(var, s.to_string())])
                            }
                            // Not even at its fastest: say how long that takes.
                            None => (at(Some(max)).unwrap_or(d), booked.to_vec()),
                        }
                    }
                    _ => (d, booked.to_vec()),
                }
            }
        };
        if took > window {
            // It ends late: whether that may stand is the mission monitor's call.
            return LeafRun::Late {
                end: start + took,
                reason: format!(
                    "it takes {took} at best (booked {planned}{}), {window} are left until its booked end",
                    match (f == 1.0, self.disturb) {
                        (true, _) => String::new(),
                        (false, None) => format!(", slowed {f}x"),
                        (false, Some(_)) => format!(", {f:.3}x its model"),
                    }
                ),
                parameters,
            };
        }
        // An action that holds (a relay keeping its position) lasts until its booked end.
        let took = match &self.durations {
            Durations::Scenario(loaded)
                if loaded
                    .scenario
                    .capabilities
                    .get(node.kind())
                    .is_some_and(|c| c.holds) =>
            {
                took.max(window)
            }
            _ => took,
        };
        self.record(node);
        LeafRun::Done {
            end: start + took,
            parameters,
        }
    }

    fn ran_late(&mut self, node: &Node) {
        self.record(node);
    }

    fn lost_at(&self) -> Option<i64> {
        self.lost
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn disturbances_are_reproducible_spread_both_ways_and_none_at_zero() {
        let draws: Vec<f64> = (0..400)
            .map(|k| disturbance(7, 0.2, "P1", &format!("tau{k}")))
            .collect();
        assert!(draws.iter().all(|g| (0.8..=1.2).contains(g)), "{draws:?}");
        let below = draws.iter().filter(|g| **g < 1.0).count();
        assert!((120..=280).contains(&below), "{below} of 400 below 1");
        assert_eq!(
            disturbance(7, 0.2, "P1", "tau3"),
            draws[3],
            "the same draw again"
        );
        assert_ne!(disturbance(8, 0.2, "P1", "tau3"), draws[3], "another seed");
        assert_ne!(
            disturbance(7, 0.2, "P2", "tau3"),
            draws[3],
            "another platform"
        );
        assert_eq!(disturbance(7, 0.0, "P1", "tau3"), 1.0);
    }

    #[test]
    fn faults_read_or_say_what_is_wrong() {
        assert_eq!(
            "lose:P1@50".parse::<Fault>(),
            Ok(Fault::Lose {
                platform: "P1".into(),
                at: 50,
                how: Loss::Silent,
            })
        );
        assert_eq!(
            "kill:P1@50".parse::<Fault>().map(|f| matches!(
                f,
                Fault::Lose {
                    how: Loss::Kill,
                    at: 50,
                    ..
                }
            )),
            Ok(true)
        );
        assert_eq!(
            "pause:P2@7:1.5".parse::<Fault>(),
            Ok(Fault::Lose {
                platform: "P2".into(),
                at: 7,
                how: Loss::Pause { seconds: 1.5 },
            })
        );
        for bad in [
            "pause:P2@7",
            "pause:P2@7:0",
            "pause:P2@7:x",
            "kill:P1",
            "pause:P1@x:1",
        ] {
            assert!(bad.parse::<Fault>().is_err(), "{bad}");
        }
        assert_eq!(
            "slow:flyto:1.5".parse::<Fault>(),
            Ok(Fault::Slow {
                action: "flyto".into(),
                factor: 1.5
            })
        );
        assert_eq!(
            "disturb:7:0.2".parse::<Fault>(),
            Ok(Fault::Disturb {
                seed: 7,
                spread: 0.2
            })
        );
        for bad in [
            "disturb:7",
            "disturb:-1:0.2",
            "disturb:x:0.2",
            "disturb:7:0.95",
            "disturb:7:-0.1",
            "disturb:7:nan",
        ] {
            let e = bad.parse::<Fault>().expect_err(bad);
            assert!(e.to_string().contains(bad), "{e}");
        }
        for bad in [
            "lose:P1",
            "lose:@3",
            "slow:flyto:0.5",
            "slow:x:nan",
            "fast:x:2",
            "lose:P@1e300",
        ] {
            let e = bad.parse::<Fault>().expect_err(bad);
            assert!(e.to_string().contains(bad), "{e}");
        }
    }
}
