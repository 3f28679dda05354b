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
    /// The constraints that mention it (indices into the node's constraints).
    touching: Vec<usize>,
}

/// A local variable's checks, prepared by [`AwcsNode::frame`].
struct Frame {
    me: Var,
    /// The constraints whose other variables are all known, in order, with their values
    /// and whether they bind it (every other variable of higher priority).
    known: Vec<(usize, Nogood, bool)>,
    /// The nogoods whose other variables hold their values at higher priority: the others,
    /// and the value of this variable they exclude (`None`: every value).
    nogoods: Vec<(Nogood, Option<i64>)>,
}

/// Does `c` hold with `me = d` and the others' values in `pairs`?
fn holds_with(c: &Constraint, me: Var, d: i64, pairs: &[(Var, i64)]) -> bool {
    c.holds(&|x: Var| {
        if x == me {
            d
        } else {
            pairs.iter().find(|(y, _)| *y == x).map_or(0, |p| p.1)
        }
    })
}

/// An AWCS node.
#[derive(Debug)]
pub struct AwcsNode {
    id: NodeId,
    owner: Vec<NodeId>,
    local: Vec<LocalVar>,
    /// Each variable's place among the local ones, by variable number.
    index: Vec<Option<usize>>,
    constraints: Vec<Constraint>,
    /// Each constraint's variables, sorted, each once.
    cvars: Vec<Vec<Var>>,
    /// The latest (value, priority) of every variable this node hears of.
    view: Vec<Option<(i64, u64)>>,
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
        let cvars: Vec<Vec<Var>> = constraints
            .iter()
            .map(|c| {
                let mut vs = c.vars();
                vs.sort_unstable();
                vs.dedup();
                vs
            })
            .collect();
        let mut local = Vec::new();
        let mut index = vec![None; problem.vars.len()];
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
            let mut touching = Vec::new();
            for (ci, vs) in cvars.iter().enumerate() {
                if vs.binary_search(&var).is_ok() {
                    neighbors.extend(vs.iter().copied().filter(|v| *v != var));
                    touching.push(ci);
                }
            }
            subscribers.insert(var, neighbors.clone());
            index[i] = Some(local.len());
            local.push(LocalVar {
                var,
                lo: d.lo,
                hi: d.hi,
                value: d.lo,
                priority: 0,
                neighbors,
                nogoods: Vec::new(),
                nogood_sent: BTreeSet::new(),
                touching,
            });
        }
        let owner = problem.vars.iter().map(|d| d.owner).collect();
        Ok(AwcsNode {
            id,
            owner,
            local,
            index,
            constraints,
            cvars,
            view: vec![None; problem.vars.len()],
            subscribers,
            no_solution: false,
        })
    }
}

impl AwcsNode {
    /// Is local variable `x`'s current value consistent with what this node knows
    /// (higher-priority constraints and nogoods)? `None` if `x` is not this node's.
    pub fn is_consistent(&self, x: Var) -> Option<bool> {
        let i = self.local_index(x)?;
        Some(!self.excluded_now(i, self.local[i].value))
    }

    /// The nogoods stored at and sent by a local variable.
    pub fn nogoods_of(&self, x: Var) -> Option<(&[Nogood], Vec<&Nogood>)> {
        let l = &self.local[self.local_index(x)?];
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
        let mut view: Vec<(Var, i64, u64)> = self
            .view
            .iter()
            .enumerate()
            .filter_map(|(k, v)| v.map(|v| (Var(k as u32), v.0, v.1)))
            .collect();
        view.sort();
        view
    }

    fn value_of(&self, x: Var) -> Option<(i64, u64)> {
        match self.local_index(x) {
            Some(i) => Some((self.local[i].value, self.local[i].priority)),
            None => self.view.get(x.0 as usize).copied().flatten(),
        }
    }

    fn local_index(&self, x: Var) -> Option<usize> {
        self.index.get(x.0 as usize).copied().flatten()
    }

    /// Does `a` (with priority pa) outrank `b`? Higher priority wins; ties go to the lower id.
    fn outranks(pa: u64, a: Var, pb: u64, b: Var) -> bool {
        (pa, std::cmp::Reverse(a.0)) > (pb, std::cmp::Reverse(b.0))
    }

