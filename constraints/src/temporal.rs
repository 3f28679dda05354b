//! The temporal core: an incremental simple temporal network (STN).
//!
//! Time points are integers ≥ 0 measured from an origin (point 0, fixed at 0). A constraint
//! is a minimum gap `t[to] ≥ t[from] + gap` (`gap` may be negative, so `t_v - t_u ≤ w` is
//! the gap `t_u ≥ t_v - w`). The network keeps the *earliest* schedule: the least
//! solution, which is the vector of longest-path distances from the origin, and it stays
//! consistent: an edge that would make it inconsistent (a positive cycle, or pushing the
//! origin) is rejected with the cycle that proves it, and the network is left unchanged.
//!
//! Why hand-written: AllocateTST adds and removes a handful of edges at every step and
//! every backtrack, and needs the earliest schedule after each. Re-running Bellman-Ford
//! (O(nm)) or keeping an all-pairs matrix (O(n²) per edge, petgraph or `temporal-control`)
//! is the wrong cost model. Here an addition costs a Dijkstra over the *affected* points
//! only, on non-negative slack (Ramalingam et al., "Solving systems of difference
//! constraints incrementally", Algorithmica 1999), and removing the most recent edges
//! (backtracking) restores the saved earliest times in time proportional to what that
//! addition changed. Removing an older edge recomputes the earliest schedule from scratch.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// A time point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Point(pub u32);

/// The origin, fixed at 0.
pub const ORIGIN: Point = Point(0);

/// A constraint in the network. An id is valid until its edge is removed; the ids of
/// removed edges may be given to later edges.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct EdgeId(pub u32);

/// `t[to] ≥ t[from] + gap`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Edge {
    pub from: Point,
    pub to: Point,
    pub gap: i64,
}

/// Why an edge was rejected: the edges of the network that, with the rejected edge, close a
/// cycle of positive total gap (or a path that would push the origin). The rejected edge
/// is not among them (it has no id in the network): it is `rejected`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("temporally inconsistent: a cycle of {} constraints has positive total gap", cycle.len())]
pub struct Conflict {
    /// Ids of edges in the network.
    pub cycle: Vec<EdgeId>,
    pub rejected: Edge,
}

#[derive(Debug, Clone)]
struct Frame {
    edge: EdgeId,
    /// Points raised by the addition, with their earliest time and reason before it.
    changed: Vec<(Point, i64, Option<EdgeId>)>,
}

/// An incremental STN that always holds its earliest schedule.
#[derive(Debug, Clone)]
pub struct Stn {
    earliest: Vec<i64>,
    /// The edge that set each point's earliest time (`None`: the implicit `t ≥ 0`).
    reason: Vec<Option<EdgeId>>,
    out: Vec<Vec<EdgeId>>,
    edges: Vec<Option<Edge>>,
    frames: Vec<Frame>,
    /// Edge additions attempted.
    pub additions: u64,
    /// Points whose earliest time was raised, over all additions.
    pub relaxations: u64,
}

impl Default for Stn {
    fn default() -> Self {
        Stn::new()
    }
}

impl Stn {
    /// A network with only the origin.
    pub fn new() -> Stn {
        Stn {
            earliest: vec![0],
            reason: vec![None],
            out: vec![Vec::new()],
            edges: Vec::new(),
            frames: Vec::new(),
            additions: 0,
            relaxations: 0,
        }
    }

    /// Adds a time point (earliest 0).
    pub fn add_point(&mut self) -> Point {
        self.earliest.push(0);
        self.reason.push(None);
        self.out.push(Vec::new());
        Point(self.earliest.len() as u32 - 1)
    }

    /// How many points, the origin included.
    pub fn len(&self) -> usize {
        self.earliest.len()
    }

    /// True if only the origin exists.
    pub fn is_empty(&self) -> bool {
        self.earliest.len() == 1
    }

    /// The earliest time of `p`.
    pub fn earliest(&self, p: Point) -> i64 {
        self.earliest[p.0 as usize]
    }

    /// The earliest schedule of every point.
    pub fn schedule(&self) -> &[i64] {
        &self.earliest
    }

    /// Why `p` is as late as it is: the edges of a longest path from the origin to `p`,
    /// last edge first (empty when nothing holds `p` above 0). As long as these edges stay,
    /// `p` can be no earlier; a search explains a bound's cut by them.
    pub fn path_to(&self, p: Point) -> Vec<EdgeId> {
        let mut out = Vec::new();
        let mut cur = p.0 as usize;
        // A consistent network's reasons form no cycle; the guard only bounds the walk.
        while let Some(e) = self.reason.get(cur).copied().flatten() {
            out.push(e);
            if out.len() > self.len() {
                break;
            }
            match self.edges.get(e.0 as usize).copied().flatten() {
                Some(edge) if edge.from != ORIGIN => cur = edge.from.0 as usize,
                _ => break,
            }
        }
        out
    }

