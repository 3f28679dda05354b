//! The carrier-pattern benchmark of thesis chapter 7, as `../shared/benchmarks/carrier`
//! makes it exact: the instance format (`carrier-benchmark/1`), the canonical generator for
//! any `Cx-Py`, the TST of `Cx`, and the platforms' resource models (minimum durations).

use serde::{Deserialize, Serialize};

use rade_tst::{Arg, Node, Task};

/// A point in the plane, in metres.
pub type Pos = [f64; 2];

/// The format tag of instance files.
pub const FORMAT: &str = "carrier-benchmark/1";

/// Serialises integral floats as integers, as the canonical files are written.
mod numbers {
    use serde::ser::SerializeSeq;
    use serde::Serializer;

    fn one<S: Serializer>(v: f64, s: S) -> Result<S::Ok, S::Error> {
        if v.fract() == 0.0 && v.abs() < 9.0e15 {
            s.serialize_i64(v as i64)
        } else {
            s.serialize_f64(v)
        }
    }

    struct N(f64);
    impl serde::Serialize for N {
        fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            one(self.0, s)
        }
    }

    pub fn num<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        one(*v, s)
    }

    pub fn pos<S: Serializer>(p: &[f64; 2], s: S) -> Result<S::Ok, S::Error> {
        let mut seq = s.serialize_seq(Some(2))?;
        seq.serialize_element(&N(p[0]))?;
        seq.serialize_element(&N(p[1]))?;
        seq.end()
    }

    pub fn positions<S: Serializer>(ps: &[[f64; 2]], s: S) -> Result<S::Ok, S::Error> {
        struct P<'a>(&'a [f64; 2]);
        impl serde::Serialize for P<'_> {
            fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                pos(self.0, s)
            }
        }
        let mut seq = s.serialize_seq(Some(ps.len()))?;
        for p in ps {
            seq.serialize_element(&P(p))?;
        }
        seq.end()
    }
}

/// Timing constants.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Constants {
    pub load_time: i64,
    pub attach_time: i64,
}

/// One UAV.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Platform {
    pub id: String,
    #[serde(serialize_with = "numbers::pos")]
    pub start: Pos,
    #[serde(serialize_with = "numbers::num")]
    pub speed_empty: f64,
    #[serde(serialize_with = "numbers::num")]
    pub speed_box: f64,
    #[serde(serialize_with = "numbers::num")]
    pub speed_carrier: f64,
    pub capabilities: Vec<String>,
}

/// One carrier pattern: four boxes to load into a carrier, the carrier to fly to its
/// destination, four boxes to deliver to survivors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Pattern {
    #[serde(serialize_with = "numbers::pos")]
    pub carrier: Pos,
    #[serde(serialize_with = "numbers::pos")]
    pub destination: Pos,
    #[serde(serialize_with = "numbers::positions")]
    pub boxes: Vec<Pos>,
    #[serde(serialize_with = "numbers::positions")]
    pub survivors: Vec<Pos>,
}

/// A benchmark instance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Instance {
    pub format: String,
    pub name: String,
    pub constants: Constants,
    pub platforms: Vec<Platform>,
    pub patterns: Vec<Pattern>,
    pub bound: Option<i64>,
}

/// Why an instance file was rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum InstanceError {
    #[error("not JSON of the carrier-benchmark/1 format: {0}")]
    Json(String),
    #[error("format is {0:?}, expected \"carrier-benchmark/1\"")]
    Format(String),
    #[error("platform {platform}: {what}")]
    Platform { platform: String, what: String },
    #[error("pattern {pattern}: {what}")]
    Pattern { pattern: usize, what: String },
    #[error("{0}")]
    Limits(String),
    #[error("{0}")]
    Other(String),
}

/// The elementary actions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Action {
    #[serde(rename = "load-box")]
    LoadBox,
    #[serde(rename = "fly-carrier")]
    FlyCarrier,
    #[serde(rename = "unload-box")]
    UnloadBox,
}

