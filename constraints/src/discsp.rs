//! Distributed constraint satisfaction as sans-IO nodes.
//!
//! A [`Problem`] spreads variables over nodes (one node per platform); constraints that
//! mention variables of several nodes are shared. Each node is a [`DisCspNode`]: it takes a
//! message and returns the messages it wants sent, and never blocks or reads a clock, so it
//! runs the same under the deterministic [`simulate`] driver and inside an actor.
//!
//! Two strategies sit behind the [`Strategy`] interface and report the same [`Verdict`]:
//!
//! * [`Awcs`]: Yokoo's asynchronous weak-commitment search. Priorities and nogoods attach to
//!   *variables*; a node hosts several variables and the messages between its own variables
//!   stay inside it (they are not counted). `ok?` carries a value and a priority. A
//!   constraint, and a stored nogood alike, is checked by its lowest-priority variable; a
//!   variable with no value consistent with the higher-priority variables derives a
//!   nogood (the union of the higher-priority reasons that exclude each value), sends it
//!   only if it is new
//!   (the completeness guard), raises its priority above every variable it sees and picks
//!   the value with fewest conflicts. Nogoods naming unknown variables create links. The
//!   empty nogood proves the problem has no solution. Finite domains are enumerated.
//! * [`Bounds`]: distributed bounds propagation for difference constraints. Each node keeps
//!   lower bounds of its time points, raises them along the constraints it owns, and sends
//!   a bound to another node when a constraint there depends on it. It is complete for
//!   difference constraints: at the fixpoint either some bound exceeds its upper bound or
//!   the horizon (the sum of positive gaps, which no earliest time of a consistent network
//!   exceeds), or the lower bounds are a solution, and the earliest one.
//!
//! Neither algorithm can tell by itself when it is done, so every node is wrapped in
//! [`Terminating`], which runs Dijkstra and Scholten's termination detection for diffusing
//! computations: node 0 starts every other node, every basic message is acknowledged, a
//! node acknowledges its parent once it is passive with nothing outstanding, and node 0
//! knows the computation is over when it is passive with nothing outstanding. Messages
//! are assumed FIFO per pair of nodes, as both algorithms require.

use std::collections::{BTreeMap, BTreeSet, HashMap, VecDeque};
use std::fmt::Debug;

use serde::{Deserialize, Serialize};

use crate::model::{Constraint, Var};

/// A node (one per platform).
pub type NodeId = usize;

/// A variable of a distributed problem.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct VarDef {
    pub name: String,
    pub owner: NodeId,
    pub lo: i64,
    pub hi: i64,
}

/// A distributed CSP: variable `i` is `Var(i)`.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Problem {
    pub vars: Vec<VarDef>,
    pub constraints: Vec<Constraint>,
}

impl Problem {
    /// Adds a variable owned by `owner`.
    pub fn var(&mut self, name: impl Into<String>, owner: NodeId, lo: i64, hi: i64) -> Var {
        self.vars.push(VarDef {
            name: name.into(),
            owner,
            lo,
            hi,
        });
        Var(self.vars.len() as u32 - 1)
    }

    /// Adds a constraint.
    pub fn constrain(&mut self, c: Constraint) {
        self.constraints.push(c);
    }

    /// How many nodes (1 + the highest owner).
    pub fn nodes(&self) -> usize {
        self.vars.iter().map(|v| v.owner + 1).max().unwrap_or(1)
    }

    fn owner(&self, x: Var) -> NodeId {
        self.vars[x.0 as usize].owner
    }

    /// The constraints that mention a variable of `node`.
    fn touching(&self, node: NodeId) -> Vec<Constraint> {
        self.constraints
            .iter()
            .filter(|c| c.vars().iter().any(|v| self.owner(*v) == node))
            .cloned()
            .collect()
    }
}

/// The independent checker: does `assignment` satisfy every constraint and domain?
pub fn verify(problem: &Problem, assignment: &[i64]) -> Result<(), String> {
    if assignment.len() != problem.vars.len() {
        return Err(format!(
            "{} values for {} variables",
            assignment.len(),
            problem.vars.len()
        ));
    }
    for (v, (d, x)) in problem.vars.iter().zip(assignment).enumerate() {
        if *x < d.lo || *x > d.hi {
            return Err(format!(
                "{} = {x} is outside {}..={} (variable {v})",
                d.name, d.lo, d.hi
            ));
        }
    }
    for (i, c) in problem.constraints.iter().enumerate() {
        if !c.holds(&|x: Var| assignment[x.0 as usize]) {
            return Err(format!("constraint {i} is violated: {c:?}"));
        }
    }
    Ok(())
}

/// The verdict of a distributed check.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Verdict {
    /// A solution, one value per variable (the earliest schedule for [`Bounds`]).
    Consistent(Vec<i64>),
    Inconsistent,
}