    /// What the checks of local variable `li` need of the other variables, gathered once:
    /// it does not depend on the value tried, only on the values and priorities known.
    fn frame(&self, li: usize) -> Frame {
        let lv = &self.local[li];
        let (me, mp) = (lv.var, lv.priority);
        let mut frame = Frame {
            me,
            known: Vec::new(),
            nogoods: Vec::new(),
        };
        for &ci in &lv.touching {
            let mut pairs = Vec::new();
            let (mut known, mut higher) = (true, true);
            for &x in &self.cvars[ci] {
                if x == me {
                    continue;
                }
                match self.value_of(x) {
                    Some((val, p)) => {
                        higher &= Self::outranks(p, x, mp, me);
                        pairs.push((x, val));
                    }
                    None => {
                        known = false;
                        break;
                    }
                }
            }
            if known {
                frame.known.push((ci, pairs, higher));
            }
        }
        // A nogood is a constraint like any other: its lowest-priority variable checks it.
        'nogoods: for ng in &lv.nogoods {
            let mut others = Vec::new();
            let mut mine: Option<i64> = None;
            for &(x, val) in ng {
                if x == me {
                    if mine.is_some_and(|m| m != val) {
                        continue 'nogoods;
                    }
                    mine = Some(val);
                    continue;
                }
                match self.value_of(x) {
                    Some((v, p)) if Self::outranks(p, x, mp, me) && v == val => {
                        others.push((x, val))
                    }
                    _ => continue 'nogoods,
                }
            }
            frame.nogoods.push((others, mine));
        }
        frame
    }

    /// Why `v = d` is excluded, if it is: the other (variable, value) pairs of the first
    /// violated higher-priority constraint or matching nogood.
    fn reason(&self, frame: &Frame, d: i64) -> Option<Nogood> {
        for (ci, pairs, _) in frame.known.iter().filter(|k| k.2) {
            if !holds_with(&self.constraints[*ci], frame.me, d, pairs) {
                return Some(pairs.clone());
            }
        }
        frame
            .nogoods
            .iter()
            .find(|(_, mine)| mine.is_none_or(|m| m == d))
            .map(|(others, _)| others.clone())
    }

    /// Is `v = d` excluded? As [`Self::reason`], without building the reason.
    fn excluded(&self, frame: &Frame, d: i64) -> bool {
        frame.known.iter().any(|(ci, pairs, binds)| {
            *binds && !holds_with(&self.constraints[*ci], frame.me, d, pairs)
        }) || frame
            .nogoods
            .iter()
            .any(|(_, mine)| mine.is_none_or(|m| m == d))
    }

    /// Is local variable `li`'s value `d` excluded? As [`Self::excluded`] without a frame:
    /// most checks find the current value still consistent, and allocate nothing.
    fn excluded_now(&self, li: usize, d: i64) -> bool {
        let lv = &self.local[li];
        let (me, mp) = (lv.var, lv.priority);
        let value = |x: Var| {
            if x == me {
                d
            } else {
                self.value_of(x).map_or(0, |v| v.0)
            }
        };
        let binds = |ci: usize| {
            self.cvars[ci].iter().all(|&x| {
                x == me
                    || self
                        .value_of(x)
                        .is_some_and(|(_, p)| Self::outranks(p, x, mp, me))
            })
        };
        lv.touching
            .iter()
            .any(|&ci| binds(ci) && !self.constraints[ci].holds(&value))
            || lv.nogoods.iter().any(|ng| {
                ng.iter().all(|&(x, val)| {
                    if x == me {
                        val == d
                    } else {
                        self.value_of(x)
                            .is_some_and(|(v, p)| v == val && Self::outranks(p, x, mp, me))
                    }
                })
            })
    }

    /// Conflicts of `v = d` with the variables whose values are known (all constraints).
    fn conflicts(&self, frame: &Frame, d: i64) -> usize {
        frame
            .known
            .iter()
            .filter(|(ci, vals, _)| !holds_with(&self.constraints[*ci], frame.me, d, vals))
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
        if !self.excluded_now(li, cur) {
            return;
        }
        let frame = self.frame(li);
        let (lo, hi) = (self.local[li].lo, self.local[li].hi);
        let mut best: Option<(usize, i64)> = None;
        let mut nogood: BTreeMap<Var, i64> = BTreeMap::new();
        for d in lo..=hi {
            match self.reason(&frame, d) {
                Some(r) => nogood.extend(r),
                None => {
                    let c = self.conflicts(&frame, d);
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
                if let Some(xi) = self.local_index(*x) {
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
        let frame = self.frame(li);
        let best = (lo..=hi)
            .min_by_key(|&d| (self.excluded(&frame, d), self.conflicts(&frame, d), d))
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
                if let Some(slot @ None) = self.view.get_mut(y.0 as usize) {
                    *slot = Some((val, 0));
                }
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
            let frame = self.frame(i);
            let best = (self.local[i].lo..=self.local[i].hi)
                .find(|&d| !self.excluded(&frame, d))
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
                if let Some(slot) = self.view.get_mut(var.0 as usize) {
                    *slot = Some((value, priority));
                }
                internal.push_back(var);
            }
            AwcsMsg::Nogood(ng) => {
                for (x, _) in ng.clone() {
                    if let Some(xi) = self.local_index(x) {
                        self.take_nogood(xi, ng.clone(), &mut out);
                        internal.push_back(x);
                    }
                }
            }
            AwcsMsg::AddLink { var, requester } => {
                self.subscribers.entry(var).or_default().insert(requester);
                if let Some(i) = self.local_index(var) {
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