    /// The live edges.
    pub fn edges(&self) -> impl Iterator<Item = (EdgeId, Edge)> + '_ {
        self.edges
            .iter()
            .enumerate()
            .filter_map(|(i, e)| e.map(|e| (EdgeId(i as u32), e)))
    }

    /// An edge by id, if it is live.
    pub fn edge(&self, id: EdgeId) -> Option<Edge> {
        self.edges.get(id.0 as usize).copied().flatten()
    }

    /// `t[to] ≥ t[from] + gap`. Rejected (and nothing changes) if it makes the network
    /// inconsistent. Times saturate at the ends of `i64` rather than overflow.
    ///
    /// # Panics
    /// If `from` or `to` is not a point of this network (a programming error: points come
    /// from [`Stn::add_point`]).
    pub fn add(&mut self, from: Point, to: Point, gap: i64) -> Result<EdgeId, Conflict> {
        self.additions += 1;
        let edge = Edge { from, to, gap };
        assert!(
            (from.0 as usize) < self.len() && (to.0 as usize) < self.len(),
            "unknown time point"
        );
        let need = self.earliest[from.0 as usize].saturating_add(gap);
        let id = EdgeId(self.edges.len() as u32);
        let mut changed = Vec::new();
        if need > self.earliest[to.0 as usize] {
            if let Err(cycle) = self.raise(id, edge, need, &mut changed) {
                return Err(Conflict {
                    cycle,
                    rejected: edge,
                });
            }
        }
        self.edges.push(Some(edge));
        self.out[from.0 as usize].push(id);
        self.relaxations += changed.len() as u64;
        self.frames.push(Frame { edge: id, changed });
        Ok(id)
    }

    /// `t[v] - t[u] ≤ w`, as the gap `t[u] ≥ t[v] - w`.
    pub fn add_upper(&mut self, u: Point, v: Point, w: i64) -> Result<EdgeId, Conflict> {
        self.add(v, u, -w)
    }

    /// Raises `edge.to` to `need` and everything that depends on it, by Dijkstra over
    /// slack. Fails with the cycle if the origin or `edge.from` would have to rise.
    fn raise(
        &mut self,
        id: EdgeId,
        edge: Edge,
        need: i64,
        changed: &mut Vec<(Point, i64, Option<EdgeId>)>,
    ) -> Result<(), Vec<EdgeId>> {
        let n = self.len();
        let delta0 = need - self.earliest[edge.to.0 as usize];
        // dist[x] = least slack from edge.to to x; x rises by delta0 - dist[x] if positive.
        let mut dist: Vec<i64> = vec![i64::MAX; n];
        let mut pred: Vec<Option<EdgeId>> = vec![None; n];
        let mut heap = BinaryHeap::new();
        dist[edge.to.0 as usize] = 0;
        heap.push(Reverse((0i64, edge.to.0)));
        let mut raised: Vec<(u32, i64, Option<EdgeId>)> = Vec::new();
        while let Some(Reverse((d, x))) = heap.pop() {
            if d > dist[x as usize] || d >= delta0 {
                continue;
            }
            let rise = delta0 - d;
            let xp = Point(x);
            if xp == edge.from || xp == ORIGIN {
                // The slack path back to the edge's tail (or to the fixed origin) closes a
                // cycle of positive gap. For the origin, the chain of reasons that made the
                // tail late is part of the cycle too.
                let mut cycle = Vec::new();
                let mut cur = x;
                while cur != edge.to.0 {
                    let Some(e) = pred[cur as usize] else { break };
                    cycle.push(e);
                    cur = self.edges[e.0 as usize]
                        .map(|e| e.from.0)
                        .unwrap_or(edge.to.0);
                }
                cycle.reverse();
                if xp == ORIGIN && edge.from != ORIGIN {
                    let mut cur = edge.from.0;
                    let mut guard = 0;
                    while let Some(e) = self.reason[cur as usize] {
                        cycle.push(e);
                        cur = self.edges[e.0 as usize].map(|e| e.from.0).unwrap_or(0);
                        guard += 1;
                        if cur == 0 || guard > self.len() {
                            break;
                        }
                    }
                }
                return Err(cycle);
            }
            raised.push((
                x,
                rise,
                if xp == edge.to {
                    Some(id)
                } else {
                    pred[x as usize]
                },
            ));
            for &eid in &self.out[x as usize] {
                let Some(e) = self.edges[eid.0 as usize] else {
                    continue;
                };
                // Slack of e before any change: earliest[to] - earliest[from] - gap ≥ 0.
                let slack = self.earliest[e.to.0 as usize]
                    .saturating_sub(self.earliest[x as usize])
                    .saturating_sub(e.gap);
                let nd = d.saturating_add(slack);
                if nd < dist[e.to.0 as usize] {
                    dist[e.to.0 as usize] = nd;
                    pred[e.to.0 as usize] = Some(eid);
                    heap.push(Reverse((nd, e.to.0)));
                }
            }
        }
        for (x, rise, why) in raised {
            let p = x as usize;
            changed.push((Point(x), self.earliest[p], self.reason[p]));
            self.earliest[p] = self.earliest[p].saturating_add(rise);
            self.reason[p] = why;
        }
        Ok(())
    }

    /// Removes an edge. If it is the most recent one still present, the earliest times it
    /// raised are restored exactly; otherwise the schedule is recomputed.
    pub fn remove(&mut self, id: EdgeId) -> bool {
        let Some(edge) = self.edges.get(id.0 as usize).copied().flatten() else {
            return false;
        };
        self.edges[id.0 as usize] = None;
        self.out[edge.from.0 as usize].retain(|e| *e != id);
        // Give back the slots of removed edges at the end, so that add/remove cycles (the
        // search's backtracking) do not grow memory. Ids of removed edges may be reused.
        while matches!(self.edges.last(), Some(None)) {
            self.edges.pop();
        }
        let pos = self.frames.iter().rposition(|f| f.edge == id);
        match pos {
            Some(i) if i + 1 == self.frames.len() => {
                if let Some(f) = self.frames.pop() {
                    for (p, old, why) in f.changed.into_iter().rev() {
                        self.earliest[p.0 as usize] = old;
                        self.reason[p.0 as usize] = why;
                    }
                }
            }
            _ => self.recompute(),
        }
        true
    }

    /// Recomputes the earliest schedule from the live edges (Bellman-Ford order by FIFO
    /// queue), and forgets the undo frames, which no longer describe it.
    pub fn recompute(&mut self) {
        for e in self.earliest.iter_mut() {
            *e = 0;
        }
        for r in self.reason.iter_mut() {
            *r = None;
        }
        // Undo frames describe changes relative to the old schedule: none survives.
        self.frames.clear();
        let n = self.len();
        let mut queue: std::collections::VecDeque<u32> = (0..n as u32).collect();
        let mut inq = vec![true; n];
        while let Some(x) = queue.pop_front() {
            inq[x as usize] = false;
            for &eid in &self.out[x as usize] {
                let Some(e) = self.edges[eid.0 as usize] else {
                    continue;
                };
                let need = self.earliest[x as usize].saturating_add(e.gap);
                if need > self.earliest[e.to.0 as usize] {
                    self.earliest[e.to.0 as usize] = need;
                    self.reason[e.to.0 as usize] = Some(eid);
                    if !inq[e.to.0 as usize] {
                        inq[e.to.0 as usize] = true;
                        queue.push_back(e.to.0);
                    }
                }
            }
        }
    }
}