impl Action {
    /// The capability name.
    pub fn name(self) -> &'static str {
        match self {
            Action::LoadBox => "load-box",
            Action::FlyCarrier => "fly-carrier",
            Action::UnloadBox => "unload-box",
        }
    }

    /// The sequence phase of the pattern it belongs to.
    pub fn phase(self) -> usize {
        match self {
            Action::LoadBox => 0,
            Action::FlyCarrier => 1,
            Action::UnloadBox => 2,
        }
    }
}

/// The capability composite nodes need.
pub const COORDINATE: &str = "coordinate";

/// One elementary task of an instance, in depth-first order.
#[derive(Debug, Clone, PartialEq)]
pub struct Job {
    pub action: Action,
    pub pattern: usize,
    /// The box (0..3); 0 for fly-carrier.
    pub index: usize,
    /// Where the platform must fly empty first.
    pub go: Pos,
    /// The loaded leg, from and to.
    pub from: Pos,
    pub to: Pos,
}

/// `ceil(|a - b| / v)`, rounded as the benchmark README says. Exact for a validated
/// instance, whose every travel time is below [`rade_constraints::limits::MAX_TIME`]
/// ([`Instance::validate`] checks the worst case).
pub fn travel(a: Pos, b: Pos, v: f64) -> i64 {
    ((a[0] - b[0]).hypot(a[1] - b[1]) / v - 1e-9).ceil() as i64
}

impl Instance {
    /// Reads and validates an instance.
    pub fn from_json(text: &str) -> Result<Instance, InstanceError> {
        let inst: Instance =
            serde_json::from_str(text).map_err(|e| InstanceError::Json(e.to_string()))?;
        inst.validate()?;
        Ok(inst)
    }

    /// The JSON form.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// Checks what the format requires beyond its shape.
    pub fn validate(&self) -> Result<(), InstanceError> {
        if self.format != FORMAT {
            return Err(InstanceError::Format(self.format.clone()));
        }
        if self.platforms.is_empty() {
            return Err(InstanceError::Other("no platforms".into()));
        }
        if self.patterns.is_empty() {
            // Its TST would have nothing to do: every command would fail far from the cause
            // (the agents on an empty TST text, pumpkin on an empty makespan).
            return Err(InstanceError::Other("no carrier patterns".into()));
        }
        crate::ids::check_ids(self.platforms.iter().map(|p| p.id.as_str()))
            .map_err(|(platform, what)| InstanceError::Platform { platform, what })?;
        for p in &self.platforms {
            for (name, v) in [
                ("speed_empty", p.speed_empty),
                ("speed_box", p.speed_box),
                ("speed_carrier", p.speed_carrier),
            ] {
                if !(v.is_finite() && v > 0.0) {
                    return Err(InstanceError::Platform {
                        platform: p.id.clone(),
                        what: format!("{name} must be a positive number, not {v}"),
                    });
                }
            }
            if !p.start.iter().all(|c| c.is_finite()) {
                return Err(InstanceError::Platform {
                    platform: p.id.clone(),
                    what: "start is not a finite point".into(),
                });
            }
        }
        for (k, pat) in self.patterns.iter().enumerate() {
            if pat.boxes.len() != 4 || pat.survivors.len() != 4 {
                return Err(InstanceError::Pattern {
                    pattern: k,
                    what: format!(
                        "{} boxes and {} survivors, expected 4 and 4",
                        pat.boxes.len(),
                        pat.survivors.len()
                    ),
                });
            }
            let points = [("carrier", &pat.carrier), ("destination", &pat.destination)]
                .into_iter()
                .chain(pat.boxes.iter().map(|b| ("a box", b)))
                .chain(pat.survivors.iter().map(|s| ("a survivor", s)));
            for (what, at) in points {
                if !at.iter().all(|c| c.is_finite()) {
                    return Err(InstanceError::Pattern {
                        pattern: k,
                        what: format!("{what} is not a finite point"),
                    });
                }
            }
        }
        let limit = rade_constraints::limits::MAX_TIME;
        for (name, v) in [
            ("load_time", self.constants.load_time),
            ("attach_time", self.constants.attach_time),
        ] {
            if !(0..=limit).contains(&v) {
                return Err(InstanceError::Limits(format!(
                    "constants.{name} is {v}; it must be from 0 to {limit} (2^40) time steps"
                )));
            }
        }
        if let Some(b) = self.bound.filter(|b| !(0..=limit).contains(b)) {
            return Err(InstanceError::Limits(format!(
                "bound is {b}; it must be from 0 to {limit} (2^40) time steps"
            )));
        }
        for (action, who) in [
            (Action::LoadBox, "load-box"),
            (Action::FlyCarrier, "fly-carrier"),
            (Action::UnloadBox, "unload-box"),
        ] {
            if !self.patterns.is_empty()
                && !self
                    .platforms
                    .iter()
                    .any(|p| p.capabilities.iter().any(|c| c == action.name()))
            {
                return Err(InstanceError::Other(format!(
                    "no platform has the capability {who}"
                )));
            }
        }
        if !self.patterns.is_empty()
            && !self
                .platforms
                .iter()
                .any(|p| p.capabilities.iter().any(|c| c == COORDINATE))
        {
            return Err(InstanceError::Other(
                "no platform can coordinate (capability `coordinate`)".into(),
            ));
        }
        self.check_worst_case()
    }

