//! The chain bound: the least work the exclusive leaves not yet allocated need, when each
//! platform does its tasks one after another.
//!
//! Every platform does its exclusive tasks in depth-first order, and a task's duration
//! depends on the task before it on the same platform (where the UAV is when it starts).
//! So in any completion of a partial allocation, every remaining exclusive leaf has exactly
//! one predecessor: either its platform's last task so far (the leaf is the first of the
//! platform's remaining tasks) or an earlier remaining leaf on the same platform, and each
//! of those is the predecessor of at most one leaf. Choosing predecessors that way is an
//! assignment problem (rows: the remaining leaves; columns: the platforms' current states
//! and the remaining leaves), and its optimum is a lower bound on the remaining work that
//! counts the empty legs the platforms must fly, not only the shortest one any history
//! could give (which is what [`crate::PlatformModel::min_duration`] says).
//! Platforms that can still take a remaining leaf have `bound - free` time left each; if the
//! least work exceeds their sum, no completion meets the bound.
//!
//! The assignment problem is solved by the shortest augmenting path form of the Hungarian
//! method (Jonker–Volgenant's potentials, O(rows² · columns)), hand-written rather than taken
//! from a crate because it runs at every search node on buffers kept between calls; the
//! tests check it against brute force.

/// A cost that no assignment may use: any cost at or above it is forbidden.
pub const FORBIDDEN: i64 = 1 << 50;

/// The largest real cost [`Assignment::solve`] works with: a larger one is lowered to it
/// (which only weakens the bound, so the bound stays sound). Durations are below
/// [`rade_constraints::limits::MAX_TIME`] (2^40), well under this.
pub const MAX_COST: i64 = 1 << 43;

/// The most rows [`Assignment::solve`] takes: so many real costs still sum below
/// [`FORBIDDEN`], so a forbidden pair is never mistaken for a real one (or the other way
/// round) at any magnitude the limits admit, and the potentials stay far inside `i64`.
pub const MAX_ROWS: usize = 64;

const _: () = assert!((MAX_ROWS as i64) * MAX_COST < FORBIDDEN);

/// The bound is only computed once at most this many leaves remain. The next `WINDOW`
/// leaves alone would be a lower bound too, but against the time the platforms have until
/// the bound it would hardly ever cut, while the solver's cubic cost would be paid at every
/// node (C100 has 900 leaves).
pub const WINDOW: usize = 48;

const _: () = assert!(WINDOW <= MAX_ROWS);

/// A reusable solver of rectangular assignment problems (rows ≤ columns): the least total
/// cost of giving every row its own column.
#[derive(Debug, Default, Clone)]
pub struct Assignment {
    u: Vec<i64>,
    v: Vec<i64>,
    matched: Vec<usize>,
    way: Vec<usize>,
    minv: Vec<i64>,
    used: Vec<bool>,
}

impl Assignment {
    /// The least cost of matching every one of `rows` rows (at most [`MAX_ROWS`]) to a
    /// distinct one of `cols` columns, `cost(r, c)` each (use [`FORBIDDEN`] for pairs that
    /// may not be matched; real costs are taken within `±MAX_COST`), or `None` if no
    /// matching avoids every forbidden pair. Stops early with `Some(x)`, `x > limit`, as
    /// soon as the rows matched so far already cost more than `limit`.
    pub fn solve(
        &mut self,
        rows: usize,
        cols: usize,
        limit: i64,
        cost: impl Fn(usize, usize) -> i64,
    ) -> Option<i64> {
        if rows == 0 {
            return Some(0);
        }
        if rows > cols {
            return None;
        }
        debug_assert!(rows <= MAX_ROWS, "{rows} rows, more than MAX_ROWS");
        let cost = |r: usize, c: usize| {
            let x = cost(r, c);
            if x >= FORBIDDEN {
                FORBIDDEN
            } else {
                x.clamp(-MAX_COST, MAX_COST)
            }
        };
        // 1-based, column 0 is the virtual start of each augmenting path.
        self.u.clear();
        self.u.resize(rows + 1, 0);
        self.v.clear();
        self.v.resize(cols + 1, 0);
        self.matched.clear();
        self.matched.resize(cols + 1, 0);
        self.way.clear();
        self.way.resize(cols + 1, 0);
        for i in 1..=rows {
            self.matched[0] = i;
            let mut j0 = 0;
            self.minv.clear();
            self.minv.resize(cols + 1, i64::MAX);
            self.used.clear();
            self.used.resize(cols + 1, false);
            loop {
                self.used[j0] = true;
                let i0 = self.matched[j0];
                let mut delta = i64::MAX;
                let mut j1 = 0;
                for j in 1..=cols {
                    if self.used[j] {
                        continue;
                    }
                    let cur = cost(i0 - 1, j - 1) - self.u[i0] - self.v[j];
                    if cur < self.minv[j] {
                        self.minv[j] = cur;
                        self.way[j] = j0;
                    }
                    if self.minv[j] < delta {
                        delta = self.minv[j];
                        j1 = j;
                    }
                }
                for j in 0..=cols {
                    if self.used[j] {
                        let r = self.matched[j];
                        self.u[r] += delta;
                        self.v[j] -= delta;
                    } else {
                        self.minv[j] -= delta;
                    }
                }
                j0 = j1;
                if self.matched[j0] == 0 {
                    break;
                }
            }
            loop {
                let j1 = self.way[j0];
                self.matched[j0] = self.matched[j1];
                j0 = j1;
                if j0 == 0 {
                    break;
                }
            }
            // -v[0] is the optimum over the rows matched so far, which only grows.
            let so_far = -self.v[0];
            if so_far >= FORBIDDEN {
                return None;
            }
            if so_far > limit {
                return Some(so_far);
            }
        }
        Some(-self.v[0])
    }