/// What a node reports when the computation is over.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub enum NodeResult {
    /// Values of this node's variables.
    Values(Vec<(Var, i64)>),
    /// This node knows there is no solution.
    NoSolution,
}

/// A participant of a distributed check: message in, messages out.
pub trait DisCspNode {
    type Msg: Clone + Debug + Serialize + serde::de::DeserializeOwned;
    /// Called once when the node joins.
    fn start(&mut self) -> Vec<(NodeId, Self::Msg)>;
    /// A message from another node.
    fn handle(&mut self, from: NodeId, msg: Self::Msg) -> Vec<(NodeId, Self::Msg)>;
    /// The node's view of the outcome, once the computation is over.
    fn result(&self) -> NodeResult;
    /// A short label per message kind, for counting.
    fn kind(msg: &Self::Msg) -> &'static str;
}

/// A DisCSP algorithm: builds the node for each participant.
pub trait Strategy {
    type Node: DisCspNode;
    /// The name reports use.
    const NAME: &'static str;
    /// The node of `id`, which sees only the constraints touching its variables.
    fn node(problem: &Problem, id: NodeId) -> Result<Self::Node, ProblemError>;
}

impl<N: DisCspNode> Terminating<N> {
    /// True while this node is part of the computation (node 0 always is).
    pub fn engaged(&self) -> bool {
        self.engaged
    }
}

/// A problem a strategy cannot take.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ProblemError {
    #[error("constraint {index} is not a difference constraint, which the bounds strategy needs: {constraint}")]
    NotTemporal { index: usize, constraint: String },
    #[error("variable {0} has an empty domain")]
    EmptyDomain(String),
}

// ---------------------------------------------------------------------------------------
// Termination detection

/// Messages of the termination detection layer around a strategy's own.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub enum Wrapped<M> {
    /// Node 0 engages another node, which then starts.
    Start,
    Basic(M),
    Ack,
}

/// A node with Dijkstra-Scholten termination detection.
#[derive(Debug)]
pub struct Terminating<N: DisCspNode> {
    pub inner: N,
    id: NodeId,
    nodes: usize,
    parent: Option<NodeId>,
    engaged: bool,
    deficit: u64,
    /// Node 0 only: the computation is over.
    pub terminated: bool,
}

impl<N: DisCspNode> Terminating<N> {
    /// Wraps `inner` as node `id` of `nodes`.
    pub fn new(inner: N, id: NodeId, nodes: usize) -> Self {
        Terminating {
            inner,
            id,
            nodes,
            parent: None,
            engaged: id == 0,
            deficit: 0,
            terminated: false,
        }
    }

    fn wrap(&mut self, out: Vec<(NodeId, N::Msg)>) -> Vec<(NodeId, Wrapped<N::Msg>)> {
        self.deficit += out.len() as u64;
        out.into_iter()
            .map(|(to, m)| (to, Wrapped::Basic(m)))
            .collect()
    }

    fn settle(
        &mut self,
        mut out: Vec<(NodeId, Wrapped<N::Msg>)>,
    ) -> Vec<(NodeId, Wrapped<N::Msg>)> {
        if self.deficit == 0 && self.engaged {
            if self.id == 0 {
                self.terminated = true;
            } else if let Some(p) = self.parent.take() {
                self.engaged = false;
                out.push((p, Wrapped::Ack));
            }
        }
        out
    }

    /// Node 0: starts the computation.
    pub fn start(&mut self) -> Vec<(NodeId, Wrapped<N::Msg>)> {
        let mut out: Vec<(NodeId, Wrapped<N::Msg>)> =
            (1..self.nodes).map(|n| (n, Wrapped::Start)).collect();
        self.deficit += out.len() as u64;
        let own = self.inner.start();
        out.extend(self.wrap(own));
        self.settle(out)
    }

    /// Handles a wrapped message.
    pub fn handle(&mut self, from: NodeId, msg: Wrapped<N::Msg>) -> Vec<(NodeId, Wrapped<N::Msg>)> {
        let mut out = Vec::new();
        let inner_out = match msg {
            Wrapped::Ack => {
                self.deficit -= 1;
                Vec::new()
            }
            Wrapped::Start | Wrapped::Basic(_) => {
                if self.engaged {
                    out.push((from, Wrapped::Ack));
                } else {
                    self.engaged = true;
                    self.parent = Some(from);
                }
                match msg {
                    Wrapped::Start => self.inner.start(),
                    Wrapped::Basic(m) => self.inner.handle(from, m),
                    Wrapped::Ack => Vec::new(),
                }
            }
        };
        out.extend(self.wrap(inner_out));
        self.settle(out)
    }
}

