//! [`Bounds`]: distributed bounds propagation for difference constraints (see the module
//! doc of [`super`]).

use super::*;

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
    /// This node's variables whose lower bound rose since the last flush.
    dirty: BTreeSet<Var>,
}

/// The horizon a bounds node computes from the whole `problem` (the sum of positive gaps
/// and the latest lower bound), `None` if a constraint is not a difference constraint.
pub(super) fn horizon_of(problem: &Problem) -> Option<i64> {
    let mut sum = 0i64;
    for c in &problem.constraints {
        for (_, _, gap) in crate::temporal::gaps_of(c)? {
            sum = sum.saturating_add(gap.max(0));
        }
    }
    Some(sum.saturating_add(problem.vars.iter().map(|d| d.lo.max(0)).max().unwrap_or(0)))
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
        let horizon = problem.horizon.unwrap_or_else(|| {
            gaps.iter().map(|g| g.gap.max(0)).sum::<i64>()
                + problem.vars.iter().map(|d| d.lo.max(0)).max().unwrap_or(0)
        });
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
            dirty: BTreeSet::new(),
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
        // Sent when flushed: a bound raised again by the messages still waiting goes out
        // once, with its latest value.
        self.dirty.extend(changed);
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

    fn flush(&mut self) -> Vec<(NodeId, BoundsMsg)> {
        let mut out = Vec::new();
        if self.no_solution {
            self.dirty.clear();
            return out;
        }
        for v in std::mem::take(&mut self.dirty) {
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
        out
    }

    fn pending(&self) -> bool {
        !self.no_solution && !self.dirty.is_empty()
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
