//! The temporal network of a search: set up from the TST (structure, where-clauses, least
//! durations, the bound), and a decision's resource and booking constraints added and taken
//! back, each tagged with the decisions it depends on (for backjumping).

use super::*;

impl<'a, M: PlatformModel + ?Sized> Search<'a, M> {
    /// Sets up the temporal network of `tst` (structure, lower bounds, bound).
    pub fn new(model: &'a M, tst: &'a Node, settings: Settings) -> Result<Self, SearchError> {
        let order: Vec<&Node> = tst.walk();
        let mut stn = Stn::new();
        let mut index: HashMap<&str, usize> = HashMap::new();
        let mut start = Vec::new();
        let mut end = Vec::new();
        for (i, n) in order.iter().enumerate() {
            if matches!(
                n.task,
                Task::Loop { .. } | Task::Select { .. } | Task::Goal { .. }
            ) {
                return Err(SearchError::Unexpanded(n.name.clone()));
            }
            index.insert(n.name.as_str(), i);
            start.push(stn.add_point());
            end.push(stn.add_point());
        }
        let structure = |stn: &mut Stn, a: Point, b: Point, gap: i64| {
            stn.add(a, b, gap)
                .map(|_| ())
                .map_err(|c| SearchError::Structure(c.to_string()))
        };
        for (i, n) in order.iter().enumerate() {
            structure(&mut stn, start[i], end[i], 0)?;
            let kids: Vec<usize> = n
                .children()
                .iter()
                .filter_map(|c| index.get(c.name.as_str()).copied())
                .collect();
            match &n.task {
                Task::Sequence(_) => {
                    if let (Some(&f), Some(&l)) = (kids.first(), kids.last()) {
                        structure(&mut stn, start[i], start[f], 0)?;
                        structure(&mut stn, end[l], end[i], 0)?;
                    }
                    for w in kids.windows(2) {
                        structure(&mut stn, end[w[0]], start[w[1]], 0)?;
                    }
                }
                _ => {
                    for &k in &kids {
                        structure(&mut stn, start[i], start[k], 0)?;
                        structure(&mut stn, end[k], end[i], 0)?;
                    }
                }
            }
            if n.is_leaf() && settings.prune >= Prune::Bounds {
                // The least duration of a leaf not yet allocated (its allocation adds the
                // platform's own).
                structure(&mut stn, start[i], end[i], model.min_duration(n))?;
            }
        }
        let root_end = end[0];
        // The nodes' own `where` constraints over start and end times (and constants).
        let mut points: HashMap<String, Point> = HashMap::new();
        for (i, n) in order.iter().enumerate() {
            points.insert(n.start(), start[i]);
            points.insert(n.end(), end[i]);
        }
        // Constraints on platform variables (`tau2.P != tau3.P`, `tau2.P != P1`) restrict
        // the candidates; the others go into the temporal network.
        let mut links = Vec::new();
        let mut named = vec![Vec::new(); order.len()];
        for n in &order {
            for rel in &n.constraints {
                match rade_tst::platform_relation(rel) {
                    Some(r) => {
                        let unknown = |what: &str| SearchError::Constraint {
                            node: n.name.clone(),
                            constraint: rel.to_string(),
                            reason: format!("no node named {what}"),
                        };
                        let a = *index.get(r.node.as_str()).ok_or_else(|| unknown(&r.node))?;
                        match r.other {
                            rade_tst::PlatformTerm::Node(m) => {
                                let b = *index.get(m.as_str()).ok_or_else(|| unknown(&m))?;
                                links.push(PlatformLink {
                                    earlier: a.min(b),
                                    later: a.max(b),
                                    equal: r.equal,
                                });
                            }
                            rade_tst::PlatformTerm::Named(name) => named[a].push((r.equal, name)),
                        }
                    }
                    None => add_where(&mut stn, &points, n, rel)?,
                }
            }
        }
        if let Some(b) = settings.bound {
            stn.add_upper(ORIGIN, root_end, b).map_err(|_| {
                SearchError::Structure(format!(
                    "the bound {b} is below what the structure alone needs"
                ))
            })?;
        }
        // Each leaf's least duration on any platform (0 for composite nodes), asked once.
        let least: Vec<i64> = order
            .iter()
            .map(|n| {
                if n.is_leaf() {
                    model.min_duration(n)
                } else {
                    0
                }
            })
            .collect();
        let mut remaining = vec![0i64; order.len() + 1];
        for j in (0..order.len()).rev() {
            let w = if order[j].is_leaf() && model.exclusive(order[j]) {
                least[j]
            } else {
                0
            };
            remaining[j] = remaining[j + 1] + w;
        }
        // Dominance needs a network where being earlier never hurts: no upper bound between
        // two nodes' points (only against the origin, as the bound is), and no compound
        // tasks, pre-assigned platforms or platform constraints (admissibility would depend
        // on earlier choices).
        let comparable = links.is_empty()
            && named.iter().all(Vec::is_empty)
            && order
                .iter()
                .all(|n| n.compound.is_none() && n.platform.is_none())
            && stn
                .edges()
                .all(|(_, e)| e.gap >= 0 || e.from == ORIGIN || e.to == ORIGIN);
        let frontier = comparable.then(|| {
            let mut node_of = vec![usize::MAX; stn.len()];
            for i in 0..order.len() {
                node_of[start[i].0 as usize] = i;
                node_of[end[i].0 as usize] = i;
            }
            let links: Vec<(usize, usize, Point)> = stn
                .edges()
                .filter(|(_, e)| e.from != ORIGIN && e.to != ORIGIN)
                .flat_map(|(_, e)| {
                    let (a, b) = (node_of[e.from.0 as usize], node_of[e.to.0 as usize]);
                    [(a, b, e.from), (b, a, e.to)]
                })
                .collect();
            // Frontier j: the points of links from a node before j to one at or after it,
            // in point order, each once. A sweep over j adds a link (a, b) at j = a + 1
            // and drops it at j = b + 1 (a multiset of points), instead of a scan of every
            // link for each j, quadratic in the TST.
            let mut enter: Vec<Vec<Point>> = vec![Vec::new(); order.len() + 2];
            let mut leave: Vec<Vec<Point>> = vec![Vec::new(); order.len() + 2];
            for &(a, b, p) in &links {
                if a < b {
                    enter[a + 1].push(p);
                    leave[b + 1].push(p);
                }
            }
            let mut active: std::collections::BTreeMap<_, (Point, usize)> =
                std::collections::BTreeMap::new();
            (0..=order.len())
                .map(|j| {
                    for p in &enter[j] {
                        active.entry(p.0).or_insert((*p, 0)).1 += 1;
                    }
                    for p in &leave[j] {
                        if let Some(e) = active.get_mut(&p.0) {
                            e.1 -= 1;
                            if e.1 == 0 {
                                active.remove(&p.0);
                            }
                        }
                    }
                    active.values().map(|&(p, _)| p).collect::<Vec<Point>>()
                })
                .collect()
        });
        // Unique classes for the platforms the model sets apart, above every model class.
        let classes: Vec<u64> = (0..model.platforms())
            .map(|p| match model.interchangeable(p) {
                Some(c) => c >> 1,
                None => (1 << 63) | p as u64,
            })
            .collect();
        let symmetric = (1..classes.len()).any(|q| classes[..q].contains(&classes[q]));
        let deadline = Instant::now() + settings.time_limit;
        let mut parent = vec![None; order.len()];
        let mut end_of = vec![0; order.len()];
        for (i, n) in order.iter().enumerate() {
            end_of[i] = i + n.walk().len();
            for c in n.children() {
                if let Some(&k) = index.get(c.name.as_str()) {
                    parent[k] = Some(i);
                }
            }
        }
        let order_len = order.len();
        Ok(Search {
            model,
            order,
            start,
            end,
            stn,
            root_end,
            decisions: Vec::new(),
            edge_support: Supports::default(),
            settings,
            deadline,
            max_tries: None,
            stopped: false,
            remaining,
            chains: None,
            suggested: None,
            tasks: vec![Vec::new(); model.platforms()],
            task_nodes: vec![Vec::new(); model.platforms()],
            stack: vec![Frame::new(0)],
            pending: None,
            awaiting: None,
            finished: None,
            parent,
            end_of,
            events: None,
            frontier,
            failed: Vec::new(),
            failed_size: 0,
            classes,
            symmetric,
            limited: false,
            delegating: false,
            me: None,
            links,
            named,
            floor: 0,
            ceiling: order_len,
            conflict_out: None,
            awaiting_subtree: None,
            backjump: None,
            failure_point: None,
            released: Vec::new(),
            children: HashMap::new(),
            released_work: Counters::default(),
            fixed: Vec::new(),
            floors: HashMap::new(),
            least,
            counters: Counters::default(),
        })
    }

