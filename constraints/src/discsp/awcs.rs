//! [`Awcs`]: Yokoo's asynchronous weak-commitment search over a node's several variables
//! (see the module doc of [`super`]).

use super::*;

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
