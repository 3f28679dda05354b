//! Scenario files (`rade-scenario/1`): any mission rade can allocate, beyond the carrier
//! benchmark. A scenario names places, platforms with their start state, attributes and
//! capabilities, a resource model per capability, a TST in the text syntax of thesis
//! section 3.2, and optionally a bound on the mission's end.
//!
//! ```json
//! {
//!   "format": "rade-scenario/1",
//!   "name": "figure-3.1",
//!   "places": { "AreaA": { "at": [300, 0], "size": 8000 }, "Dest4": { "at": [600, 400] } },
//!   "platforms": [
//!     { "id": "P0", "start": [0, 0], "attributes": { "max_speed": 10, "coverage": 20 },
//!       "capabilities": ["coordinate", "scan", "flyto"] }
//!   ],
//!   "capabilities": {
//!     "scan":  { "params": ["TS", "TE", "Speed", "Area"],
//!                "duration": "travel(Area) + size(Area) / (coverage * max_speed)", "ends_at": "Area" },
//!     "flyto": { "params": ["TS", "TE", "Speed", "Dest"], "duration": "travel(Dest)", "ends_at": "Dest" }
//!   },
//!   "tst": "tau0(TS0, TE0) = ... ",
//!   "bound": 300
//! }
//! ```
//!
//! A capability's `duration` is an abstract constraint (thesis section 5.3.1): an
//! expression over the platform's attributes (`max_speed`, `coverage`, any number given),
//! the action's arguments bound to the capability's `params` by position, and functions of
//! the platform's state: `travel(Place)` is `ceil(distance(pos, Place) / max_speed)` from
//! where the platform is when the action starts (its start, or where its previous action
//! ended), `distance(Place)` the distance itself rounded up, `size(Place)` the place's size.
//! The platform loader evaluates it for the platform's state, which makes it concrete: the
//! minimum duration. `ends_at` names the parameter whose place the platform is at
//! afterwards (absent: it stays). Actions occupy their platform one at a time unless
//! `"exclusive": false`. Composite nodes need the capability `coordinate`. Integer division
//! rounds down.

use std::collections::BTreeMap;

use rade_constraints::expr::{evaluate, Arg as XArg, Env, Expr};
use rade_constraints::limits::{time_from_f64, MAX_TIME};
use rade_constraints::Var;
use rade_tst::{Arg, Node, Task};
use serde::{Deserialize, Serialize};

use crate::carrier::COORDINATE;

mod durations;

/// The format tag of scenario files.
pub const FORMAT: &str = "rade-scenario/1";

/// A named place.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Place {
    pub at: [f64; 2],
    #[serde(default)]
    pub size: f64,
}

/// A platform and its start state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlatformSpec {
    pub id: String,
    pub start: [f64; 2],
    #[serde(default)]
    pub attributes: BTreeMap<String, f64>,
    pub capabilities: Vec<String>,
    /// Bookings the platform holds before any mission (its other commitments), which it
    /// honours and does not publish: its resource agent bids, books and states its own
    /// constraints after them, while delegators do not see them (thesis 6.3.2: resource
    /// constraints stay on the platform). Only the platform's DisCSP node can say no.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub private_bookings: Vec<PrivateBooking>,
}

/// A booking a platform keeps to itself (see [`PlatformSpec::private_bookings`]).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct PrivateBooking {
    /// What it is booked for (free text).
    #[serde(default)]
    pub what: String,
    pub start: i64,
    pub end: i64,
}

/// The resource model of a capability.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CapabilityModel {
    /// Names for the action's arguments, by position.
    #[serde(default)]
    pub params: Vec<String>,
    /// The minimum duration, as an expression.
    pub duration: String,
    /// The parameter whose place the platform is at afterwards.
    #[serde(default)]
    pub ends_at: Option<String>,
    #[serde(default = "yes")]
    pub exclusive: bool,
    /// The action lasts until its booked end, however early its work is done (a relay
    /// holds its position while the data goes through).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub holds: bool,
}

fn yes() -> bool {
    true
}