/// A from-scratch consistency check by Floyd-Warshall (O(n³)): the independent oracle for
/// tests and the baseline for benchmarks. Returns the earliest schedule, or `None`.
pub fn floyd_warshall(points: usize, edges: &[Edge]) -> Option<Vec<i64>> {
    // Longest paths; the origin reaches every point with gap 0 (times are ≥ 0).
    const NONE: i64 = i64::MIN / 4;
    let mut d = vec![vec![NONE; points]; points];
    for (i, row) in d.iter_mut().enumerate() {
        row[i] = 0;
    }
    for row in d.iter_mut().take(1) {
        for x in row.iter_mut() {
            *x = (*x).max(0);
        }
    }
    for e in edges {
        let (u, v) = (e.from.0 as usize, e.to.0 as usize);
        d[u][v] = d[u][v].max(e.gap);
    }
    for k in 0..points {
        for i in 0..points {
            if d[i][k] == NONE {
                continue;
            }
            for j in 0..points {
                if d[k][j] != NONE && d[i][k] + d[k][j] > d[i][j] {
                    d[i][j] = d[i][k] + d[k][j];
                }
            }
        }
    }
    if (0..points).any(|i| d[i][i] > 0) {
        return None;
    }
    Some((0..points).map(|j| d[0][j]).collect())
}

/// A from-scratch check by Bellman-Ford (O(nm)), the other baseline.
pub fn bellman_ford(points: usize, edges: &[Edge]) -> Option<Vec<i64>> {
    let mut e = vec![0i64; points];
    for _ in 0..points {
        let mut changed = false;
        for ed in edges {
            let need = e[ed.from.0 as usize] + ed.gap;
            if need > e[ed.to.0 as usize] {
                e[ed.to.0 as usize] = need;
                changed = true;
            }
        }
        if !changed {
            return if e[0] == 0 { Some(e) } else { None };
        }
    }
    None
}

/// A gap `(from, to, gap)`: `t[to] ≥ t[from] + gap`, with `None` for the origin.
pub type Gap = (Option<crate::Var>, Option<crate::Var>, i64);

