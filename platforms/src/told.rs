//! What a delegator knows of other platforms: only what they publish ([`TeamKnowledge`]).
//!
//! A resource agent registers its capabilities in the DF and, as service properties, the
//! specification its platform chooses to share ([`rade_tst::PlatformModel::published`]).
//! A delegator combines those descriptions with the mission's map, which every platform is
//! told (the carrier benchmark's patterns, a scenario's places and capability models), into
//! the model its search uses. A platform that publishes everything is modelled exactly, as
//! the instance file would; one that publishes less (no speeds, no start) is modelled by
//! lower bounds: an unknown speed makes its legs take no time, an unknown start makes the
//! first empty leg free. Bounds and rankings built on them are then weaker, never wrong;
//! [`rade_tst::PlatformModel::exact`] says which platforms are so modelled, and the bids
//! and the platforms' own constraints (the DisCSP check) say what they really take.
//! Published numbers that are not finite, not positive (speeds) or whose legs would pass
//! [`MAX_TIME`] are treated as not published.

use std::sync::Arc;

use rade_constraints::limits::MAX_TIME;
use rade_tst::{Node, PlatformModel, Published, TeamKnowledge};

use crate::carrier::{job_index, travel, Action, Instance, Job, Pos, COORDINATE};
use crate::scenario::{Loaded, PlatformSpec};

/// The carrier benchmark's map (constants and patterns), to model the platforms that
/// publish their specification from.
#[derive(Debug, Clone)]
pub struct CarrierKnowledge {
    map: Instance,
}

impl CarrierKnowledge {
    /// The knowledge of `instance`'s map; its platforms are not read.
    pub fn new(instance: &Instance) -> Self {
        let mut map = instance.clone();
        map.platforms.clear();
        CarrierKnowledge { map }
    }
}

impl TeamKnowledge for CarrierKnowledge {
    fn team(&self, published: &[Published]) -> Arc<dyn PlatformModel> {
        Arc::new(Told::new(&self.map, published))
    }
}

/// One platform as a delegator knows it.
#[derive(Debug, Clone)]
struct Known {
    name: String,
    capabilities: Vec<String>,
    start: Option<Pos>,
    speed_empty: Option<f64>,
    speed_box: Option<f64>,
    speed_carrier: Option<f64>,
    /// The history depth it published (`history-depth`), if any.
    depth: Option<usize>,
    /// When it is free (`free-from`; 0 if it did not say).
    free: i64,
}

impl Known {
    fn of(p: &Published) -> Known {
        let number = |k: &str| {
            p.property(k)
                .and_then(|v| v.trim().parse::<f64>().ok())
                .filter(|v| v.is_finite())
        };
        let speed = |k: &str| number(k).filter(|v| *v > 0.0);
        Known {
            name: p.platform.clone(),
            capabilities: p.capabilities.clone(),
            start: number("start-x")
                .zip(number("start-y"))
                .map(|(x, y)| [x, y]),
            speed_empty: speed("speed-empty"),
            speed_box: speed("speed-box"),
            speed_carrier: speed("speed-carrier"),
            depth: p
                .property("history-depth")
                .and_then(|v| v.trim().parse().ok()),
            free: free_from(p),
        }
    }

    fn exact(&self) -> bool {
        self.start.is_some()
            && self.speed_empty.is_some()
            && self.speed_box.is_some()
            && self.speed_carrier.is_some()
    }
}

/// The carrier team as a delegator knows it: the map, and each platform as it published
/// itself.
#[derive(Debug, Clone)]
pub struct Told {
    map: Instance,
    jobs: Vec<Job>,
    platforms: Vec<Known>,
}

/// When a platform said it is free (`free-from`, a time in `0..=MAX_TIME`; otherwise 0, the
/// lower bound).
fn free_from(p: &Published) -> i64 {
    p.property("free-from")
        .and_then(|v| v.trim().parse::<i64>().ok())
        .filter(|t| (0..=MAX_TIME).contains(t))
        .unwrap_or(0)
}

/// A leg's time, or 0 (a lower bound) when the speed is not known; never past
/// [`MAX_TIME`].
fn leg(a: Pos, b: Pos, v: Option<f64>) -> i64 {
    v.map_or(0, |v| travel(a, b, v).clamp(0, MAX_TIME))
}