/// A scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scenario {
    pub format: String,
    pub name: String,
    #[serde(default)]
    pub places: BTreeMap<String, Place>,
    pub platforms: Vec<PlatformSpec>,
    pub capabilities: BTreeMap<String, CapabilityModel>,
    pub tst: String,
    #[serde(default)]
    pub bound: Option<i64>,
    /// The answers to the conditions of the TST's loop and select nodes, for missions
    /// run in one process (`rade execute`): by agent name (the `query-if`'s receiver),
    /// each proposition (SL, e.g. `"(more-areas)"`) with its answers in the order asked.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub conditions: BTreeMap<String, BTreeMap<String, Vec<bool>>>,
    /// The buildings that block line of sight, for goal nodes planned on the map
    /// (`goal relay-chain(From, To, Size)`, [`crate::relay`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub map: Option<crate::relay::Map>,
    /// How far two platforms communicate (for the relay-chain planner).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub communication_range: Option<f64>,
    /// At most how many platforms a planned goal may use (default: all of them).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_platforms: Option<usize>,
}

/// Why a scenario was rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ScenarioError {
    #[error("not JSON of the rade-scenario/1 format: {0}")]
    Json(String),
    #[error("format is {0:?}, expected \"rade-scenario/1\"")]
    Format(String),
    #[error("the TST: line {}, column {}: expected {}, found {}", .0.line, .0.column, .0.expected, .0.found)]
    Tst(rade_tst::SyntaxError),
    #[error("capability {capability}: its duration `{text}` does not parse: {reason}")]
    Duration {
        capability: String,
        text: String,
        reason: String,
    },
    #[error("{context}: {reason}")]
    Model { context: String, reason: String },
    #[error("{0}")]
    Limits(String),
    #[error("planning: {0}")]
    Plan(String),
}

/// A loaded scenario: its TST and compiled duration models.
#[derive(Debug, Clone)]
pub struct Loaded {
    pub scenario: Scenario,
    pub tst: Node,
    pub(crate) durations: BTreeMap<String, Expr>,
}

impl Scenario {
    /// Reads, checks and compiles a scenario.
    pub fn load(text: &str) -> Result<Loaded, ScenarioError> {
        let scenario: Scenario =
            serde_json::from_str(text).map_err(|e| ScenarioError::Json(e.to_string()))?;
        if scenario.format != FORMAT {
            return Err(ScenarioError::Format(scenario.format));
        }
        let tst = rade_tst::parse(&scenario.tst).map_err(ScenarioError::Tst)?;
        let mut durations = BTreeMap::new();
        for (name, cap) in &scenario.capabilities {
            let expr =
                rade_tst::parse_expr(&cap.duration).map_err(|e| ScenarioError::Duration {
                    capability: name.clone(),
                    text: cap.duration.clone(),
                    reason: format!(
                        "column {}: expected {}, found {}",
                        e.column, e.expected, e.found
                    ),
                })?;
            durations.insert(name.clone(), expr);
        }
        let ids: Vec<&str> = scenario.platforms.iter().map(|p| p.id.as_str()).collect();
        crate::ids::check_ids(ids.iter().copied()).map_err(|(id, reason)| {
            ScenarioError::Model {
                context: format!("platform {id:?}"),
                reason,
            }
        })?;
        for p in &scenario.platforms {
            for (i, b) in p.private_bookings.iter().enumerate() {
                if !(0..=MAX_TIME).contains(&b.start) || !(b.start..=MAX_TIME).contains(&b.end) {
                    return Err(ScenarioError::Model {
                        context: format!("platform {:?}, private_bookings[{i}]", p.id),
                        reason: format!(
                            "from {} to {}: a booking is from 0 to 2^40 and ends no earlier than it starts",
                            b.start, b.end
                        ),
                    });
                }
            }
        }
        for n in tst.walk() {
            let ctx = || format!("node {}", n.name);
            if matches!(n.task, Task::Goal { .. }) {
                // A goal is checked once planned ([`Scenario::load_planned`]).
                continue;
            }
            if n.is_leaf() {
                let kind = n.kind();
                if !scenario.capabilities.contains_key(kind) {
                    return Err(ScenarioError::Model {
                        context: ctx(),
                        reason: format!("no resource model for capability `{kind}`"),
                    });
                }
                if !scenario
                    .platforms
                    .iter()
                    .any(|p| p.capabilities.iter().any(|c| c == kind))
                {
                    return Err(ScenarioError::Model {
                        context: ctx(),
                        reason: format!("no platform has the capability `{kind}`"),
                    });
                }
            } else if !scenario
                .platforms
                .iter()
                .any(|p| p.capabilities.iter().any(|c| c == COORDINATE))
            {
                return Err(ScenarioError::Model {
                    context: ctx(),
                    reason: "no platform can coordinate (capability `coordinate`)".into(),
                });
            }
            if let Some(p) = &n.platform {
                if !ids.contains(&p.as_str()) {
                    return Err(ScenarioError::Model {
                        context: ctx(),
                        reason: format!("is assigned to unknown platform `{p}`"),
                    });
                }
            }
        }
        check_numbers(&scenario)?;
        let loaded = Loaded {
            scenario,
            tst,
            durations,
        };
        durations::check(&loaded)?;
        Ok(loaded)
    }
}