/// The difference constraints a model constraint stands for, as gaps
/// `(from, to, gap)` meaning `t[to] ≥ t[from] + gap` over its variables (`None`: the
/// origin). An equality gives two; a constraint that is not a difference constraint, none
/// (`None` is returned).
pub fn gaps_of(c: &crate::Constraint) -> Option<Vec<Gap>> {
    use crate::{Cmp, Constraint};
    let parts = match c {
        Constraint::Linear { expr, cmp: Cmp::Eq } => vec![
            Constraint::Linear {
                expr: expr.clone(),
                cmp: Cmp::Le,
            }
            .as_difference()?,
            Constraint::Linear {
                expr: expr.clone(),
                cmp: Cmp::Ge,
            }
            .as_difference()?,
        ],
        other => vec![other.as_difference()?],
    };
    // x - y ≤ k  ⇔  t[y] ≥ t[x] - k.
    Some(parts.into_iter().map(|(x, y, k)| (x, y, -k)).collect())
}

impl Stn {
    /// Adds the difference constraints of a model constraint, with `point` mapping its
    /// variables to time points. `Ok(None)` if it is not a difference constraint (nothing
    /// is added); an inconsistency leaves the network as it was.
    pub fn add_constraint(
        &mut self,
        c: &crate::Constraint,
        point: impl Fn(crate::Var) -> Point,
    ) -> Result<Option<Vec<EdgeId>>, Conflict> {
        let Some(gaps) = gaps_of(c) else {
            return Ok(None);
        };
        let mut ids = Vec::with_capacity(gaps.len());
        for (x, y, g) in gaps {
            let from = x.map(&point).unwrap_or(ORIGIN);
            let to = y.map(&point).unwrap_or(ORIGIN);
            match self.add(from, to, g) {
                Ok(id) => ids.push(id),
                Err(e) => {
                    for id in ids.into_iter().rev() {
                        self.remove(id);
                    }
                    return Err(e);
                }
            }
        }
        Ok(Some(ids))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn earliest_times_follow_gaps_and_deadlines_reject() {
        let mut s = Stn::new();
        let a = s.add_point();
        let b = s.add_point();
        s.add(a, b, 5).expect("b ≥ a + 5");
        s.add(ORIGIN, a, 3).expect("a ≥ 3");
        assert_eq!((s.earliest(a), s.earliest(b)), (3, 8));
        // b ≤ 7 is a deadline: the origin would have to rise.
        let c = s.add_upper(ORIGIN, b, 7).expect_err("b ≤ 7 is infeasible");
        assert_eq!(c.cycle.len(), 2, "{c:?}");
        assert_eq!(s.earliest(b), 8, "rejected edges change nothing");
        let d = s.add_upper(ORIGIN, b, 8).expect("b ≤ 8 is fine");
        // A positive cycle a → b → a.
        assert!(s.add(b, a, -4).is_err());
        s.remove(d);
        let back = s.add(b, a, -5).expect("gap -5 closes a zero cycle");
        assert_eq!(s.earliest(a), 3);
        s.remove(back);
        assert_eq!(s.schedule(), &[0, 3, 8]);
    }

    #[test]
    fn a_points_path_names_the_edges_that_make_it_late() {
        let mut s = Stn::new();
        let (a, b, c) = (s.add_point(), s.add_point(), s.add_point());
        let e1 = s.add(ORIGIN, a, 3).expect("a ≥ 3");
        let e2 = s.add(a, b, 5).expect("b ≥ a + 5");
        // A looser way to b: not on its path.
        s.add(c, b, 1).expect("b ≥ c + 1");
        assert_eq!(s.path_to(b), vec![e2, e1]);
        assert!(s.path_to(c).is_empty(), "nothing holds c above 0");
        // c made later than a + 5 - 1: the path moves to it.
        let e4 = s.add(ORIGIN, c, 20).expect("c ≥ 20");
        assert_eq!(s.earliest(b), 21);
        assert_eq!(s.path_to(b).len(), 2);
        assert_eq!(s.path_to(b)[1], e4);
        // Undone, the old path is back; after a recomputation too.
        s.remove(e4);
        assert_eq!(s.path_to(b), vec![e2, e1]);
        s.remove(e1);
        assert_eq!(s.path_to(b), vec![e2]);
        assert_eq!(s.earliest(b), 5);
    }

    #[test]
    fn removing_an_older_edge_recomputes() {
        let mut s = Stn::new();
        let a = s.add_point();
        let b = s.add_point();
        let e1 = s.add(ORIGIN, a, 10).expect("ok");
        s.add(a, b, 1).expect("ok");
        assert_eq!(s.earliest(b), 11);
        s.remove(e1);
        assert_eq!((s.earliest(a), s.earliest(b)), (0, 1));
    }
}
