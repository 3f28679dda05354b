//! From a TST to its constraint network (thesis sections 3.3 and 4.1).
//!
//! The network holds, for every node, the structural temporal constraints of its kind
//! (section 3.2's `cons_tau` form, with `≤` throughout: a sequence's children run one after
//! the other inside its interval; a concurrent node's children run inside its interval),
//! the node's own `where` constraints, and, for allocated elementary actions, whatever
//! resource constraints the caller supplies (the platform's capability model, section
//! 5.4.4). Loop and select nodes are not yet expanded: the loop body and both branches of a
//! select are constrained to lie inside the node's interval. Constraints over platform
//! variables (`.P`) are allocation constraints and are kept apart in
//! [`Network::platform_constraints`].

use std::collections::HashMap;
use std::fmt;

use rade_constraints::expr::{instantiate, Env, Expr, InstantiateError, Relation};
use rade_constraints::temporal::{Conflict, Point, Stn};
use rade_constraints::{Cmp, Solver, Var};

use crate::model::{Node, Task};

/// Where a constraint of the network comes from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Origin {
    /// The structure of a composite node (`sequence`, `concurrent`, `while`, `if`).
    Structure { node: String, kind: String },
    /// A node's `where` clause.
    Node { node: String },
    /// A platform's resource model for an allocated node.
    Resource { node: String, platform: String },
}

impl fmt::Display for Origin {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Origin::Structure { node, kind } => write!(f, "{node}: {kind}"),
            Origin::Node { node } => write!(f, "{node}: where"),
            Origin::Resource { node, platform } => write!(f, "{node}: resources of {platform}"),
        }
    }
}

/// One constraint of the network.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NetConstraint {
    pub relation: Relation,
    pub origin: Origin,
}

/// The constraint network of a TST.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Network {
    /// Every variable, in order of first appearance.
    pub variables: Vec<String>,
    pub constraints: Vec<NetConstraint>,
    /// Constraints over platform variables.
    pub platform_constraints: Vec<NetConstraint>,
}

/// Errors turning a network into solver input.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum NetworkError {
    #[error("{origin}: {source}")]
    Instantiate {
        origin: String,
        source: InstantiateError,
    },
    #[error(
        "{origin}: `{relation}` is not a difference constraint, which a temporal network needs"
    )]
    NotTemporal { origin: String, relation: String },
    #[error("the temporal network is inconsistent: {0}")]
    Inconsistent(Conflict),
}

/// One side of a constraint on platform variables: another node's platform, or a platform
/// named outright.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PlatformTerm {
    /// `M.P`: the platform node `M` is allocated to.
    Node(String),
    /// A platform's name.
    Named(String),
}

/// A constraint on a node's platform (thesis section 3.3: `tau2.P != tau3.P`): node `node`
/// is allocated to the same platform as `other` (`equal`) or to another one.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PlatformRelation {
    pub node: String,
    pub equal: bool,
    pub other: PlatformTerm,
}

/// `N.P = M.P`, `N.P != M.P`, `N.P = name` or `N.P != name` (either way round) as a
/// [`PlatformRelation`]; `None` for any other relation.
pub fn platform_relation(r: &Relation) -> Option<PlatformRelation> {
    let equal = match r.cmp {
        Cmp::Eq => true,
        Cmp::Ne => false,
        _ => return None,
    };
    let var = |e: &Expr| match e {
        Expr::Name(n) => n.strip_suffix(".P").map(str::to_string),
        _ => None,
    };
    let named = |e: &Expr| match e {
        Expr::Name(n) if !n.contains('.') => Some(n.clone()),
        _ => None,
    };
    let (node, other) = match (var(&r.lhs), var(&r.rhs)) {
        (Some(a), Some(b)) => (a, PlatformTerm::Node(b)),
        (Some(a), None) => (a, PlatformTerm::Named(named(&r.rhs)?)),
        (None, Some(b)) => (b, PlatformTerm::Named(named(&r.lhs)?)),
        (None, None) => return None,
    };
    Some(PlatformRelation { node, equal, other })
}

fn le(a: &str, b: &str) -> Relation {
    Relation {
        lhs: Expr::name(a),
        cmp: Cmp::Le,
        rhs: Expr::name(b),
    }
}

/// The network of `root` without resource constraints.
pub fn derive(root: &Node) -> Network {
    derive_with(root, &mut |_| Vec::new())
}

/// The network of `root`; `resources` gives the resource constraints of an allocated leaf.
pub fn derive_with(root: &Node, resources: &mut dyn FnMut(&Node) -> Vec<Relation>) -> Network {
    let mut net = Network::default();
    if root.is_leaf() {
        net.push(
            le(&root.start(), &root.end()),
            Origin::Structure {
                node: root.name.clone(),
                kind: root.kind().into(),
            },
        );
    }
    walk(root, &mut net, resources);
    // Every name was pushed as it came; the first appearance of each is kept (a set, not a
    // scan of the list per name, which is quadratic in a wide TST).
    let mut seen = std::collections::HashSet::new();
    net.variables.retain(|v| seen.insert(v.clone()));
    net
}