/// Every number of the file finite, and within [`rade_constraints::limits::MAX_TIME`] where
/// it becomes an integer (attributes, sizes, the bound).
fn check_numbers(s: &Scenario) -> Result<(), ScenarioError> {
    let limit = rade_constraints::limits::MAX_TIME;
    let err = |what: String| Err(ScenarioError::Limits(what));
    for (name, place) in &s.places {
        if !place.at.iter().all(|c| c.is_finite()) {
            return err(format!("place {name}: `at` is not a finite point"));
        }
        if !(place.size.is_finite() && place.size.abs() <= limit as f64) {
            return err(format!(
                "place {name}: size {} is outside rade's limit of ±{limit} (2^40)",
                place.size
            ));
        }
    }
    for p in &s.platforms {
        if !p.start.iter().all(|c| c.is_finite()) {
            return err(format!("platform {}: start is not a finite point", p.id));
        }
        for (name, v) in &p.attributes {
            if !(v.is_finite() && v.abs() <= limit as f64) {
                return err(format!(
                    "platform {}: attribute {name} = {v} is outside rade's limit of ±{limit} (2^40)",
                    p.id
                ));
            }
        }
    }
    if let Some(b) = s.bound.filter(|b| !(0..=limit).contains(b)) {
        return err(format!(
            "bound is {b}; it must be from 0 to {limit} (2^40) time steps"
        ));
    }
    Ok(())
}

pub(crate) struct StateEnv<'a> {
    pub(crate) loaded: &'a Loaded,
    pub(crate) platform: &'a PlatformSpec,
    pub(crate) pos: [f64; 2],
    pub(crate) args: BTreeMap<String, String>,
    pub(crate) numbers: BTreeMap<String, i64>,
}

impl StateEnv<'_> {
    fn place(&self, a: &XArg) -> Result<&Place, String> {
        let name = match a {
            XArg::Name(n) => self.args.get(n).cloned().unwrap_or_else(|| n.clone()),
            XArg::Num(n) => return Err(format!("a place, not the number {n}")),
        };
        self.loaded
            .scenario
            .places
            .get(&name)
            .ok_or_else(|| format!("unknown place `{name}`"))
    }
}