// ---------------------------------------------------------------------------------------
// The simulator

/// Message counts between different nodes, by kind.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Counts {
    pub by_kind: BTreeMap<String, u64>,
    /// Termination detection's own messages (start and ack).
    pub detection: u64,
}

impl Counts {
    /// The strategy's own messages.
    pub fn algorithm(&self) -> u64 {
        self.by_kind.values().sum()
    }
}

/// The outcome of a distributed check.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Report {
    pub strategy: &'static str,
    pub verdict: Verdict,
    pub messages: Counts,
}

/// Why a simulation did not finish.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    #[error(transparent)]
    Problem(#[from] ProblemError),
    #[error("no verdict after {0} deliveries")]
    Budget(u64),
    #[error("termination was detected but nodes disagree: {0}")]
    Disagreement(String),
}

/// The FIFO channels of a simulation, by (sender, receiver).
type Channels<M> = BTreeMap<(NodeId, NodeId), VecDeque<Wrapped<M>>>;

/// Runs a strategy on a problem: FIFO channels between every pair of nodes, delivered in
/// an order drawn from `seed`, until termination is detected (or `budget` deliveries).
pub fn simulate<S: Strategy>(
    problem: &Problem,
    seed: u64,
    budget: u64,
) -> Result<Report, SimError> {
    let n = problem.nodes();
    let mut nodes: Vec<Terminating<S::Node>> = Vec::with_capacity(n);
    for id in 0..n {
        nodes.push(Terminating::new(S::node(problem, id)?, id, n));
    }
    let mut channels: Channels<<S::Node as DisCspNode>::Msg> = BTreeMap::new();
    let mut counts = Counts::default();
    let post = |from: NodeId,
                out: Vec<(NodeId, Wrapped<<S::Node as DisCspNode>::Msg>)>,
                channels: &mut BTreeMap<_, VecDeque<_>>,
                counts: &mut Counts| {
        for (to, m) in out {
            match &m {
                Wrapped::Basic(b) => {
                    *counts
                        .by_kind
                        .entry(<S::Node as DisCspNode>::kind(b).to_string())
                        .or_default() += 1
                }
                _ => counts.detection += 1,
            }
            channels.entry((from, to)).or_default().push_back(m);
        }
    };
    let out = nodes[0].start();
    post(0, out, &mut channels, &mut counts);
    let mut rng = seed | 1;
    let mut deliveries = 0u64;
    while !nodes[0].terminated {
        let ready: Vec<(NodeId, NodeId)> = channels
            .iter()
            .filter(|(_, q)| !q.is_empty())
            .map(|(k, _)| *k)
            .collect();
        if ready.is_empty() {
            break;
        }
        if deliveries >= budget {
            return Err(SimError::Budget(budget));
        }
        deliveries += 1;
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        let (from, to) = ready[(rng % ready.len() as u64) as usize];
        let Some(m) = channels.get_mut(&(from, to)).and_then(VecDeque::pop_front) else {
            continue;
        };
        let out = nodes[to].handle(from, m);
        post(to, out, &mut channels, &mut counts);
    }
    let results: Vec<NodeResult> = nodes.iter().map(|t| t.inner.result()).collect();
    let verdict = collect(problem, &results).map_err(SimError::Disagreement)?;
    if let Verdict::Consistent(a) = &verdict {
        // Never report a non-solution as a solution.
        verify(problem, a).map_err(|e| {
            SimError::Disagreement(format!("the nodes settled on a non-solution: {e}"))
        })?;
    }
    Ok(Report {
        strategy: S::NAME,
        verdict,
        messages: counts,
    })
}

/// Runs strategy `S`, and, if it finds the problem consistent and every constraint is a
/// difference constraint, a second distributed phase with [`Bounds`] that turns the verdict
/// into the earliest schedule. The second phase's messages are counted under keys prefixed
/// `schedule:`. For `S = Bounds` the first phase already gives the earliest schedule.
pub fn simulate_with_schedule<S: Strategy>(
    problem: &Problem,
    seed: u64,
    budget: u64,
) -> Result<Report, SimError> {
    let mut first = simulate::<S>(problem, seed, budget)?;
    if S::NAME == Bounds::NAME || !matches!(first.verdict, Verdict::Consistent(_)) {
        return Ok(first);
    }
    match simulate::<Bounds>(problem, seed, budget) {
        Ok(second) => {
            for (k, v) in second.messages.by_kind {
                *first
                    .messages
                    .by_kind
                    .entry(format!("schedule:{k}"))
                    .or_default() += v;
            }
            first.messages.detection += second.messages.detection;
            if let Verdict::Consistent(_) = second.verdict {
                first.verdict = second.verdict;
            } else {
                return Err(SimError::Disagreement(format!(
                    "{} found a solution, bounds propagation none",
                    S::NAME
                )));
            }
            Ok(first)
        }
        // Not temporal: the first phase's solution is the schedule there is.
        Err(SimError::Problem(ProblemError::NotTemporal { .. })) => Ok(first),
        Err(e) => Err(e),
    }
}

