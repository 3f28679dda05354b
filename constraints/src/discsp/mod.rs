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

mod awcs;
mod bounds;
mod sim;

pub use awcs::{Awcs, AwcsMsg, AwcsNode};
pub use bounds::{Bounds, BoundsMsg, BoundsNode};
pub use sim::*;

/// A node (one per platform).
pub type NodeId = usize;

/// A variable of a distributed problem.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct VarDef {
    pub name: String,
    pub owner: NodeId,
    pub lo: i64,
    pub hi: i64,
}

/// A distributed CSP: variable `i` is `Var(i)`.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Problem {
    pub vars: Vec<VarDef>,
    pub constraints: Vec<Constraint>,
    /// A bound on the earliest times of a solution for [`Bounds`], which otherwise computes
    /// one from the constraints and domains it is given: [`Problem::part`] sets it from the
    /// whole problem, so that a node given only its part bounds its search as it would
    /// with the whole.
    #[serde(default)]
    pub horizon: Option<i64>,
}

/// The most nodes a problem may spread its variables over (a node is a platform).
pub const MAX_NODES: usize = 1 << 12;

/// Why a problem received from elsewhere (a peer's message) cannot be run.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum Malformed {
    #[error("{0} variables, more than the {max} a problem may hold", max = crate::limits::MAX_POINTS)]
    TooManyVars(usize),
    #[error("variable {var} belongs to node {owner}, past the {max} nodes a problem may have", max = MAX_NODES)]
    Owner { var: usize, owner: NodeId },
    #[error("variable {var}'s domain {lo}..={hi} is outside ±{max}", max = crate::limits::MAX_TIME)]
    Domain { var: usize, lo: i64, hi: i64 },
    #[error("constraint {index} names variable {var}, but there are {vars}")]
    UnknownVar { index: usize, var: u32, vars: usize },
    #[error("constraint {index}: {what} {value} is outside ±{max}")]
    Number {
        index: usize,
        what: &'static str,
        value: i64,
        max: i64,
    },
    #[error("constraint {index} nests deeper than {max} levels", max = MAX_NESTING)]
    Nesting { index: usize },
    #[error("node {node} of a problem with {nodes} nodes")]
    Node { node: NodeId, nodes: usize },
    #[error("the horizon {0} is outside ±{max}", max = crate::limits::MAX_TIME)]
    Horizon(i64),
}

/// How deep a received constraint may nest `Or` and `Implies`.
pub const MAX_NESTING: usize = 32;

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

    /// What node `node` needs of the problem, and nothing more: every variable (so that
    /// numbering stays the same), its own with their domains and every other node's with
    /// the problem's whole range in place of its domain, only the constraints that touch
    /// its own variables, and the horizon of the whole problem. A strategy's node built
    /// from the part behaves exactly as one built from the whole: both strategies read
    /// only their own variables' domains and the constraints touching them.
    pub fn part(&self, node: NodeId) -> Problem {
        let lo = self.vars.iter().map(|d| d.lo).min().unwrap_or(0);
        let hi = self.vars.iter().map(|d| d.hi).max().unwrap_or(0);
        Problem {
            vars: self
                .vars
                .iter()
                .map(|d| {
                    if d.owner == node {
                        d.clone()
                    } else {
                        VarDef {
                            name: d.name.clone(),
                            owner: d.owner,
                            lo,
                            hi,
                        }
                    }
                })
                .collect(),
            constraints: self.touching(node),
            horizon: self.horizon.or_else(|| bounds::horizon_of(self)),
        }
    }

    /// Checks a problem that came from elsewhere before any node is built from it:
    /// variables, owners, domains, constants and coefficients within rade's limits, every
    /// constraint naming known variables, nesting bounded, and `node` one of its nodes.
    pub fn check(&self, node: NodeId) -> Result<(), Malformed> {
        use crate::limits::{time_ok, MAX_COEFFICIENT, MAX_POINTS, MAX_TIME};
        if self.vars.len() > MAX_POINTS {
            return Err(Malformed::TooManyVars(self.vars.len()));
        }
        for (var, d) in self.vars.iter().enumerate() {
            if d.owner >= MAX_NODES {
                return Err(Malformed::Owner {
                    var,
                    owner: d.owner,
                });
            }
            if !time_ok(d.lo) || !time_ok(d.hi) {
                return Err(Malformed::Domain {
                    var,
                    lo: d.lo,
                    hi: d.hi,
                });
            }
        }
        if let Some(h) = self.horizon.filter(|h| !time_ok(*h)) {
            return Err(Malformed::Horizon(h));
        }
        if node >= self.nodes() {
            return Err(Malformed::Node {
                node,
                nodes: self.nodes(),
            });
        }
        fn walk(c: &Constraint, index: usize, depth: usize, vars: usize) -> Result<(), Malformed> {
            if depth > MAX_NESTING {
                return Err(Malformed::Nesting { index });
            }
            let var = |x: Var| {
                if (x.0 as usize) < vars {
                    Ok(())
                } else {
                    Err(Malformed::UnknownVar {
                        index,
                        var: x.0,
                        vars,
                    })
                }
            };
            let number = |what: &'static str, value: i64, max: i64| {
                if (-max..=max).contains(&value) {
                    Ok(())
                } else {
                    Err(Malformed::Number {
                        index,
                        what,
                        value,
                        max,
                    })
                }
            };
            match c {
                Constraint::Linear { expr, .. } => {
                    number("a constant", expr.constant, MAX_TIME)?;
                    for &(a, x) in &expr.terms {
                        number("a coefficient", a, MAX_COEFFICIENT)?;
                        var(x)?;
                    }
                }
                Constraint::Quotient {
                    end,
                    start,
                    amount,
                    speed,
                } => {
                    number("an amount", *amount, MAX_TIME)?;
                    for x in [end, start, speed] {
                        var(*x)?;
                    }
                }
                Constraint::Or(cs) => {
                    for c in cs {
                        walk(c, index, depth + 1, vars)?;
                    }
                }
                Constraint::Implies(a, b) => {
                    walk(a, index, depth + 1, vars)?;
                    walk(b, index, depth + 1, vars)?;
                }
            }
            Ok(())
        }
        for (index, c) in self.constraints.iter().enumerate() {
            walk(c, index, 0, self.vars.len())?;
        }
        Ok(())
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
    /// Messages the node held back to send the latest of several at once ([`Bounds`]
    /// sends each lower bound that rose only when flushed, so that bounds raised again by
    /// the messages already waiting for it go out once). A driver flushes a node that has
    /// some ([`DisCspNode::pending`]) once it has no message waiting for it; until then the
    /// node is not passive. By default nothing is held.
    fn flush(&mut self) -> Vec<(NodeId, Self::Msg)> {
        Vec::new()
    }
    /// Does the node hold messages back?
    fn pending(&self) -> bool {
        false
    }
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
        if self.deficit == 0 && self.engaged && !self.inner.pending() {
            if self.id == 0 {
                self.terminated = true;
            } else if let Some(p) = self.parent.take() {
                self.engaged = false;
                out.push((p, Wrapped::Ack));
            }
        }
        out
    }

    /// Does the node hold messages back ([`DisCspNode::flush`])?
    pub fn pending(&self) -> bool {
        self.inner.pending()
    }

    /// Sends what the node held back: call it once no message is waiting for the node.
    pub fn flush(&mut self) -> Vec<(NodeId, Wrapped<N::Msg>)> {
        let held = self.inner.flush();
        let out = self.wrap(held);
        self.settle(out)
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