    /// The column row `r` got in the last complete [`Assignment::solve`].
    pub fn column_of(&self, r: usize) -> Option<usize> {
        (1..self.matched.len())
            .find(|&j| self.matched[j] == r + 1)
            .map(|j| j - 1)
    }
}

/// The chain bound's data for one search: the exclusive leaves in depth-first order, which
/// platforms may take each, and the least duration of each after each earlier one on a
/// platform that may take both.
#[derive(Debug, Clone)]
pub struct Chains {
    /// The node indices of the exclusive leaves, in depth-first order.
    pub leaves: Vec<usize>,
    platforms: usize,
    /// `allowed[a * platforms + p]`: platform `p` may take leaf `a`.
    allowed: Vec<bool>,
    /// `after[a * WINDOW + (b - a - 1)]` (`a < b < a + WINDOW`): a lower bound on leaf
    /// `b`'s duration right after leaf `a` on one platform, or [`FORBIDDEN`]; filled row by
    /// row when first needed (`ready[a]`): on a large TST only the last rows ever are.
    after: Vec<i64>,
    ready: Vec<bool>,
    heads: Vec<i64>,
    useful: Vec<bool>,
    solver: Assignment,
    /// The last [`Chains::exceeds`] solved the whole assignment (it may stop early, or not
    /// solve at all with too many leaves left).
    solved: bool,
}

impl Chains {
    /// Sets up the data: `allowed(j, p)` for every leaf `j` (a node index, as in `leaves`)
    /// and platform `p`.
    pub fn new(
        leaves: Vec<usize>,
        platforms: usize,
        allowed: impl Fn(usize, usize) -> bool,
    ) -> Chains {
        let k = leaves.len();
        let mut ok = vec![false; k * platforms];
        for a in 0..k {
            for p in 0..platforms {
                ok[a * platforms + p] = allowed(leaves[a], p);
            }
        }
        Chains {
            leaves,
            platforms,
            allowed: ok,
            after: vec![FORBIDDEN; k * WINDOW],
            ready: vec![false; k],
            heads: Vec::new(),
            useful: Vec::new(),
            solver: Assignment::default(),
            solved: false,
        }
    }

    /// Fills row `a` of the table with `after(i, j, both)`: a lower bound on the duration of
    /// leaf `j` right after leaf `i` (node indices) where the platforms `both` may take
    /// both.
    fn fill(&mut self, a: usize, after: &impl Fn(usize, usize, &[usize]) -> i64) {
        let (k, n) = (self.leaves.len(), self.platforms);
        let mut both = Vec::with_capacity(n);
        for b in a + 1..k.min(a + WINDOW) {
            both.clear();
            both.extend((0..n).filter(|&p| self.allowed[a * n + p] && self.allowed[b * n + p]));
            if !both.is_empty() {
                self.after[a * WINDOW + (b - a - 1)] = after(self.leaves[a], self.leaves[b], &both);
            }
        }
        self.ready[a] = true;
    }