impl Told {
    /// The model of `published` over `map`'s patterns and constants.
    pub fn new(map: &Instance, published: &[Published]) -> Told {
        let mut platforms: Vec<Known> = published.iter().map(Known::of).collect();
        // A speed whose longest leg on this map would pass MAX_TIME is as good as unknown.
        // No leg is longer than the diagonal of the box around every place (one pass, not
        // every pair: this runs on every DF notification).
        let places: Vec<Pos> = map
            .patterns
            .iter()
            .flat_map(|p| {
                p.boxes
                    .iter()
                    .chain(&p.survivors)
                    .copied()
                    .chain([p.carrier, p.destination])
            })
            .collect();
        for k in &mut platforms {
            let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
            for at in places.iter().chain(k.start.as_ref()) {
                for d in 0..2 {
                    lo[d] = lo[d].min(at[d]);
                    hi[d] = hi[d].max(at[d]);
                }
            }
            let longest = if lo[0] <= hi[0] {
                (hi[0] - lo[0]).hypot(hi[1] - lo[1])
            } else {
                0.0
            };
            for v in [&mut k.speed_empty, &mut k.speed_box, &mut k.speed_carrier] {
                if v.is_some_and(|s| longest / s > (MAX_TIME / 4) as f64) {
                    *v = None;
                }
            }
        }
        Told {
            jobs: map.jobs(),
            map: map.clone(),
            platforms,
        }
    }

    fn job(&self, node: &Node) -> Option<&Job> {
        self.jobs.get(job_index(node)?)
    }

    fn work(&self, p: usize, job: &Job) -> i64 {
        let k = &self.platforms[p];
        let c = &self.map.constants;
        match job.action {
            Action::FlyCarrier => c.attach_time + leg(job.from, job.to, k.speed_carrier),
            _ => c.load_time + leg(job.from, job.to, k.speed_box),
        }
    }

    /// Where `p` is after `history`, if known.
    fn position(&self, p: usize, history: &[&Node]) -> Option<Pos> {
        match history.last() {
            Some(n) => self.job(n).map(|j| j.to),
            None => self.platforms[p].start,
        }
    }

    fn from(&self, p: usize, pos: Option<Pos>, job: &Job) -> i64 {
        let empty = pos.map_or(0, |at| leg(at, job.go, self.platforms[p].speed_empty));
        (empty + self.work(p, job)).min(MAX_TIME)
    }
}

impl PlatformModel for Told {
    fn platforms(&self) -> usize {
        self.platforms.len()
    }
    fn name(&self, p: usize) -> &str {
        &self.platforms[p].name
    }
    fn capabilities(&self, p: usize) -> Vec<String> {
        self.platforms[p].capabilities.clone()
    }
    fn capable(&self, p: usize, node: &Node) -> bool {
        let has = |c: &str| self.platforms[p].capabilities.iter().any(|x| x == c);
        match self.job(node) {
            Some(j) => has(j.action.name()),
            None if node.is_leaf() => false,
            None => has(COORDINATE),
        }
    }
    fn duration(&self, p: usize, history: &[&Node], node: &Node) -> i64 {
        let Some(job) = self.job(node) else { return 0 };
        self.from(p, self.position(p, history), job)
    }
    fn min_duration(&self, node: &Node) -> i64 {
        let Some(job) = self.job(node) else { return 0 };
        (0..self.platforms.len())
            .filter(|&p| self.capable(p, node))
            .map(|p| {
                // Before any job a platform is at its start or where some job ends.
                let ends = self.jobs.iter().map(|q| Some(q.to));
                std::iter::once(self.platforms[p].start)
                    .chain(ends)
                    .map(|at| self.from(p, at, job))
                    .min()
                    .unwrap_or(0)
            })
            .min()
            .unwrap_or(0)
    }
    fn exclusive(&self, node: &Node) -> bool {
        self.job(node).is_some()
    }
    fn duration_after(&self, p: usize, prev: &Node, node: &Node) -> Option<i64> {
        Some(self.duration(p, &[prev], node))
    }
    fn state_key(&self, p: usize, history: &[&Node]) -> Option<[u64; 2]> {
        // The real platform's durations depend only on where it is, known or not; an
        // unknown start is a state of its own.
        Some(match self.position(p, history) {
            Some(pos) => [pos[0].to_bits(), pos[1].to_bits()],
            None => [u64::MAX, p as u64],
        })
    }
    fn interchangeable(&self, p: usize) -> Option<u64> {
        use std::hash::{Hash, Hasher};
        let k = &self.platforms[p];
        let speeds = [k.speed_empty?, k.speed_box?, k.speed_carrier?];
        let mut h = std::collections::hash_map::DefaultHasher::new();
        speeds.map(f64::to_bits).hash(&mut h);
        [Action::LoadBox, Action::FlyCarrier, Action::UnloadBox]
            .map(|a| k.capabilities.iter().any(|c| c == a.name()))
            .hash(&mut h);
        Some(h.finish())
    }
    fn exact(&self, p: usize) -> bool {
        self.platforms[p].exact()
    }
    fn release(&self, p: usize) -> i64 {
        self.platforms[p].free
    }
    fn history_depth(&self, p: usize) -> Option<usize> {
        self.platforms[p].depth
    }
}