    /// Refuses an instance some allocation of which could have a time beyond
    /// [`rade_constraints::limits::MAX_TIME`]. In every allocation each job ends no later
    /// than the sum of the durations of the jobs up to it (it waits only for its platform
    /// and its pattern's previous phase, both ends of earlier jobs), so the makespan is at
    /// most the sum over jobs of the longest duration any platform could give it, coming
    /// from the farthest place a platform can be (its start or where a job ends).
    /// Computed in f64, where huge coordinates or tiny speeds become huge or infinite
    /// values rather than wrapping.
    fn check_worst_case(&self) -> Result<(), InstanceError> {
        let limit = rade_constraints::limits::MAX_TIME as f64;
        let jobs = self.jobs();
        // Where a platform can be before a job: the box of the starts and of every place
        // a job ends at; the farthest point of a box from any point is one of its corners.
        let places = self
            .platforms
            .iter()
            .map(|p| p.start)
            .chain(jobs.iter().map(|j| j.to));
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for at in places {
            for d in 0..2 {
                lo[d] = lo[d].min(at[d]);
                hi[d] = hi[d].max(at[d]);
            }
        }
        let farthest = |to: Pos| {
            let dx = (to[0] - lo[0]).abs().max((hi[0] - to[0]).abs());
            let dy = (to[1] - lo[1]).abs().max((hi[1] - to[1]).abs());
            dx.hypot(dy)
        };
        let mut total = 0.0f64;
        for (j, job) in jobs.iter().enumerate() {
            // Every platform, capable or not: no duration the model can be asked for may
            // leave the range (a platform that cannot take the job still has one).
            let worst = (0..self.platforms.len())
                .map(|p| {
                    let pl = &self.platforms[p];
                    let (v, fixed) = match job.action {
                        Action::FlyCarrier => (pl.speed_carrier, self.constants.attach_time),
                        _ => (pl.speed_box, self.constants.load_time),
                    };
                    let loaded = (job.from[0] - job.to[0]).hypot(job.from[1] - job.to[1]) / v;
                    (
                        farthest(job.go) / pl.speed_empty + fixed as f64 + loaded + 2.0,
                        p,
                    )
                })
                .fold(
                    (0.0f64, 0),
                    |a, b| if b.0 > a.0 || b.0.is_nan() { b } else { a },
                );
            total += worst.0;
            if total.is_nan() || total > limit {
                return Err(InstanceError::Limits(format!(
                    "the schedules of this instance could reach {total:.3e} time steps \
                     (the sum of each job's longest duration; job {j}, {} of pattern {}, \
                     takes up to {:.3e} on {}), beyond rade's limit of {} (2^40): \
                     coordinates spread too far for the platforms' speeds",
                    job.action.name(),
                    job.pattern,
                    worst.0,
                    self.platforms[worst.1].id,
                    rade_constraints::limits::MAX_TIME
                )));
            }
        }
        Ok(())
    }