/// Combines the nodes' results into a verdict.
pub fn collect(problem: &Problem, results: &[NodeResult]) -> Result<Verdict, String> {
    if results.contains(&NodeResult::NoSolution) {
        return Ok(Verdict::Inconsistent);
    }
    let mut values = vec![None; problem.vars.len()];
    for r in results {
        if let NodeResult::Values(vs) = r {
            for (x, v) in vs {
                values[x.0 as usize] = Some(*v);
            }
        }
    }
    values
        .into_iter()
        .enumerate()
        .map(|(i, v)| v.ok_or_else(|| format!("no value for {}", problem.vars[i].name)))
        .collect::<Result<Vec<_>, _>>()
        .map(Verdict::Consistent)
}

// ---------------------------------------------------------------------------------------
// AWCS

/// A nogood: a combination of values that cannot all hold.
pub type Nogood = Vec<(Var, i64)>;

/// AWCS messages between nodes.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub enum AwcsMsg {
    /// `ok?`: `var` now has `value` at `priority`.
    Ok { var: Var, value: i64, priority: u64 },
    /// A nogood for the variables of the receiving node that it names.
    Nogood(Nogood),
    /// Please keep `requester` informed of `var`'s value.
    AddLink { var: Var, requester: Var },
    /// The empty nogood was derived.
    NoSolution,
}

#[derive(Debug, Clone)]
struct LocalVar {
    var: Var,
    lo: i64,
    hi: i64,
    value: i64,
    priority: u64,
    /// Variables whose values this variable sees (the agent view keys).
    neighbors: BTreeSet<Var>,
    nogoods: Vec<Nogood>,
    nogood_sent: BTreeSet<Nogood>,
}

/// An AWCS node.
#[derive(Debug)]
pub struct AwcsNode {
    id: NodeId,
    owner: Vec<NodeId>,
    local: Vec<LocalVar>,
    index: HashMap<Var, usize>,
    constraints: Vec<Constraint>,
    /// The latest (value, priority) of every variable this node hears of.
    view: HashMap<Var, (i64, u64)>,
    /// For each local variable, the other variables (anywhere) that must hear of it.
    subscribers: HashMap<Var, BTreeSet<Var>>,
    no_solution: bool,
}

/// The AWCS strategy.
#[derive(Debug)]
pub struct Awcs;

impl Strategy for Awcs {
    type Node = AwcsNode;
    const NAME: &'static str = "awcs";
    fn node(problem: &Problem, id: NodeId) -> Result<AwcsNode, ProblemError> {
        let constraints = problem.touching(id);
        let mut local = Vec::new();
        let mut index = HashMap::new();
        let mut subscribers: HashMap<Var, BTreeSet<Var>> = HashMap::new();
        for (i, d) in problem.vars.iter().enumerate() {
            if d.owner != id {
                continue;
            }
            if d.lo > d.hi {
                return Err(ProblemError::EmptyDomain(d.name.clone()));
            }
            let var = Var(i as u32);
            let mut neighbors = BTreeSet::new();
            for c in &constraints {
                let vs = c.vars();
                if vs.contains(&var) {
                    neighbors.extend(vs.into_iter().filter(|v| *v != var));
                }
            }
            subscribers.insert(var, neighbors.clone());
            index.insert(var, local.len());
            local.push(LocalVar {
                var,
                lo: d.lo,
                hi: d.hi,
                value: d.lo,
                priority: 0,
                neighbors,
                nogoods: Vec::new(),
                nogood_sent: BTreeSet::new(),
            });
        }
        let owner = problem.vars.iter().map(|d| d.owner).collect();
        Ok(AwcsNode {
            id,
            owner,
            local,
            index,
            constraints,
            view: HashMap::new(),
            subscribers,
            no_solution: false,
        })
    }
}

impl AwcsNode {
    /// Is local variable `x`'s current value consistent with what this node knows
    /// (higher-priority constraints and nogoods)? `None` if `x` is not this node's.
    pub fn is_consistent(&self, x: Var) -> Option<bool> {
        let i = *self.index.get(&x)?;
        Some(self.reason(i, self.local[i].value).is_none())
    }

    /// The nogoods stored at and sent by a local variable.
    pub fn nogoods_of(&self, x: Var) -> Option<(&[Nogood], Vec<&Nogood>)> {
        let l = &self.local[*self.index.get(&x)?];
        Some((&l.nogoods, l.nogood_sent.iter().collect()))
    }