    /// Does the work left from leaf `from` (an index into `leaves`) on exceed what the
    /// platforms have time for? `free[p]` is when platform `p` is free, `bound` the bound,
    /// `head(p, j)` the duration of leaf `j` (a node index) as platform `p`'s next task
    /// (asked only where `p` may take it), `after` as in `Chains::fill`.
    pub fn exceeds(
        &mut self,
        from: usize,
        free: &[i64],
        bound: i64,
        head: impl Fn(usize, usize) -> i64,
        after: impl Fn(usize, usize, &[usize]) -> i64,
    ) -> bool {
        self.solved = false;
        let k = self.leaves.len();
        let rows = k - from.min(k);
        if rows == 0 || rows > WINDOW {
            return false;
        }
        for a in from..from + rows {
            if !self.ready[a] {
                self.fill(a, &after);
            }
        }
        let n = self.platforms;
        self.heads.clear();
        self.heads.resize(rows * n, FORBIDDEN);
        self.useful.clear();
        self.useful.resize(n, false);
        for r in 0..rows {
            for p in 0..n {
                if self.allowed[(from + r) * n + p] {
                    self.heads[r * n + p] = head(p, self.leaves[from + r]);
                    self.useful[p] = true;
                }
            }
        }
        let capacity: i64 = (0..n)
            .filter(|&p| self.useful[p])
            .map(|p| (bound - free[p]).max(0))
            .sum();
        let (heads, table) = (&self.heads, &self.after);
        let cost = |r: usize, c: usize| {
            if c < n {
                heads[r * n + c]
            } else if c - n < r {
                // Leaf `from + c - n` before leaf `from + r`.
                table[(from + c - n) * WINDOW + (r - (c - n) - 1)]
            } else {
                FORBIDDEN
            }
        };
        match self.solver.solve(rows, n + rows, capacity, cost) {
            None => true,
            Some(work) if work > capacity => true,
            Some(_) => {
                self.solved = true;
                false
            }
        }
    }

    /// After [`Chains::exceeds`] solved and said no: the platform whose chain the first
    /// remaining leaf heads in the least-work assignment.
    pub fn first_platform(&self) -> Option<usize> {
        if !self.solved {
            return None;
        }
        self.solver.column_of(0).filter(|&c| c < self.platforms)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn large_real_costs_are_never_mistaken_for_forbidden() {
        // Issue 10's false proof: with FORBIDDEN = 2^40, a real cost of that size (C1-P2
        // scaled by 1e10) read as "no assignment". Now every cost the limits admit works,
        // even in the widest window.
        let big = rade_constraints::limits::MAX_TIME;
        for rows in [1, 2, WINDOW] {
            let got = Assignment::default().solve(rows, rows, i64::MAX, |r, c| {
                if r == c {
                    big
                } else {
                    FORBIDDEN
                }
            });
            assert_eq!(got, Some(rows as i64 * big), "{rows} rows");
        }
        // A cost above MAX_COST is lowered, never forbidden: the bound only weakens.
        let got = Assignment::default().solve(2, 2, i64::MAX, |r, c| {
            if r == c {
                FORBIDDEN - 1
            } else {
                FORBIDDEN
            }
        });
        assert_eq!(got, Some(2 * MAX_COST));
        // And forbidden pairs stay forbidden next to the largest real costs.
        let got = Assignment::default().solve(2, 2, i64::MAX, |r, c| {
            if r == 0 && c == 0 {
                MAX_COST
            } else if r == 1 {
                FORBIDDEN
            } else {
                big
            }
        });
        assert_eq!(got, None);
    }

    fn brute(rows: usize, cols: usize, c: &[Vec<i64>]) -> Option<i64> {
        fn go(r: usize, rows: usize, used: &mut Vec<bool>, c: &[Vec<i64>]) -> Option<i64> {
            if r == rows {
                return Some(0);
            }
            let mut best: Option<i64> = None;
            for j in 0..used.len() {
                if used[j] || c[r][j] >= FORBIDDEN {
                    continue;
                }
                used[j] = true;
                if let Some(rest) = go(r + 1, rows, used, c) {
                    let t = rest + c[r][j];
                    best = Some(best.map_or(t, |b| b.min(t)));
                }
                used[j] = false;
            }
            best
        }
        go(0, rows, &mut vec![false; cols], c)
    }

    #[test]
    fn agrees_with_brute_force() {
        // A small deterministic generator, so failures reproduce.
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = |m: u64| {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed % m
        };
        let mut solver = Assignment::default();
        for _ in 0..2_000 {
            let rows = 1 + next(5) as usize;
            let cols = rows + next(3) as usize;
            let c: Vec<Vec<i64>> = (0..rows)
                .map(|_| {
                    (0..cols)
                        .map(|_| {
                            if next(4) == 0 {
                                FORBIDDEN
                            } else {
                                next(50) as i64
                            }
                        })
                        .collect()
                })
                .collect();
            let got = solver.solve(rows, cols, i64::MAX, |r, k| c[r][k]);
            assert_eq!(got, brute(rows, cols, &c), "{c:?}");
            // With a limit the answer is exact up to the limit and above it when beyond.
            if let Some(exact) = got.filter(|&x| x > 0) {
                let limit = exact / 2;
                let early = solver
                    .solve(rows, cols, limit, |r, k| c[r][k])
                    .expect("feasible with any limit");
                assert!(
                    early > limit && early <= exact,
                    "{early} for {exact} at {limit}"
                );
            }
        }
    }

    #[test]
    fn more_rows_than_columns_cannot_be_matched() {
        assert_eq!(Assignment::default().solve(3, 2, i64::MAX, |_, _| 1), None);
        assert_eq!(
            Assignment::default().solve(0, 0, i64::MAX, |_, _| 1),
            Some(0)
        );
    }
}