    /// The elementary tasks in depth-first order.
    pub fn jobs(&self) -> Vec<Job> {
        let mut out = Vec::with_capacity(self.patterns.len() * 9);
        for (k, p) in self.patterns.iter().enumerate() {
            for (i, b) in p.boxes.iter().enumerate() {
                out.push(Job {
                    action: Action::LoadBox,
                    pattern: k,
                    index: i,
                    go: *b,
                    from: *b,
                    to: p.carrier,
                });
            }
            out.push(Job {
                action: Action::FlyCarrier,
                pattern: k,
                index: 0,
                go: p.carrier,
                from: p.carrier,
                to: p.destination,
            });
            for (i, s) in p.survivors.iter().enumerate() {
                out.push(Job {
                    action: Action::UnloadBox,
                    pattern: k,
                    index: i,
                    go: p.destination,
                    from: p.destination,
                    to: *s,
                });
            }
        }
        out
    }

    /// Can `platform` do `job`?
    pub fn capable(&self, platform: usize, job: &Job) -> bool {
        self.platforms[platform]
            .capabilities
            .iter()
            .any(|c| c == job.action.name())
    }

    /// The loaded part of a job's duration on a platform (the part that does not depend on
    /// where the platform comes from).
    pub fn work(&self, platform: usize, job: &Job) -> i64 {
        let p = &self.platforms[platform];
        match job.action {
            Action::FlyCarrier => {
                self.constants.attach_time + travel(job.from, job.to, p.speed_carrier)
            }
            _ => self.constants.load_time + travel(job.from, job.to, p.speed_box),
        }
    }

    /// The minimum duration of `job` on `platform` coming from `pos`.
    pub fn duration(&self, platform: usize, pos: Pos, job: &Job) -> i64 {
        travel(pos, job.go, self.platforms[platform].speed_empty) + self.work(platform, job)
    }

    /// The TST of this instance: `root = concurrent(pattern_k...)`, each
    /// `pattern_k = sequence(concurrent(load-box...), fly-carrier, concurrent(unload-box...))`.
    pub fn tst(&self) -> Node {
        let leaf = |name: String, action: Action, k: usize, i: usize| {
            let mut n = Node::new(
                name.clone(),
                Task::Action {
                    name: action.name().into(),
                    args: vec![Arg::Num(k as i64), Arg::Num(i as i64)],
                },
            );
            n.params = vec![format!("{name}.TS"), format!("{name}.TE")];
            n
        };
        let composite = |name: String, task: Task| {
            let mut n = Node::new(name.clone(), task);
            n.params = vec![format!("{name}.TS"), format!("{name}.TE")];
            n
        };
        let patterns = (0..self.patterns.len())
            .map(|k| {
                let loads = composite(
                    format!("loads{k}"),
                    Task::Concurrent(
                        (0..4)
                            .map(|i| leaf(format!("load{k}_{i}"), Action::LoadBox, k, i))
                            .collect(),
                    ),
                );
                let fly = leaf(format!("fly{k}"), Action::FlyCarrier, k, 0);
                let unloads = composite(
                    format!("unloads{k}"),
                    Task::Concurrent(
                        (0..4)
                            .map(|i| leaf(format!("unload{k}_{i}"), Action::UnloadBox, k, i))
                            .collect(),
                    ),
                );
                composite(
                    format!("pattern{k}"),
                    Task::Sequence(vec![loads, fly, unloads]),
                )
            })
            .collect();
        composite("root".into(), Task::Concurrent(patterns))
    }
}