    /// This node's variables as (variable, value, priority), for introspection.
    pub fn values(&self) -> Vec<(Var, i64, u64)> {
        self.local
            .iter()
            .map(|l| (l.var, l.value, l.priority))
            .collect()
    }

    /// This node's view of other nodes' variables as (variable, value, priority).
    pub fn view(&self) -> Vec<(Var, i64, u64)> {
        let mut view: Vec<(Var, i64, u64)> =
            self.view.iter().map(|(k, v)| (*k, v.0, v.1)).collect();
        view.sort();
        view
    }

    fn value_of(&self, x: Var) -> Option<(i64, u64)> {
        match self.index.get(&x) {
            Some(&i) => Some((self.local[i].value, self.local[i].priority)),
            None => self.view.get(&x).copied(),
        }
    }

    /// Does `a` (with priority pa) outrank `b`? Higher priority wins; ties go to the lower id.
    fn outranks(pa: u64, a: Var, pb: u64, b: Var) -> bool {
        (pa, std::cmp::Reverse(a.0)) > (pb, std::cmp::Reverse(b.0))
    }

    /// Why `v = d` is excluded, if it is: the other (variable, value) pairs of the first
    /// violated higher-priority constraint or matching nogood.
    fn reason(&self, li: usize, d: i64) -> Option<Nogood> {
        let lv = &self.local[li];
        let (me, mp) = (lv.var, lv.priority);
        for c in &self.constraints {
            let vs = c.vars();
            if !vs.contains(&me) {
                continue;
            }
            let others: BTreeSet<Var> = vs.into_iter().filter(|x| *x != me).collect();
            let mut pairs = Vec::new();
            let mut applies = true;
            for x in &others {
                match self.value_of(*x) {
                    Some((val, p)) if Self::outranks(p, *x, mp, me) => pairs.push((*x, val)),
                    _ => {
                        applies = false;
                        break;
                    }
                }
            }
            if !applies {
                continue;
            }
            let holds = c.holds(&|x: Var| {
                if x == me {
                    d
                } else {
                    pairs
                        .iter()
                        .find(|(y, _)| *y == x)
                        .map(|p| p.1)
                        .unwrap_or(0)
                }
            });
            if !holds {
                return Some(pairs);
            }
        }
        // A nogood is a constraint like any other: its lowest-priority variable checks it.
        for ng in &lv.nogoods {
            let mut others = Vec::new();
            let mut matches = true;
            for &(x, val) in ng {
                let cur = if x == me {
                    Some(d)
                } else {
                    match self.value_of(x) {
                        Some((v, p)) if Self::outranks(p, x, mp, me) => Some(v),
                        _ => None,
                    }
                };
                if cur != Some(val) {
                    matches = false;
                    break;
                }
                if x != me {
                    others.push((x, val));
                }
            }
            if matches {
                return Some(others);
            }
        }
        None
    }

    /// Conflicts of `v = d` with variables of lower priority (all known, all constraints).
    fn conflicts(&self, li: usize, d: i64) -> usize {
        let lv = &self.local[li];
        let me = lv.var;
        self.constraints
            .iter()
            .filter(|c| c.vars().contains(&me))
            .filter(|c| {
                let vals: Option<Vec<(Var, i64)>> = c
                    .vars()
                    .into_iter()
                    .filter(|x| *x != me)
                    .map(|x| self.value_of(x).map(|v| (x, v.0)))
                    .collect();
                match vals {
                    Some(vals) => !c.holds(&|x: Var| {
                        if x == me {
                            d
                        } else {
                            vals.iter().find(|(y, _)| *y == x).map(|p| p.1).unwrap_or(0)
                        }
                    }),
                    None => false,
                }
            })
            .count()
    }

    fn announce(&self, li: usize, out: &mut Vec<(NodeId, AwcsMsg)>, internal: &mut VecDeque<Var>) {
        let lv = &self.local[li];
        let mut sent_to: BTreeSet<NodeId> = BTreeSet::new();
        for s in self.subscribers.get(&lv.var).into_iter().flatten() {
            let o = self.owner[s.0 as usize];
            if o == self.id {
                internal.push_back(*s);
            } else if sent_to.insert(o) {
                out.push((
                    o,
                    AwcsMsg::Ok {
                        var: lv.var,
                        value: lv.value,
                        priority: lv.priority,
                    },
                ));
            }
        }
    }

