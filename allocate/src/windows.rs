//! The anytime improvement of an unbounded allocation: searches of neighbourhoods (windows
//! of leaves left free) of the best allocation found ([`Windows`], [`WindowWalk`]).

use super::*;

/// The anytime improvement of an unbounded allocation: large neighbourhoods. Every leaf but
/// a window of `width` consecutive leaves (in depth-first order) keeps its platform in the
/// best allocation, and a complete search of the window, bounded one below the best, looks
/// for a tighter allocation within `slice`; windows slide by half their width and widen by
/// half after a whole pass finds nothing. On the carrier instances this finds far tighter
/// allocations in a second than tightening the bound over the whole TST does (C4-P4: 233
/// against 278; see docs/performance.md), because a bound prunes a small neighbourhood
/// hard. Any allocation found is a real one (the search checks every constraint); nothing
/// is proven.
#[derive(Debug, Clone, Copy)]
pub struct Windows {
    pub width: usize,
    pub slice: Duration,
    pub strategy: AuctionStrategy,
    /// A work budget: each window's search stops after this many tries
    /// ([`Search::limit_tries`]), and the walk after `windows` windows. With both set and
    /// the time budget and slice out of reach, the improvement is the same on any machine.
    pub tries: Option<u64>,
    pub windows: Option<usize>,
}

impl Default for Windows {
    fn default() -> Self {
        Windows {
            width: 8,
            slice: Duration::from_millis(50),
            strategy: AuctionStrategy::Lookahead,
            tries: None,
            windows: None,
        }
    }
}

/// Where [`Windows`] is in its walk over a TST's leaves (a plain state machine: the
/// delegation agent drives it with searches by agents, [`improve_by_windows`] alone).
#[derive(Debug, Clone)]
pub struct WindowWalk {
    /// The leaves' indices, in depth-first order.
    leaves: Vec<usize>,
    nodes: usize,
    width: usize,
    at: usize,
    idle: usize,
    /// A window of every leaf failed completely: the best is the tightest.
    proven: bool,
    /// A window of every leaf found nothing in its time: every further window is the same.
    over: bool,
}

impl WindowWalk {
    pub fn new(tst: &Node, width: usize) -> WindowWalk {
        let order = tst.walk();
        let leaves: Vec<usize> = (0..order.len()).filter(|&j| order[j].is_leaf()).collect();
        WindowWalk {
            width: width.clamp(1, leaves.len().max(1)),
            leaves,
            nodes: order.len(),
            at: 0,
            idle: 0,
            proven: false,
            over: false,
        }
    }

    /// The last window held every leaf and its search failed completely: no allocation is
    /// tighter than the best, and the walk is over.
    pub fn proven(&self) -> bool {
        self.proven
    }

    /// The next neighbourhood of `best` (an allocation of every node, in depth-first
    /// order): per node the platform it keeps (`None`: free), for [`Search::fix`]. `None`
    /// if the TST has no leaves.
    pub fn next(&mut self, best: &[Allocated]) -> Option<Vec<Option<usize>>> {
        if self.leaves.is_empty() || best.len() != self.nodes || self.proven || self.over {
            return None;
        }
        let n = self.leaves.len();
        let free: BTreeSet<usize> = (self.at..self.at + self.width)
            .map(|k| self.leaves[k % n])
            .collect();
        self.at = (self.at + self.width.div_ceil(2)) % n;
        Some(
            (0..self.nodes)
                .map(|j| {
                    (self.leaves.binary_search(&j).is_ok() && !free.contains(&j))
                        .then(|| best[j].platform)
                })
                .collect(),
        )
    }

    /// What the last neighbourhood's search found: a tighter allocation, none (a complete
    /// search), or nothing in its time.
    pub fn found(&mut self, outcome: &Outcome) {
        if matches!(outcome, Outcome::Allocated { .. }) {
            self.idle = 0;
            return;
        }
        if self.width == self.leaves.len() {
            // Every window from here on would be this one.
            self.proven = matches!(outcome, Outcome::Infeasible);
            self.over = true;
            return;
        }
        self.idle += self.width.div_ceil(2);
        if self.idle >= self.leaves.len() {
            // A whole pass found nothing: look at wider neighbourhoods.
            self.idle = 0;
            self.width = (self.width + self.width.div_ceil(2)).min(self.leaves.len());
        }
    }
}

/// Improves `best` by [`Windows`] for `budget`, or until a window of every leaf has been
/// searched without success (which proves nothing is tighter if that search was complete).
pub fn improve_by_windows<M: PlatformModel + ?Sized>(
    model: &M,
    tst: &Node,
    settings: Settings,
    mut best: Outcome,
    budget: Duration,
    plan: Windows,
    counters: &mut Counters,
) -> Result<Outcome, SearchError> {
    let started = Instant::now();
    let mut walk = WindowWalk::new(tst, plan.width);
    let mut searched = 0;
    while let Outcome::Allocated { nodes, makespan } = &best {
        let left = budget.saturating_sub(started.elapsed());
        if left.is_zero() || plan.windows.is_some_and(|w| searched >= w) {
            break;
        }
        searched += 1;
        let Some(fixed) = walk.next(nodes) else {
            break;
        };
        let mut s = match Search::new(
            model,
            tst,
            Settings {
                strategy: plan.strategy,
                bound: Some(makespan - 1),
                time_limit: plan.slice.min(left),
                discrepancies: None,
                ..settings
            },
        ) {
            Ok(s) => s,
            Err(SearchError::Structure(_)) => break,
            Err(e) => return Err(e),
        };
        s.fix(fixed);
        if let Some(t) = plan.tries {
            s.limit_tries(t);
        }
        let o = s.run();
        counters.add(&s.total_counters());
        walk.found(&o);
        if matches!(o, Outcome::Allocated { .. }) {
            best = o;
        }
    }
    Ok(best)
}