impl Env for StateEnv<'_> {
    fn var(&self, _name: &str) -> Option<Var> {
        None
    }
    fn constant(&self, name: &str) -> Option<i64> {
        self.numbers
            .get(name)
            .copied()
            .or_else(|| self.platform.attributes.get(name).map(|v| v.round() as i64))
    }
    fn call(&self, name: &str, args: &[XArg]) -> Result<i64, String> {
        let dist = |p: &Place| (p.at[0] - self.pos[0]).hypot(p.at[1] - self.pos[1]);
        match (name, args) {
            ("travel", [a]) => {
                let v = self
                    .platform
                    .attributes
                    .get("max_speed")
                    .copied()
                    .filter(|v| *v > 0.0)
                    .ok_or_else(|| {
                        format!("platform {} has no positive max_speed", self.platform.id)
                    })?;
                time_from_f64("travel", (dist(self.place(a)?) / v - 1e-9).ceil().max(0.0))
            }
            ("distance", [a]) => {
                time_from_f64("distance", (dist(self.place(a)?) - 1e-9).ceil().max(0.0))
            }
            ("distance", [a, b]) => {
                let (p, q) = (self.place(a)?, self.place(b)?);
                let d = (p.at[0] - q.at[0]).hypot(p.at[1] - q.at[1]);
                time_from_f64("distance", (d - 1e-9).ceil().max(0.0))
            }
            ("size", [a]) => time_from_f64("size", self.place(a)?.size.round()),
            _ => Err(format!(
                "no state function {name}/{} (travel, distance and size take one place; distance also two)",
                args.len()
            )),
        }
    }
}

impl Scenario {
    /// [`Scenario::load`], then every goal node expanded by its planner (a
    /// `relay-chain` by [`crate::relay::RelayPlanner`] on the scenario's map and
    /// communication range), the places the plans introduce added, and the result checked
    /// as a file would be.
    pub fn load_planned(text: &str) -> Result<Loaded, ScenarioError> {
        let loaded = Scenario::load(text)?;
        if !rade_tst::goal::has_goals(&loaded.tst) {
            return Ok(loaded);
        }
        let s = &loaded.scenario;
        // The relay planner needs a range; a scenario without one plans only deliveries.
        let range = s.communication_range.unwrap_or(f64::MAX);
        if !(range.is_finite() && range > 0.0) {
            return Err(ScenarioError::Plan(format!(
                "communication_range {range} is not a positive distance"
            )));
        }
        let planner = crate::relay::RelayPlanner {
            map: s.map.clone().unwrap_or_default(),
            places: s.places.iter().map(|(k, p)| (k.clone(), p.at)).collect(),
            range,
            max_platforms: s.max_platforms.unwrap_or(s.platforms.len()),
        };
        let deliveries = crate::relay::DeliveryPlanner;
        let mut tst = loaded.tst.clone();
        let places = rade_tst::goal::expand_goals(&mut tst, &[&planner, &deliveries])
            .map_err(|e| ScenarioError::Plan(e.to_string()))?;
        let mut scenario = loaded.scenario.clone();
        for (name, at) in places {
            scenario.places.insert(name, Place { at, size: 0.0 });
        }
        scenario.tst = rade_tst::print(&tst);
        let text =
            serde_json::to_string(&scenario).map_err(|e| ScenarioError::Json(e.to_string()))?;
        Scenario::load(&text)
    }
}

impl Loaded {
    /// The same map (places, resource models, TST) with other platforms, checked as a file
    /// would be (numbers and every duration within the limits).
    pub fn with_platforms(&self, platforms: Vec<PlatformSpec>) -> Result<Loaded, ScenarioError> {
        let mut scenario = self.scenario.clone();
        scenario.platforms = platforms;
        check_numbers(&scenario)?;
        let loaded = Loaded {
            scenario,
            tst: self.tst.clone(),
            durations: self.durations.clone(),
        };
        durations::check(&loaded)?;
        Ok(loaded)
    }

    pub(crate) fn can(&self, p: usize, n: &Node) -> bool {
        let kind = if n.is_leaf() { n.kind() } else { COORDINATE };
        self.scenario.platforms[p]
            .capabilities
            .iter()
            .any(|c| c == kind)
    }

    pub(crate) fn bindings(&self, n: &Node) -> (BTreeMap<String, String>, BTreeMap<String, i64>) {
        let mut names = BTreeMap::new();
        let mut numbers = BTreeMap::new();
        if let (Task::Action { args, .. }, Some(cap)) =
            (&n.task, self.scenario.capabilities.get(n.kind()))
        {
            for (param, arg) in cap.params.iter().zip(args) {
                match arg {
                    Arg::Name(v) | Arg::Str(v) => {
                        names.insert(param.clone(), v.clone());
                    }
                    Arg::Num(x) => {
                        numbers.insert(param.clone(), *x);
                    }
                }
            }
        }
        (names, numbers)
    }