/// The most carrier patterns `rade carrier generate` makes (Cx with x up to 100,000: 1.2
/// million TST nodes, about 60 MB of JSON); more would only exhaust memory.
pub const MAX_GENERATED_PATTERNS: usize = 100_000;

/// The most platforms `rade carrier generate` makes.
pub const MAX_GENERATED_PLATFORMS: usize = 10_000;

/// The canonical instance `Cx-Py` of the benchmark README's generator.
pub fn canonical(x: usize, y: usize) -> Instance {
    const STARTS: [Pos; 4] = [[0.0, -40.0], [160.0, 120.0], [380.0, 300.0], [-80.0, 160.0]];
    let platforms = (0..y)
        .map(|i| {
            let mut capabilities: Vec<String> = ["load-box", "fly-carrier", "unload-box"]
                .iter()
                .map(|s| s.to_string())
                .collect();
            if i == 0 {
                capabilities.push(COORDINATE.into());
            }
            Platform {
                id: format!("P{i}"),
                start: STARTS[i % 4],
                speed_empty: 10.0,
                speed_box: 5.0,
                speed_carrier: 8.0,
                capabilities,
            }
        })
        .collect();
    let patterns = (0..x)
        .map(|k| {
            let kf = k as f64;
            let destination = [260.0 + 40.0 * (k % 3) as f64, 200.0 + 60.0 * (k / 3) as f64];
            Pattern {
                carrier: [90.0, 40.0 * kf + 10.0],
                destination,
                boxes: (0..4).map(|i| [10.0 * i as f64, 40.0 * kf]).collect(),
                survivors: [[50.0, 0.0], [0.0, 50.0], [-50.0, 0.0], [0.0, -50.0]]
                    .iter()
                    .map(|d| [destination[0] + d[0], destination[1] + d[1]])
                    .collect(),
            }
        })
        .collect();
    Instance {
        format: FORMAT.into(),
        name: format!("C{x}-P{y}"),
        constants: Constants {
            load_time: 3,
            attach_time: 5,
        },
        platforms,
        patterns,
        bound: None,
    }
}

/// The job a TST leaf of [`Instance::tst`] stands for: its index in [`Instance::jobs`].
pub fn job_index(node: &Node) -> Option<usize> {
    let Task::Action { name, args } = &node.task else {
        return None;
    };
    let (k, i) = match args.as_slice() {
        [Arg::Num(k), Arg::Num(i)] => (usize::try_from(*k).ok()?, usize::try_from(*i).ok()?),
        _ => return None,
    };
    let offset = match name.as_str() {
        "load-box" => i,
        "fly-carrier" => 4,
        "unload-box" => 5 + i,
        _ => return None,
    };
    Some(k * 9 + offset)
}

/// An instance as AllocateTST sees its platforms.
#[derive(Debug)]
pub struct Model<'a> {
    pub instance: std::borrow::Cow<'a, Instance>,
    jobs: Vec<Job>,
    /// Each job's least duration ([`rade_tst::PlatformModel::min_duration`]), computed
    /// once for all jobs on first use.
    least: std::sync::OnceLock<Vec<i64>>,
}

impl<'a> Model<'a> {
    /// The platform model of an instance.
    pub fn new(instance: &'a Instance) -> Self {
        Model {
            instance: std::borrow::Cow::Borrowed(instance),
            jobs: instance.jobs(),
            least: std::sync::OnceLock::new(),
        }
    }
}

impl Model<'static> {
    /// The platform model owning its instance (for agents, which outlive any borrow).
    pub fn owned(instance: Instance) -> Self {
        let jobs = instance.jobs();
        Model {
            instance: std::borrow::Cow::Owned(instance),
            jobs,
            least: std::sync::OnceLock::new(),
        }
    }
}