    /// Records a decision for the next node, and its platform's task list.
    pub(super) fn push_decision(&mut self, d: Decision) {
        let j = self.decisions.len();
        if self.order[j].is_leaf() && self.model.exclusive(self.order[j]) {
            self.tasks[d.platform].push(j);
            self.task_nodes[d.platform].push(self.order[j]);
        }
        self.decisions.push(d);
    }

    /// Takes back the latest decision.
    pub(super) fn pop_decision(&mut self) -> Option<Decision> {
        let d = self.decisions.pop()?;
        let j = self.decisions.len();
        if self.tasks[d.platform].last() == Some(&j) {
            self.tasks[d.platform].pop();
            self.task_nodes[d.platform].pop();
        }
        Some(d)
    }

    /// The decisions the constraints of allocating `j` to `p` depend on: `j` itself, and,
    /// since which task is `p`'s previous one depends on every decision since it, those too.
    /// A range, `.0..=.1`.
    pub(super) fn support_for(&self, p: usize, j: usize) -> (usize, usize) {
        // A leaf's duration depends on the platform's history, exclusive or not.
        let from = if self.order[j].is_leaf() {
            self.previous(p, j).unwrap_or(0)
        } else {
            j
        };
        (from, j)
    }

    /// The constraints allocating leaf `j` to `p` adds, as (from, to, gap).
    pub(super) fn edges_for(&self, p: usize, j: usize) -> Vec<(Point, Point, i64)> {
        let node = self.order[j];
        if !node.is_leaf() {
            return Vec::new();
        }
        let prev = if self.model.exclusive(node) {
            self.previous(p, j)
        } else {
            None
        };
        let d = if j == self.decisions.len() {
            self.model.duration(p, &self.task_nodes[p], node)
        } else {
            let history: Vec<&Node> = (0..j)
                .filter(|&d| {
                    self.decisions[d].platform == p
                        && self.order[d].is_leaf()
                        && self.model.exclusive(self.order[d])
                })
                .map(|d| self.order[d])
                .collect();
            self.model.duration(p, &history, node)
        };
        let mut out = vec![(self.start[j], self.end[j], d)];
        if let Some(q) = prev {
            out.push((self.end[q], self.start[j], 0));
        }
        let release = self.model.release(p);
        if release > 0 && self.model.exclusive(node) {
            // Busy until then with other missions.
            out.push((ORIGIN, self.start[j], release));
        }
        out
    }