    /// Where the platform is after doing `n`.
    fn ends_at(&self, before: [f64; 2], n: &Node) -> [f64; 2] {
        self.end_place(n).unwrap_or(before)
    }

    /// The named place `n` ends at, if its capability says (otherwise the platform stays
    /// where it was).
    pub(crate) fn end_place(&self, n: &Node) -> Option<[f64; 2]> {
        let (names, _) = self.bindings(n);
        self.scenario
            .capabilities
            .get(n.kind())
            .and_then(|c| c.ends_at.as_ref())
            .and_then(|param| names.get(param))
            .and_then(|place| self.scenario.places.get(place))
            .map(|p| p.at)
    }

    pub(crate) fn duration_from(&self, p: usize, pos: [f64; 2], n: &Node) -> Result<i64, String> {
        self.duration_with(&self.scenario.platforms[p], pos, n)
    }

    /// The speed `p` flies leaf `n` at when it has `interval` time steps for it, after
    /// `history`: the node's `Speed` argument (a variable such as `Speed2`, at the position
    /// of the capability's `Speed` parameter) and the lowest whole speed from the
    /// platform's `min_speed` (default: its `max_speed`) up to its `max_speed` at which the
    /// action fits the interval, else `max_speed` (the minimum duration's speed). `None` if
    /// the node has no free `Speed` argument or the platform no `max_speed`.
    pub fn speed_for(
        &self,
        p: usize,
        history: &[&Node],
        n: &Node,
        interval: i64,
    ) -> Option<(String, f64)> {
        let Task::Action { args, .. } = &n.task else {
            return None;
        };
        let cap = self.scenario.capabilities.get(n.kind())?;
        let at = cap.params.iter().position(|x| x == "Speed")?;
        let Some(Arg::Name(var)) = args.get(at) else {
            return None;
        };
        let spec = &self.scenario.platforms[p];
        let max = spec
            .attributes
            .get("max_speed")
            .copied()
            .filter(|v| *v > 0.0)?;
        let min = spec
            .attributes
            .get("min_speed")
            .copied()
            .filter(|v| *v > 0.0 && *v <= max)
            .unwrap_or(max);
        let pos = self.position_after(p, history);
        let fits = |v: f64| {
            let mut at_v = self.scenario.platforms[p].clone();
            at_v.attributes.insert("max_speed".into(), v);
            self.duration_with(&at_v, pos, n)
                .is_ok_and(|d| d <= interval)
        };
        // Durations fall as the speed rises: bisect for the lowest whole speed that fits.
        let (mut lo, mut hi) = (min.ceil() as i64, max.floor() as i64);
        if lo > hi || !fits(hi as f64) {
            return Some((var.clone(), max));
        }
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            if fits(mid as f64) {
                hi = mid;
            } else {
                lo = mid + 1;
            }
        }
        Some((var.clone(), lo as f64))
    }

    fn duration_with(&self, spec: &PlatformSpec, pos: [f64; 2], n: &Node) -> Result<i64, String> {
        let Some(expr) = self.durations.get(n.kind()) else {
            return Ok(0);
        };
        let (args, numbers) = self.bindings(n);
        let env = StateEnv {
            loaded: self,
            platform: spec,
            pos,
            args,
            numbers,
        };
        evaluate(expr, &env)
            .map_err(|e| e.to_string())
            .map(|d| d.max(0))
    }

    /// How long `p` takes for leaf `n` after `history` flying at `speed` (its `max_speed`
    /// replaced), or why the model cannot say.
    pub fn duration_at(
        &self,
        p: usize,
        history: &[&Node],
        n: &Node,
        speed: f64,
    ) -> Result<i64, String> {
        let mut at = self.scenario.platforms[p].clone();
        at.attributes.insert("max_speed".into(), speed);
        self.duration_with(&at, self.position_after(p, history), n)
    }

    /// Where platform `p` is after doing `history` in order.
    pub fn position_after(&self, p: usize, history: &[&Node]) -> [f64; 2] {
        history
            .iter()
            .fold(self.scenario.platforms[p].start, |pos, n| {
                self.ends_at(pos, n)
            })
    }
}