impl Model<'_> {
    fn job(&self, node: &Node) -> Option<&Job> {
        self.jobs.get(job_index(node)?)
    }

    /// Every job's least duration: before any job a platform is at its start or where some
    /// job ends, so the empty leg is at least the shortest hop from one of those places to
    /// where this job begins (for load-box that is never zero: no job ends at a box), plus
    /// the job's work. The places where jobs end are in an R-tree: the nearest ones to a
    /// job's beginning (every one within a hair of the nearest distance, so that the
    /// rounding of `travel` is taken exactly as a scan over all would) give the shortest
    /// hop for every speed, in time `O(J log J)` instead of the `O(J^2)` of a scan per job.
    fn least(&self) -> &[i64] {
        self.least.get_or_init(|| {
            let mut ends: Vec<[f64; 2]> = self.jobs.iter().map(|q| q.to).collect();
            ends.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
            ends.dedup();
            let tree = rstar::RTree::bulk_load(ends);
            self.jobs
                .iter()
                .map(|job| {
                    let near: Vec<[f64; 2]> = match tree.nearest_neighbor(&job.go) {
                        Some(q) => {
                            let d2 = (q[0] - job.go[0]).powi(2) + (q[1] - job.go[1]).powi(2);
                            tree.locate_within_distance(job.go, d2 * (1.0 + 1e-6) + 1e-6)
                                .copied()
                                .collect()
                        }
                        None => Vec::new(),
                    };
                    (0..self.instance.platforms.len())
                        .filter(|&p| self.instance.capable(p, job))
                        .map(|p| {
                            let v = self.instance.platforms[p].speed_empty;
                            let from_start = travel(self.instance.platforms[p].start, job.go, v);
                            let from_jobs = near
                                .iter()
                                .map(|&q| travel(q, job.go, v))
                                .min()
                                .unwrap_or(from_start);
                            from_start.min(from_jobs) + self.instance.work(p, job)
                        })
                        .min()
                        .unwrap_or(0)
                })
                .collect()
        })
    }
}

impl rade_tst::PlatformModel for Model<'_> {
    fn platforms(&self) -> usize {
        self.instance.platforms.len()
    }
    fn name(&self, p: usize) -> &str {
        &self.instance.platforms[p].id
    }
    fn capabilities(&self, p: usize) -> Vec<String> {
        self.instance.platforms[p].capabilities.clone()
    }
    fn capable(&self, p: usize, node: &Node) -> bool {
        match self.job(node) {
            Some(j) => self.instance.capable(p, j),
            // A leaf that is no job of this instance (`load-box(7, 0)` with one pattern, or
            // an action the benchmark does not have) is nothing a platform can do.
            None if node.is_leaf() => false,
            None => self.instance.platforms[p]
                .capabilities
                .iter()
                .any(|c| c == COORDINATE),
        }
    }
    fn duration(&self, p: usize, history: &[&Node], node: &Node) -> i64 {
        let Some(job) = self.job(node) else { return 0 };
        let pos = history
            .last()
            .and_then(|n| self.job(n))
            .map(|j| j.to)
            .unwrap_or(self.instance.platforms[p].start);
        self.instance.duration(p, pos, job)
    }
    fn min_duration(&self, node: &Node) -> i64 {
        match job_index(node) {
            Some(j) if j < self.jobs.len() => self.least()[j],
            _ => 0,
        }
    }
    fn exclusive(&self, node: &Node) -> bool {
        self.job(node).is_some()
    }
    fn duration_after(&self, p: usize, prev: &Node, node: &Node) -> Option<i64> {
        // Where the platform is depends only on its last job.
        Some(self.duration(p, &[prev], node))
    }
    fn state_key(&self, p: usize, history: &[&Node]) -> Option<[u64; 2]> {
        // A platform's durations depend only on where it is.
        let pos = history
            .last()
            .and_then(|n| self.job(n))
            .map(|j| j.to)
            .unwrap_or(self.instance.platforms[p].start);
        Some([pos[0].to_bits(), pos[1].to_bits()])
    }
    fn published(&self, p: usize) -> Vec<(String, String)> {
        let mut v = spec_properties(&self.instance.platforms[p]);
        v.push(("history-depth".into(), "1".into()));
        v
    }
    fn published_after(&self, p: usize, history: &[&Node]) -> Vec<(String, String)> {
        // Where the last job left it is its start for the next mission.
        let mut pl = self.instance.platforms[p].clone();
        if let Some(job) = history.iter().rev().find_map(|n| self.job(n)) {
            pl.start = job.to;
        }
        let mut v = spec_properties(&pl);
        v.push(("history-depth".into(), "1".into()));
        v
    }
    fn history_depth(&self, _p: usize) -> Option<usize> {
        // Where the platform is depends only on its last job.
        Some(1)
    }
    fn interchangeable(&self, p: usize) -> Option<u64> {
        // A leaf's duration depends on the three speeds and where the platform is, and
        // whether it can take the leaf on its action's capability; `coordinate` only
        // concerns composite nodes, which take no time.
        use std::hash::{Hash, Hasher};
        let pl = &self.instance.platforms[p];
        let mut h = std::collections::hash_map::DefaultHasher::new();
        [pl.speed_empty, pl.speed_box, pl.speed_carrier]
            .map(f64::to_bits)
            .hash(&mut h);
        [Action::LoadBox, Action::FlyCarrier, Action::UnloadBox]
            .map(|a| pl.capabilities.iter().any(|c| c == a.name()))
            .hash(&mut h);
        Some(h.finish())
    }
}