    fn check(&mut self, li: usize, out: &mut Vec<(NodeId, AwcsMsg)>, internal: &mut VecDeque<Var>) {
        if self.no_solution {
            return;
        }
        let cur = self.local[li].value;
        if self.reason(li, cur).is_none() {
            return;
        }
        let (lo, hi) = (self.local[li].lo, self.local[li].hi);
        let mut best: Option<(usize, i64)> = None;
        let mut nogood: BTreeMap<Var, i64> = BTreeMap::new();
        for d in lo..=hi {
            match self.reason(li, d) {
                Some(r) => nogood.extend(r),
                None => {
                    let c = self.conflicts(li, d);
                    if best.is_none_or(|(bc, _)| c < bc) {
                        best = Some((c, d));
                    }
                }
            }
        }
        if let Some((_, d)) = best {
            self.local[li].value = d;
            self.announce(li, out, internal);
            return;
        }
        // Backtrack: no value is consistent.
        let ng: Nogood = nogood.into_iter().collect();
        if ng.is_empty() {
            self.no_solution = true;
            let mut nodes: Vec<NodeId> = self.owner.clone();
            nodes.sort_unstable();
            nodes.dedup();
            for n in nodes.into_iter().filter(|n| *n != self.id) {
                out.push((n, AwcsMsg::NoSolution));
            }
            return;
        }
        if !self.local[li].nogood_sent.insert(ng.clone()) {
            return;
        }
        let mut dests: BTreeSet<NodeId> = BTreeSet::new();
        for (x, _) in &ng {
            let o = self.owner[x.0 as usize];
            if o == self.id {
                if let Some(&xi) = self.index.get(x) {
                    self.take_nogood(xi, ng.clone(), out);
                    internal.push_back(*x);
                }
            } else {
                dests.insert(o);
            }
        }
        for o in dests {
            out.push((o, AwcsMsg::Nogood(ng.clone())));
        }
        let top = self.local[li]
            .neighbors
            .iter()
            .filter_map(|x| self.value_of(*x))
            .map(|v| v.1)
            .max()
            .unwrap_or(0);
        self.local[li].priority = top + 1;
        // Under its new priority the variable sees fewer constraints as binding: take a
        // value consistent with what still binds it if there is one, the fewest conflicts
        // first; then look at itself again, as its choice may still be excluded.
        let best = (lo..=hi)
            .min_by_key(|&d| (self.reason(li, d).is_some(), self.conflicts(li, d), d))
            .unwrap_or(lo);
        self.local[li].value = best;
        self.announce(li, out, internal);
        internal.push_back(self.local[li].var);
    }

    /// Records a nogood at local variable `xi`; links to variables it names but does not see.
    fn take_nogood(&mut self, xi: usize, ng: Nogood, out: &mut Vec<(NodeId, AwcsMsg)>) {
        let me = self.local[xi].var;
        for &(y, val) in &ng {
            if y == me || self.local[xi].neighbors.contains(&y) {
                continue;
            }
            self.local[xi].neighbors.insert(y);
            let o = self.owner[y.0 as usize];
            if o == self.id {
                self.subscribers.entry(y).or_default().insert(me);
            } else {
                self.view.entry(y).or_insert((val, 0));
                out.push((
                    o,
                    AwcsMsg::AddLink {
                        var: y,
                        requester: me,
                    },
                ));
            }
        }
        if !self.local[xi].nogoods.contains(&ng) {
            self.local[xi].nogoods.push(ng);
        }
    }

    /// Runs checks until no local variable changes.
    fn settle(&mut self, mut internal: VecDeque<Var>, out: &mut Vec<(NodeId, AwcsMsg)>) {
        let mut guard = 0usize;
        while let Some(x) = internal.pop_front() {
            guard += 1;
            if guard > 1_000_000 {
                break;
            }
            // Every local variable that sees x re-checks.
            let watchers: Vec<usize> = (0..self.local.len())
                .filter(|&i| self.local[i].neighbors.contains(&x) || self.local[i].var == x)
                .collect();
            for i in watchers {
                self.check(i, out, &mut internal);
            }
        }
    }
}

impl DisCspNode for AwcsNode {
    type Msg = AwcsMsg;

    fn start(&mut self) -> Vec<(NodeId, AwcsMsg)> {
        let mut out = Vec::new();
        let mut internal = VecDeque::new();
        for i in 0..self.local.len() {
            let best = (self.local[i].lo..=self.local[i].hi)
                .find(|&d| self.reason(i, d).is_none())
                .unwrap_or(self.local[i].lo);
            self.local[i].value = best;
            self.announce(i, &mut out, &mut internal);
            internal.push_back(self.local[i].var);
        }
        self.settle(internal, &mut out);
        out
    }