impl rade_tst::PlatformModel for Loaded {
    fn platforms(&self) -> usize {
        self.scenario.platforms.len()
    }
    fn name(&self, p: usize) -> &str {
        &self.scenario.platforms[p].id
    }
    fn capabilities(&self, p: usize) -> Vec<String> {
        self.scenario.platforms[p].capabilities.clone()
    }
    fn capable(&self, p: usize, node: &Node) -> bool {
        self.can(p, node)
    }
    fn duration(&self, p: usize, history: &[&Node], node: &Node) -> i64 {
        let pos = self.position_after(p, history);
        // Every place a platform can be was evaluated at load time, so this cannot fail;
        // were it to, the largest duration the limits admit keeps every sum exact.
        self.duration_from(p, pos, node).unwrap_or(MAX_TIME)
    }
    fn min_duration(&self, _node: &Node) -> i64 {
        // Sound for any duration model: nothing is assumed about its shape.
        0
    }
    fn duration_after(&self, p: usize, prev: &Node, node: &Node) -> Option<i64> {
        // Exact, so a lower bound too.
        self.exact_duration_after(p, prev, node)
    }
    fn exact_duration_after(&self, p: usize, prev: &Node, node: &Node) -> Option<i64> {
        // Exact when `prev` ends at a named place; otherwise where it ends depends on where
        // the platform was before.
        self.duration_from(p, self.end_place(prev)?, node).ok()
    }
    fn private_bookings(&self, p: usize) -> Vec<(i64, i64)> {
        self.scenario.platforms[p]
            .private_bookings
            .iter()
            .map(|b| (b.start, b.end))
            .collect()
    }
    fn state_key(&self, p: usize, history: &[&Node]) -> Option<[u64; 2]> {
        // Durations depend on the platform's attributes (fixed) and its position.
        let pos = self.position_after(p, history);
        Some([pos[0].to_bits(), pos[1].to_bits()])
    }
    fn interchangeable(&self, p: usize) -> Option<u64> {
        // Durations and end places see a platform's attributes and position only, so alike
        // attributes and leaf capabilities make platforms interchangeable (`coordinate`
        // concerns composite nodes, which take no time).
        use std::hash::{Hash, Hasher};
        let spec = &self.scenario.platforms[p];
        let mut h = std::collections::hash_map::DefaultHasher::new();
        for (name, v) in &spec.attributes {
            (name, v.to_bits()).hash(&mut h);
        }
        let mut caps: Vec<&String> = spec
            .capabilities
            .iter()
            .filter(|c| *c != COORDINATE)
            .collect();
        caps.sort();
        caps.dedup();
        caps.hash(&mut h);
        Some(h.finish())
    }
    fn published(&self, p: usize) -> Vec<(String, String)> {
        self.published_after(p, &[])
    }
    fn published_after(&self, p: usize, history: &[&Node]) -> Vec<(String, String)> {
        // Where its booked tasks leave it is its start for the next mission.
        let mut spec = self.scenario.platforms[p].clone();
        spec.start = self.position_after(p, history);
        let mut v = spec_properties(&spec);
        if let Some(d) = self.history_depth(p) {
            v.push(("history-depth".into(), d.to_string()));
        }
        v
    }
    fn history_depth(&self, _p: usize) -> Option<usize> {
        // When every action ends at a named place, where a platform is (all its durations
        // depend on) is where its last action ended.
        self.scenario
            .capabilities
            .values()
            .all(|c| c.ends_at.is_some())
            .then_some(1)
    }
    fn parameters(
        &self,
        p: usize,
        history: &[&Node],
        node: &Node,
        interval: i64,
    ) -> Vec<(String, String)> {
        self.speed_for(p, history, node, interval)
            .map(|(var, v)| vec![(var, format_speed(v))])
            .unwrap_or_default()
    }
    fn exclusive(&self, node: &Node) -> bool {
        node.is_leaf()
            && self
                .scenario
                .capabilities
                .get(node.kind())
                .is_none_or(|c| c.exclusive)
    }
}