    pub(super) fn try_add(&mut self, p: usize, j: usize) -> Result<Decision, BTreeSet<usize>> {
        let stated = self
            .stack
            .last()
            .filter(|f| f.j == j)
            .and_then(|f| f.durations.get(&p))
            .copied();
        self.try_add_with(p, j, stated)
    }

    /// [`Search::try_add`] with the duration someone stated (a bid, a proposal) instead of
    /// the model's, if any.
    pub(super) fn try_add_with(
        &mut self,
        p: usize,
        j: usize,
        stated: Option<i64>,
    ) -> Result<Decision, BTreeSet<usize>> {
        let mut edges = self.edges_for(p, j);
        let triples_of = |e: &[(Point, Point, i64)]| e.to_vec();
        if let Some(d) = stated {
            if let Some(e) = edges.first_mut() {
                e.2 = d;
            }
        }
        let support = self.support_for(p, j);
        let triples = triples_of(&edges);
        let mut ids = Vec::new();
        for (a, b, g) in edges {
            self.counters.checks += 1;
            match self.stn.add(a, b, g) {
                Ok(id) => {
                    self.edge_support.insert(id, support);
                    ids.push(id);
                }
                Err(Conflict { cycle, rejected }) => {
                    let mut why = self.explain_rejection(p, j, &cycle, rejected, &ids, support);
                    for id in ids.into_iter().rev() {
                        self.stn.remove(id);
                        self.edge_support.remove(&id);
                    }
                    why.remove(&j);
                    return Err(why);
                }
            }
        }
        Ok(Decision {
            platform: p,
            edges: ids,
            triples,
            support,
        })
    }