/// A scenario's map (places, resource models), to model the platforms that publish their
/// specification from.
#[derive(Debug, Clone)]
pub struct ScenarioKnowledge {
    base: Loaded,
}

impl ScenarioKnowledge {
    /// The knowledge of `loaded`'s map; its platforms are not read.
    pub fn new(loaded: &Loaded) -> Self {
        ScenarioKnowledge {
            base: loaded.clone(),
        }
    }
}

/// A platform's specification as it published it, if it published all of it.
fn scenario_spec(p: &Published) -> Option<PlatformSpec> {
    let number = |k: &str| {
        p.property(k)
            .and_then(|v| v.trim().parse::<f64>().ok())
            .filter(|v| v.is_finite())
    };
    let mut attributes = std::collections::BTreeMap::new();
    for name in p
        .property("attributes")?
        .split(',')
        .filter(|n| !n.is_empty())
    {
        attributes.insert(name.to_string(), number(&format!("attr-{name}"))?);
    }
    Some(PlatformSpec {
        id: p.platform.clone(),
        start: [number("start-x")?, number("start-y")?],
        attributes,
        capabilities: p.capabilities.clone(),
        // A platform keeps its private bookings to itself.
        private_bookings: Vec::new(),
    })
}

impl TeamKnowledge for ScenarioKnowledge {
    fn team(&self, published: &[Published]) -> Arc<dyn PlatformModel> {
        let specs: Vec<Option<PlatformSpec>> = published.iter().map(scenario_spec).collect();
        // A specification the scenario's checks refuse (a hostile number) is as good as none.
        let usable: Vec<Option<PlatformSpec>> = specs
            .into_iter()
            .map(|s| s.filter(|s| self.base.with_platforms(vec![s.clone()]).is_ok()))
            .collect();
        let mut index = Vec::with_capacity(usable.len());
        let mut exact = Vec::new();
        for s in &usable {
            index.push(s.as_ref().map(|_| exact.len()));
            if let Some(s) = s {
                exact.push(s.clone());
            }
        }
        let loaded = if exact.is_empty() {
            None
        } else {
            self.base.with_platforms(exact).ok()
        };
        if loaded.is_none() {
            index.iter_mut().for_each(|i| *i = None);
        }
        Arc::new(ToldScenario {
            base: self.base.clone(),
            published: published.to_vec(),
            loaded,
            index,
        })
    }
}

/// A scenario team as a delegator knows it.
#[derive(Debug, Clone)]
pub struct ToldScenario {
    base: Loaded,
    published: Vec<Published>,
    /// The platforms that published their whole specification, as a scenario.
    loaded: Option<Loaded>,
    /// Each platform's index in `loaded`, if it is there.
    index: Vec<Option<usize>>,
}

impl ToldScenario {
    fn known(&self, p: usize) -> Option<(&Loaded, usize)> {
        Some((self.loaded.as_ref()?, self.index[p]?))
    }
}