/// The DF service properties that publish a scenario platform's specification (see
/// [`crate::told`]): `start-x`, `start-y`, `attributes` (the attribute names, comma
/// separated) and `attr-NAME` for each.
pub fn spec_properties(p: &PlatformSpec) -> Vec<(String, String)> {
    let mut v = vec![
        ("start-x".to_string(), p.start[0].to_string()),
        ("start-y".to_string(), p.start[1].to_string()),
        (
            "attributes".to_string(),
            p.attributes.keys().cloned().collect::<Vec<_>>().join(","),
        ),
    ];
    v.extend(
        p.attributes
            .iter()
            .map(|(k, x)| (format!("attr-{k}"), x.to_string())),
    );
    v
}

/// A speed as a parameter value: a whole number without a fraction.
fn format_speed(v: f64) -> String {
    if v.fract() == 0.0 && v.abs() < 1e15 {
        format!("{}", v as i64)
    } else {
        v.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rade_tst::PlatformModel;

    fn loaded(min_speed: Option<f64>) -> Loaded {
        let mut attributes = serde_json::json!({ "max_speed": 10, "coverage": 1 });
        if let Some(v) = min_speed {
            attributes["min_speed"] = serde_json::json!(v);
        }
        let text = serde_json::json!({
            "format": FORMAT,
            "name": "speeds",
            "places": { "A": { "at": [100, 0] } },
            "platforms": [{ "id": "P0", "start": [0, 0], "attributes": attributes,
                            "capabilities": ["flyto", "wait"] }],
            "capabilities": {
                "flyto": { "params": ["TS", "TE", "Speed", "Dest"], "duration": "travel(Dest)",
                           "ends_at": "Dest" },
                "wait": { "params": ["TS", "TE"], "duration": "3" }
            },
            "tst": "f(TS, TE) = flyto(TS, TE, Speed0, A)"
        });
        Scenario::load(&text.to_string()).expect("loads")
    }

    #[test]
    fn the_speed_is_the_lowest_whole_one_in_range_that_fits_the_interval() {
        let with_range = loaded(Some(2.0));
        let f = with_range.tst.clone();
        // 100 units at 10 take 10 steps: no slack, full speed.
        assert_eq!(with_range.duration(0, &[], &f), 10);
        assert_eq!(
            with_range.speed_for(0, &[], &f, 10),
            Some(("Speed0".into(), 10.0))
        );
        // 30 steps: 4 is the lowest whole speed with ceil(100 / v) <= 30.
        assert_eq!(
            with_range.speed_for(0, &[], &f, 30),
            Some(("Speed0".into(), 4.0))
        );
        assert_eq!(
            with_range.parameters(0, &[], &f, 30),
            vec![("Speed0".to_string(), "4".to_string())]
        );
        // Far more time than needed: the range's floor.
        assert_eq!(
            with_range.speed_for(0, &[], &f, 1000),
            Some(("Speed0".into(), 2.0))
        );
        // Without a min_speed the speed is fixed.
        let fixed = loaded(None);
        assert_eq!(
            fixed.speed_for(0, &[], &f, 1000),
            Some(("Speed0".into(), 10.0))
        );
        // An action without a Speed parameter, or one already given, has none to choose.
        let wait = rade_tst::parse("w(TS, TE) = wait(TS, TE)").expect("a TST");
        assert!(with_range.parameters(0, &[], &wait, 50).is_empty());
        let given = rade_tst::parse("g(TS, TE) = flyto(TS, TE, 5, A)").expect("a TST");
        assert!(with_range.parameters(0, &[], &given, 50).is_empty());
    }
}