    /// The decisions a rejection of `j` on `p` depends on (with `j` itself, which the
    /// caller removes): those of the cycle's edges, narrowed where the cycle stays positive
    /// without them. The cycle's total gap is its slack; a leaf's duration edge depends on
    /// every decision since its platform's previous task (they decide which task that is),
    /// but if the cycle is still positive with the duration lowered to what the leaf takes
    /// after any history ([`Search::duration_floor`]), it depends on the leaf's own decision
    /// only, and if still positive at the leaf's least duration on any platform (an edge
    /// every allocation of it keeps), on none. Lowered greedily, the try's own duration
    /// first, then the latest decisions' first, so that the search can jump furthest.
    fn explain_rejection(
        &mut self,
        p: usize,
        j: usize,
        cycle: &[EdgeId],
        rejected: Edge,
        added: &[EdgeId],
        support: (usize, usize),
    ) -> BTreeSet<usize> {
        // Each edge of the cycle: its gap, and the decisions it depends on (`None`: the
        // structure's).
        // The rejected edge closes the cycle; it is not in the network, so its id (not
        // allocated) is left out of the cycle's live edges and added here.
        let items: Vec<(Edge, Option<(usize, usize)>)> = cycle
            .iter()
            .filter_map(|&e| {
                let edge = self.stn.edge(e)?;
                Some(if added.contains(&e) {
                    (edge, Some(support))
                } else {
                    (edge, self.edge_support.get(&e).copied())
                })
            })
            .chain(std::iter::once((rejected, Some(support))))
            .collect();
        let mut slack: i64 = items
            .iter()
            .fold(0i64, |acc, (e, _)| acc.saturating_add(e.gap));
        if slack <= 0 {
            return prune::merged(items.iter().filter_map(|x| x.1).collect(), usize::MAX);
        }
        // Which of them are leaf duration edges: the node's, or `None`.
        let duration_of = |e: &Edge, s: Option<(usize, usize)>| {
            let (_, k) = s?;
            (k < self.order.len()
                && self.order[k].is_leaf()
                && e.from == self.start[k]
                && e.to == self.end[k])
                .then_some(k)
        };
        let mut kept: Vec<Option<(usize, usize)>> = items.iter().map(|x| x.1).collect();
        let mut order: Vec<(usize, usize)> = items
            .iter()
            .enumerate()
            .filter_map(|(i, (e, s))| duration_of(e, *s).map(|k| (i, k)))
            .collect();
        // The earlier decisions' edges, latest first; the try's own (k = j) last, when the
        // rest of the conflict is known: a decision in it that put its node on another
        // platform cannot be `p`'s previous task in any state the conflict describes.
        order.sort_by_key(|&(_, k)| (k == j, std::cmp::Reverse(k)));
        for (i, k) in order {
            let gap = items[i].0.gap;
            if k == j {
                // Lower than this and the cycle is no longer positive.
                let need = gap.saturating_sub(slack).saturating_add(1);
                let (from, _) = items[i].1.unwrap_or((k, k));
                if from == k {
                    continue;
                }
                if self.duration_floor(p, k) >= need {
                    kept[i] = Some((k, k));
                    continue;
                }
                // The rest of the conflict, as sorted ranges.
                let mut fixed: Vec<(usize, usize)> = kept
                    .iter()
                    .enumerate()
                    .filter(|&(x, _)| x != i)
                    .filter_map(|(_, s)| *s)
                    .collect();
                fixed.sort_unstable();
                if self.floor_at_least(p, k, &fixed, need) {
                    kept[i] = Some((k, k));
                }
                continue;
            }
            // An edge every allocation of node k keeps: its least duration.
            let least = self.least[k];
            let r = gap.saturating_sub(least);
            if slack.saturating_sub(r) > 0 {
                slack -= r;
                kept[i] = None;
                continue;
            }
            let r = gap.saturating_sub(self.duration_floor(self.decisions[k].platform, k));
            if r >= 0 && slack.saturating_sub(r) > 0 {
                slack -= r;
                kept[i] = Some((k, k));
            }
        }
        prune::merged(kept.into_iter().flatten().collect(), usize::MAX)
    }