/// The DF service properties that publish a platform's specification (see
/// [`crate::told`]): `start-x`, `start-y`, `speed-empty`, `speed-box`, `speed-carrier`,
/// each number in Rust's shortest form that reads back to the same `f64`.
pub fn spec_properties(p: &Platform) -> Vec<(String, String)> {
    [
        ("start-x", p.start[0]),
        ("start-y", p.start[1]),
        ("speed-empty", p.speed_empty),
        ("speed-box", p.speed_box),
        ("speed-carrier", p.speed_carrier),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v.to_string()))
    .collect()
}

/// One elementary action of an allocation report.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Elementary {
    pub action: Action,
    pub pattern: usize,
    pub index: usize,
    pub platform: String,
    pub start: i64,
    pub end: i64,
}

/// The README's duration table, written out again from it for [`recompute`], apart from
/// [`Instance::duration`] so that a bug in the model's duration code cannot hide from the
/// tests that compare against the recomputation: the empty leg to where the job starts,
/// the fixed time, the loaded leg, each `ceil(hypot(dx, dy) / v - 1e-9)`.
pub(crate) fn readme_duration(instance: &Instance, platform: usize, at: Pos, job: &Job) -> i64 {
    let p = &instance.platforms[platform];
    let c = &instance.constants;
    let (fixed, loaded_speed) = match job.action {
        Action::LoadBox | Action::UnloadBox => (c.load_time, p.speed_box),
        Action::FlyCarrier => (c.attach_time, p.speed_carrier),
    };
    let legs = [
        (at, job.go, p.speed_empty),
        (job.from, job.to, loaded_speed),
    ];
    legs.iter()
        .map(|&(a, b, v)| {
            let d = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            (d / v - 1e-9).ceil() as i64
        })
        .sum::<i64>()
        + fixed
}