fn walk(n: &Node, net: &mut Network, resources: &mut dyn FnMut(&Node) -> Vec<Relation>) {
    let origin = || Origin::Structure {
        node: n.name.clone(),
        kind: n.kind().to_string(),
    };
    match &n.task {
        Task::Sequence(children) => {
            if let Some(first) = children.first() {
                net.push(le(&n.start(), &first.start()), origin());
            }
            for (i, c) in children.iter().enumerate() {
                net.push(le(&c.start(), &c.end()), origin());
                if let Some(next) = children.get(i + 1) {
                    net.push(le(&c.end(), &next.start()), origin());
                }
            }
            if let Some(last) = children.last() {
                net.push(le(&last.end(), &n.end()), origin());
            }
        }
        Task::Concurrent(_) | Task::Loop { .. } | Task::Select { .. } => {
            for c in n.children() {
                net.push(le(&n.start(), &c.start()), origin());
                net.push(le(&c.start(), &c.end()), origin());
                net.push(le(&c.end(), &n.end()), origin());
            }
        }
        Task::Goal { .. } | Task::Action { .. } => {}
    }
    for r in &n.constraints {
        net.push(
            r.clone(),
            Origin::Node {
                node: n.name.clone(),
            },
        );
    }
    if let (true, Some(p)) = (n.is_leaf(), &n.platform) {
        for r in resources(n) {
            net.push(
                r,
                Origin::Resource {
                    node: n.name.clone(),
                    platform: p.clone(),
                },
            );
        }
    }
    for c in n.children() {
        walk(c, net, resources);
    }
}

impl Network {
    fn push(&mut self, relation: Relation, origin: Origin) {
        let mut names = Vec::new();
        relation.lhs.names(&mut names);
        relation.rhs.names(&mut names);
        let platform = names.iter().any(|n| n.ends_with(".P"));
        // Duplicates are dropped once the network is whole (`derive_with`).
        self.variables
            .extend(names.into_iter().filter(|n| !n.ends_with(".P")));
        let c = NetConstraint { relation, origin };
        if platform {
            self.platform_constraints.push(c);
        } else {
            self.constraints.push(c);
        }
    }

    /// The relations from one origin node's `where` clauses and structure.
    pub fn of_node(&self, node: &str) -> Vec<&Relation> {
        self.constraints
            .iter()
            .filter(|c| match &c.origin {
                Origin::Structure { node: n, .. }
                | Origin::Node { node: n }
                | Origin::Resource { node: n, .. } => n == node,
            })
            .map(|c| &c.relation)
            .collect()
    }

    /// The network as a local solver problem: every variable gets the domain
    /// `lo..=hi`; names that `env` knows as constants are constants.
    pub fn to_solver(
        &self,
        lo: i64,
        hi: i64,
        constants: &dyn Fn(&str) -> Option<i64>,
    ) -> Result<(Solver, HashMap<String, Var>), NetworkError> {
        let mut s = Solver::new();
        let mut vars = HashMap::new();
        for v in &self.variables {
            if constants(v).is_none() {
                vars.insert(v.clone(), s.new_var(v.clone(), lo, hi));
            }
        }
        struct E<'a>(&'a HashMap<String, Var>, &'a dyn Fn(&str) -> Option<i64>);
        impl Env for E<'_> {
            fn var(&self, n: &str) -> Option<Var> {
                self.0.get(n).copied()
            }
            fn constant(&self, n: &str) -> Option<i64> {
                (self.1)(n)
            }
        }
        let env = E(&vars, constants);
        for c in &self.constraints {
            let k = instantiate(&c.relation, &env).map_err(|source| NetworkError::Instantiate {
                origin: c.origin.to_string(),
                source,
            })?;
            s.add(k);
        }
        Ok((s, vars))
    }

    /// The network as a temporal network, if every constraint is a difference constraint.
    /// Times are ≥ 0 from the origin (the mission start).
    pub fn to_stn(
        &self,
        constants: &dyn Fn(&str) -> Option<i64>,
    ) -> Result<(Stn, HashMap<String, Point>), NetworkError> {
        let (solver, vars) = self.to_solver(0, i64::MAX / 4, constants)?;
        let mut stn = Stn::new();
        let mut points: HashMap<Var, Point> = HashMap::new();
        let mut names: Vec<(&String, &Var)> = vars.iter().collect();
        names.sort_by_key(|(_, v)| **v);
        let mut by_name = HashMap::new();
        for (n, v) in names {
            let p = stn.add_point();
            points.insert(*v, p);
            by_name.insert(n.clone(), p);
        }
        for ((_, c), nc) in solver.constraints().zip(&self.constraints) {
            match stn.add_constraint(c, |v| points[&v]) {
                Ok(Some(_)) => {}
                Ok(None) => {
                    return Err(NetworkError::NotTemporal {
                        origin: nc.origin.to_string(),
                        relation: nc.relation.to_string(),
                    })
                }
                Err(conflict) => return Err(NetworkError::Inconsistent(conflict)),
            }
        }
        Ok((stn, by_name))
    }
}

impl fmt::Display for Network {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for c in self.constraints.iter().chain(&self.platform_constraints) {
            writeln!(f, "{}    # {}", c.relation, c.origin)?;
        }
        Ok(())
    }
}