    /// Does leaf `k` take at least `need` on `p` after every history in which the
    /// decisions in the ranges `fixed` stay as they are (those on other platforms are then
    /// never `p`'s previous task)? Walks [`Search::floors_of`]'s list from the shortest and
    /// stops at the first history that may still happen.
    fn floor_at_least(&mut self, p: usize, k: usize, fixed: &[(usize, usize)], need: i64) -> bool {
        let held = |i: usize| fixed.iter().any(|&(a, b)| a <= i && i <= b);
        let list = self.floors_of(p, k);
        for &(d, i) in list.iter() {
            if d >= need {
                return true;
            }
            let elsewhere = i != usize::MAX && self.decisions[i].platform != p && held(i);
            if !elsewhere {
                return false;
            }
        }
        true
    }

    /// A lower bound on leaf `k`'s duration on `p` after any history (its last task none,
    /// or any earlier exclusive leaf `p` may take): what the leaf takes on `p` however the
    /// decisions before it change.
    pub(super) fn duration_floor(&mut self, p: usize, k: usize) -> i64 {
        self.floors_of(p, k).first().map_or(0, |x| x.0)
    }

    /// Leaf `k`'s durations on `p` after each possible previous task (`usize::MAX`: none),
    /// shortest first, memoised by platform and node.
    fn floors_of(&mut self, p: usize, k: usize) -> Floors {
        if let Some(list) = self.floors.get(&(p, k)) {
            return list.clone();
        }
        let node = self.order[k];
        let mut list = vec![(self.model.duration(p, &[], node), usize::MAX)];
        for i in 0..k {
            let prev = self.order[i];
            if prev.is_leaf() && self.model.exclusive(prev) && self.allowed(p, i) {
                let after = self
                    .model
                    .duration_after(p, prev, node)
                    .unwrap_or(self.least[k]);
                list.push((after, i));
            }
        }
        list.sort_unstable();
        let list = std::sync::Arc::new(list);
        self.floors.insert((p, k), list.clone());
        list
    }