/// Recomputes the earliest schedule of an assignment (one platform index per job, in
/// depth-first order) by the README's rules: each platform does its jobs in order from its
/// start position; a job starts when its platform is free and the previous phase of its
/// pattern is done. Durations come from the README's table as `readme_duration` writes it
/// out, not from the model's code. Returns the makespan and (start, end) per job, or the
/// first job a platform cannot do.
pub fn recompute(
    instance: &Instance,
    assignment: &[usize],
) -> Result<(i64, Vec<(i64, i64)>), String> {
    let jobs = instance.jobs();
    if jobs.len() != assignment.len() {
        return Err(format!(
            "{} platforms for {} jobs",
            assignment.len(),
            jobs.len()
        ));
    }
    let mut pos: Vec<Pos> = instance.platforms.iter().map(|p| p.start).collect();
    let mut free = vec![0i64; instance.platforms.len()];
    let mut phase_end: std::collections::HashMap<(usize, usize), i64> =
        std::collections::HashMap::new();
    let mut out = Vec::with_capacity(jobs.len());
    for (j, (job, &p)) in jobs.iter().zip(assignment).enumerate() {
        if p >= instance.platforms.len() || !instance.capable(p, job) {
            return Err(format!(
                "job {j} ({}) cannot be done by platform {p}",
                job.action.name()
            ));
        }
        let ready = if job.action.phase() > 0 {
            phase_end
                .get(&(job.pattern, job.action.phase() - 1))
                .copied()
                .unwrap_or(0)
        } else {
            0
        };
        let s = free[p].max(ready);
        let e = s + readme_duration(instance, p, pos[p], job);
        free[p] = e;
        pos[p] = job.to;
        let k = phase_end
            .entry((job.pattern, job.action.phase()))
            .or_insert(0);
        *k = (*k).max(e);
        out.push((s, e));
    }
    let makespan = out.iter().map(|x| x.1).max().unwrap_or(0);
    Ok((makespan, out))
}

#[cfg(test)]
mod least_tests {
    use super::*;
    use rade_tst::PlatformModel;

    /// The R-tree's least durations are the scan's: the nearest job ends taken exactly.
    #[test]
    fn least_durations_equal_a_scan_over_every_job_end() {
        let text = r#"{"format": "carrier-benchmark/1", "name": "C1-P3",
            "constants": {"load_time": 3, "attach_time": 5},
            "platforms": [
              {"id": "P0", "start": [0, 0], "speed_empty": 4, "speed_box": 2, "speed_carrier": 3,
               "capabilities": ["load-box", "fly-carrier", "unload-box", "coordinate"]},
              {"id": "P1", "start": [40, 20], "speed_empty": 13, "speed_box": 2, "speed_carrier": 9,
               "capabilities": ["load-box", "fly-carrier", "unload-box"]},
              {"id": "P2", "start": [11, 20], "speed_empty": 8, "speed_box": 2, "speed_carrier": 8,
               "capabilities": ["load-box", "fly-carrier", "unload-box"]}],
            "patterns": [{"carrier": [139, 132], "destination": [26, 65],
              "boxes": [[178, 17], [21, 2], [46, 90], [152, 125]],
              "survivors": [[54, 105], [67, 198], [37, 100], [186, 184]]}]}"#;
        let mut instances = vec![Instance::from_json(text).expect("valid")];
        instances.extend([(2, 3), (3, 4), (4, 4)].map(|(x, y)| canonical(x, y)));
        for inst in &instances {
            let model = Model::new(inst);
            let tst = inst.tst();
            let jobs = inst.jobs();
            for n in tst.walk().into_iter().filter(|n| n.is_leaf()) {
                let Some(job) = job_index(n).and_then(|j| jobs.get(j)) else {
                    continue;
                };
                let scan = (0..inst.platforms.len())
                    .filter(|&p| inst.capable(p, job))
                    .map(|p| {
                        let v = inst.platforms[p].speed_empty;
                        let from_start = travel(inst.platforms[p].start, job.go, v);
                        let from_jobs = jobs
                            .iter()
                            .map(|q| travel(q.to, job.go, v))
                            .min()
                            .unwrap_or(from_start);
                        from_start.min(from_jobs) + inst.work(p, job)
                    })
                    .min()
                    .unwrap_or(0);
                assert_eq!(model.min_duration(n), scan, "{}: {}", inst.name, n.name);
            }
        }
    }
}