impl PlatformModel for ToldScenario {
    fn platforms(&self) -> usize {
        self.published.len()
    }
    fn name(&self, p: usize) -> &str {
        &self.published[p].platform
    }
    fn capabilities(&self, p: usize) -> Vec<String> {
        self.published[p].capabilities.clone()
    }
    fn capable(&self, p: usize, node: &Node) -> bool {
        let kind = if node.is_leaf() {
            node.kind()
        } else {
            COORDINATE
        };
        self.published[p].capabilities.iter().any(|c| c == kind)
    }
    fn duration(&self, p: usize, history: &[&Node], node: &Node) -> i64 {
        match self.known(p) {
            Some((l, i)) => l.duration(i, history, node),
            None => 0,
        }
    }
    fn min_duration(&self, _node: &Node) -> i64 {
        0
    }
    fn exclusive(&self, node: &Node) -> bool {
        self.base.exclusive(node)
    }
    fn duration_after(&self, p: usize, prev: &Node, node: &Node) -> Option<i64> {
        let (l, i) = self.known(p)?;
        l.duration_after(i, prev, node)
    }
    fn state_key(&self, p: usize, history: &[&Node]) -> Option<[u64; 2]> {
        if let Some((l, i)) = self.known(p) {
            return l.state_key(i, history);
        }
        // The real platform's durations depend on where it is: the last place it went to,
        // or its start, unknown here but the same for every empty history.
        Some(
            match history.iter().rev().find_map(|n| self.base.end_place(n)) {
                Some(at) => [at[0].to_bits(), at[1].to_bits()],
                None => [u64::MAX, p as u64],
            },
        )
    }
    fn interchangeable(&self, p: usize) -> Option<u64> {
        let (l, i) = self.known(p)?;
        l.interchangeable(i)
    }
    fn exact(&self, p: usize) -> bool {
        self.known(p).is_some()
    }
    fn release(&self, p: usize) -> i64 {
        free_from(&self.published[p])
    }
    fn history_depth(&self, p: usize) -> Option<usize> {
        self.published[p]
            .property("history-depth")
            .and_then(|v| v.trim().parse().ok())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::carrier::{canonical, spec_properties, Model};

    fn published(i: &Instance, p: usize, spec: bool) -> Published {
        let pl = &i.platforms[p];
        Published {
            platform: pl.id.clone(),
            capabilities: pl.capabilities.clone(),
            properties: if spec {
                spec_properties(pl)
            } else {
                Vec::new()
            },
        }
    }

    #[test]
    fn a_fully_published_team_is_the_instance() {
        let i = canonical(2, 3);
        let full: Vec<Published> = (0..3).map(|p| published(&i, p, true)).collect();
        let told = Told::new(&i, &full);
        let model = Model::new(&i);
        let tst = i.tst();
        let leaves: Vec<&Node> = tst.walk().into_iter().filter(|n| n.is_leaf()).collect();
        for p in 0..3 {
            assert!(told.exact(p));
            assert_eq!(told.interchangeable(p), model.interchangeable(p));
            for (k, n) in leaves.iter().enumerate() {
                assert_eq!(told.duration(p, &[], n), model.duration(p, &[], n));
                let before = &leaves[..k];
                assert_eq!(told.duration(p, before, n), model.duration(p, before, n));
                assert_eq!(told.state_key(p, before), model.state_key(p, before));
            }
        }
        for n in tst.walk() {
            assert_eq!(told.min_duration(n), model.min_duration(n), "{}", n.name);
            for p in 0..3 {
                assert_eq!(told.capable(p, n), model.capable(p, n));
            }
        }
    }

    #[test]
    fn publishing_less_gives_lower_bounds() {
        let i = canonical(2, 2);
        let mut some = vec![published(&i, 0, true), published(&i, 1, false)];
        // A hostile number is as good as none.
        some[0].properties.retain(|(k, _)| k != "speed-box");
        some[0].properties.push(("speed-box".into(), "NaN".into()));
        let told = Told::new(&i, &some);
        let model = Model::new(&i);
        assert!(!told.exact(0) && !told.exact(1));
        assert_eq!(told.interchangeable(1), None);
        let tst = i.tst();
        let leaves: Vec<&Node> = tst.walk().into_iter().filter(|n| n.is_leaf()).collect();
        for p in 0..2 {
            for (k, n) in leaves.iter().enumerate() {
                let before = &leaves[..k];
                assert!(told.duration(p, before, n) <= model.duration(p, before, n));
                assert!(told.min_duration(n) <= model.min_duration(n));
            }
        }
        // Only the fixed times are left of an unpublished platform's first task.
        assert_eq!(told.duration(1, &[], leaves[0]), i.constants.load_time);
        let tiny = Published {
            properties: vec![("speed-empty".into(), "1e-300".into())],
            ..published(&i, 0, true)
        };
        let told = Told::new(&i, &[tiny]);
        assert!(told.duration(0, &[], leaves[0]) <= MAX_TIME);
    }
}