    /// Why the allocation so far breaks constraints the search does not hold (platforms'
    /// own, gathered by a DisCSP check): `free` says node `j` cannot start before `t` (its
    /// platform's bookings, private ones included), `least` that leaf `j` takes at least `d`
    /// on its platform after what that platform does before it. The decisions they and the
    /// network's cycle depend on (each free time on node `j`'s own decision, each duration
    /// on every decision since its platform's previous task), or `None` if the search's
    /// network stays consistent with them (the inconsistency is not temporal). The network
    /// is left as it was.
    pub fn explain_own(
        &mut self,
        free: &[(usize, i64)],
        least: &[(usize, i64)],
    ) -> Option<BTreeSet<usize>> {
        let made = self.decisions.len();
        let mut edges = Vec::new();
        for &(j, t) in free.iter().filter(|&&(j, _)| j < made) {
            edges.push((ORIGIN, self.start[j], t, (j, j)));
        }
        for &(j, d) in least.iter().filter(|&&(j, _)| j < made) {
            edges.push((self.start[j], self.end[j], d, self.decisions[j].support));
        }
        let mut added = Vec::new();
        let mut why = None;
        for (a, b, gap, support) in edges {
            self.counters.checks += 1;
            match self.stn.add(a, b, gap) {
                Ok(id) => {
                    self.edge_support.insert(id, support);
                    added.push(id);
                }
                Err(Conflict { cycle, .. }) => {
                    let mut w: BTreeSet<usize> = (support.0..=support.1).collect();
                    for e in cycle {
                        if let Some(&(x, y)) = self.edge_support.get(&e) {
                            w.extend(x..=y);
                        }
                    }
                    why = Some(w);
                    break;
                }
            }
        }
        for id in added.into_iter().rev() {
            self.stn.remove(id);
            self.edge_support.remove(&id);
        }
        why
    }

    /// Removes the latest decision without counting it as an undo of the search.
    pub(super) fn drop_last(&mut self) {
        if let Some(d) = self.pop_decision() {
            for id in d.edges.into_iter().rev() {
                self.stn.remove(id);
                self.edge_support.remove(&id);
            }
        }
    }

    pub(super) fn undo(&mut self) {
        if let Some(d) = self.pop_decision() {
            let j = self.decisions.len();
            self.log(|s| {
                let (node, platform) = s.names(j, d.platform);
                Event::Undone { node, platform }
            });
            self.counters.undos += 1;
            for id in d.edges.into_iter().rev() {
                self.stn.remove(id);
                self.edge_support.remove(&id);
            }
        }
    }
}

/// Adds a node's `where` constraint to the temporal network: it must be a difference
/// constraint over start and end times (`a - b <= c`, `a <= c`, `a >= b + c`, ...).
fn add_where(
    stn: &mut Stn,
    points: &HashMap<String, Point>,
    node: &Node,
    rel: &rade_constraints::expr::Relation,
) -> Result<(), SearchError> {
    use rade_constraints::expr::{instantiate, Env};
    use rade_constraints::Var;
    let err = |reason: String| SearchError::Constraint {
        node: node.name.clone(),
        constraint: rel.to_string(),
        reason,
    };
    let mut names = Vec::new();
    rel.lhs.names(&mut names);
    rel.rhs.names(&mut names);
    let index: Vec<String> = names
        .into_iter()
        .filter(|n| points.contains_key(n))
        .collect();
    struct E<'a>(&'a [String]);
    impl Env for E<'_> {
        fn var(&self, n: &str) -> Option<Var> {
            self.0.iter().position(|x| x == n).map(|i| Var(i as u32))
        }
    }
    let c = instantiate(rel, &E(&index)).map_err(|e| {
        err(format!(
            "{e} (AllocateTST takes constraints over the nodes' start and end times)"
        ))
    })?;
    match stn.add_constraint(&c, |v| points[&index[v.0 as usize]]) {
        Ok(Some(_)) => {}
        Ok(None) => {
            return Err(err(
                "not a difference constraint, which the temporal network needs".into(),
            ))
        }
        Err(conflict) => return Err(SearchError::Structure(format!("{rel}: {conflict}"))),
    }
    Ok(())
}