    fn handle(&mut self, _from: NodeId, msg: AwcsMsg) -> Vec<(NodeId, AwcsMsg)> {
        let mut out = Vec::new();
        let mut internal = VecDeque::new();
        match msg {
            AwcsMsg::Ok {
                var,
                value,
                priority,
            } => {
                self.view.insert(var, (value, priority));
                internal.push_back(var);
            }
            AwcsMsg::Nogood(ng) => {
                for (x, _) in ng.clone() {
                    if let Some(&xi) = self.index.get(&x) {
                        self.take_nogood(xi, ng.clone(), &mut out);
                        internal.push_back(x);
                    }
                }
            }
            AwcsMsg::AddLink { var, requester } => {
                self.subscribers.entry(var).or_default().insert(requester);
                if let Some(&i) = self.index.get(&var) {
                    let lv = &self.local[i];
                    out.push((
                        self.owner[requester.0 as usize],
                        AwcsMsg::Ok {
                            var,
                            value: lv.value,
                            priority: lv.priority,
                        },
                    ));
                }
            }
            AwcsMsg::NoSolution => self.no_solution = true,
        }
        self.settle(internal, &mut out);
        out
    }

    fn result(&self) -> NodeResult {
        if self.no_solution {
            NodeResult::NoSolution
        } else {
            NodeResult::Values(self.local.iter().map(|l| (l.var, l.value)).collect())
        }
    }

    fn kind(msg: &AwcsMsg) -> &'static str {
        match msg {
            AwcsMsg::Ok { .. } => "ok?",
            AwcsMsg::Nogood(_) => "nogood",
            AwcsMsg::AddLink { .. } => "add-link",
            AwcsMsg::NoSolution => "no-solution",
        }
    }
}

// ---------------------------------------------------------------------------------------
// Distributed bounds propagation

/// Bounds messages between nodes.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub enum BoundsMsg {
    /// `var`'s lower bound is now at least `lower`.
    Lower { var: Var, lower: i64 },
    /// A bound passed its limit: no solution.
    NoSolution,
}

/// `t[to] ≥ t[from] + gap`; `None` is the origin (0).
#[derive(Debug, Clone, Copy)]
struct Gap {
    from: Option<Var>,
    to: Option<Var>,
    gap: i64,
}

/// A bounds-propagation node.
#[derive(Debug)]
pub struct BoundsNode {
    id: NodeId,
    mine: Vec<Var>,
    lower: HashMap<Var, i64>,
    upper: HashMap<Var, i64>,
    /// Gaps whose head is one of this node's variables.
    incoming: Vec<Gap>,
    /// `incoming` indexed by tail (`None`: the origin), for propagation by worklist.
    by_tail: HashMap<Option<Var>, Vec<usize>>,
    /// For each of this node's variables, the nodes that need its lower bound.
    audience: HashMap<Var, BTreeSet<NodeId>>,
    horizon: i64,
    no_solution: bool,
    all_nodes: usize,
}

/// The distributed bounds strategy (difference constraints only).
#[derive(Debug)]
pub struct Bounds;

impl Strategy for Bounds {
    type Node = BoundsNode;
    const NAME: &'static str = "bounds";
    fn node(problem: &Problem, id: NodeId) -> Result<BoundsNode, ProblemError> {
        let mut gaps = Vec::new();
        for (index, c) in problem.constraints.iter().enumerate() {
            let parts = crate::temporal::gaps_of(c).ok_or_else(|| ProblemError::NotTemporal {
                index,
                constraint: format!("{c:?}"),
            })?;
            gaps.extend(
                parts
                    .into_iter()
                    .map(|(from, to, gap)| Gap { from, to, gap }),
            );
        }
        for d in &problem.vars {
            if d.lo > d.hi {
                return Err(ProblemError::EmptyDomain(d.name.clone()));
            }
        }
        let horizon: i64 = gaps.iter().map(|g| g.gap.max(0)).sum::<i64>()
            + problem.vars.iter().map(|d| d.lo.max(0)).max().unwrap_or(0);
        let owner: Vec<NodeId> = problem.vars.iter().map(|d| d.owner).collect();
        let mine: Vec<Var> = (0..problem.vars.len())
            .filter(|&i| owner[i] == id)
            .map(|i| Var(i as u32))
            .collect();
        let mut lower = HashMap::new();
        let mut upper = HashMap::new();
        for &v in &mine {
            let d = &problem.vars[v.0 as usize];
            lower.insert(v, d.lo.max(0));
            upper.insert(v, d.hi);
        }
        let mut incoming = Vec::new();
        let mut audience: HashMap<Var, BTreeSet<NodeId>> = HashMap::new();
        for g in gaps {
            let head_mine = g.to.is_some_and(|v| owner[v.0 as usize] == id);
            if head_mine {
                incoming.push(g);
            }
            if let (Some(f), Some(t)) = (g.from, g.to) {
                if owner[f.0 as usize] == id && owner[t.0 as usize] != id {
                    audience.entry(f).or_default().insert(owner[t.0 as usize]);
                }
            }
            // Upper bounds: t[origin] ≥ t[from] + gap, i.e. t[from] ≤ -gap.
            if g.to.is_none() {
                if let Some(f) = g.from {
                    if owner[f.0 as usize] == id {
                        let u = upper.entry(f).or_insert(i64::MAX);
                        *u = (*u).min(-g.gap);
                    }
                }
            }
        }
        let mut by_tail: HashMap<Option<Var>, Vec<usize>> = HashMap::new();
        for (i, g) in incoming.iter().enumerate() {
            by_tail.entry(g.from).or_default().push(i);
        }
        Ok(BoundsNode {
            id,
            mine,
            lower,
            upper,
            incoming,
            by_tail,
            audience,
            horizon,
            no_solution: false,
            all_nodes: problem.nodes(),
        })
    }
}

impl BoundsNode {
    /// Raises lower bounds along the gaps leaving `seeds` (variables whose bound is new or
    /// higher; `None` is the origin), transitively within this node, and tells the nodes
    /// that need them about every bound that rose. A worklist: each gap is looked at only
    /// when its tail's bound rose, not in sweeps over all of them.
    fn propagate(
        &mut self,
        seeds: impl IntoIterator<Item = Option<Var>>,
        out: &mut Vec<(NodeId, BoundsMsg)>,
    ) {
        if self.no_solution {
            return;
        }
        let mut changed: BTreeSet<Var> = BTreeSet::new();
        let mut work: Vec<Option<Var>> = seeds.into_iter().collect();
        while let Some(tail) = work.pop() {
            let base = match tail {
                None => 0,
                Some(f) => match self.lower.get(&f) {
                    Some(b) => *b,
                    None => continue,
                },
            };
            let Some(gaps) = self.by_tail.get(&tail) else {
                continue;
            };
            for &gi in gaps {
                let g = self.incoming[gi];
                let Some(to) = g.to else { continue };
                let need = base.saturating_add(g.gap);
                let cur = self.lower.get(&to).copied().unwrap_or(0);
                if need > cur {
                    self.lower.insert(to, need);
                    changed.insert(to);
                    if need > self.horizon
                        || need > self.upper.get(&to).copied().unwrap_or(i64::MAX)
                    {
                        self.fail(out);
                        return;
                    }
                    work.push(Some(to));
                }
            }
        }
        for v in changed {
            for &n in self.audience.get(&v).into_iter().flatten() {
                out.push((
                    n,
                    BoundsMsg::Lower {
                        var: v,
                        lower: self.lower[&v],
                    },
                ));
            }
        }
    }

    fn fail(&mut self, out: &mut Vec<(NodeId, BoundsMsg)>) {
        self.no_solution = true;
        for n in (0..self.all_nodes).filter(|n| *n != self.id) {
            out.push((n, BoundsMsg::NoSolution));
        }
    }
}

impl DisCspNode for BoundsNode {
    type Msg = BoundsMsg;

    fn start(&mut self) -> Vec<(NodeId, BoundsMsg)> {
        let mut out = Vec::new();
        // Announce the starting bounds, then propagate.
        for &v in &self.mine.clone() {
            for &n in self.audience.get(&v).into_iter().flatten() {
                out.push((
                    n,
                    BoundsMsg::Lower {
                        var: v,
                        lower: self.lower[&v],
                    },
                ));
            }
        }
        for &v in &self.mine {
            if self.lower.get(&v).copied().unwrap_or(0)
                > self.upper.get(&v).copied().unwrap_or(i64::MAX)
            {
                self.fail(&mut out);
                return out;
            }
        }
        let seeds: Vec<Option<Var>> = std::iter::once(None)
            .chain(self.mine.iter().map(|&v| Some(v)))
            .collect();
        self.propagate(seeds, &mut out);
        out
    }

    fn handle(&mut self, _from: NodeId, msg: BoundsMsg) -> Vec<(NodeId, BoundsMsg)> {
        let mut out = Vec::new();
        match msg {
            BoundsMsg::Lower { var, lower } => {
                let raised = match self.lower.get(&var) {
                    None => true,
                    Some(&cur) => lower > cur,
                };
                if raised {
                    self.lower.insert(var, lower);
                    self.propagate([Some(var)], &mut out);
                }
            }
            BoundsMsg::NoSolution => self.no_solution = true,
        }
        out
    }

    fn result(&self) -> NodeResult {
        if self.no_solution {
            NodeResult::NoSolution
        } else {
            NodeResult::Values(self.mine.iter().map(|v| (*v, self.lower[v])).collect())
        }
    }

    fn kind(msg: &BoundsMsg) -> &'static str {
        match msg {
            BoundsMsg::Lower { .. } => "bound",
            BoundsMsg::NoSolution => "no-solution",
        }
    }
}
