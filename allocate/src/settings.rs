//! The search's settings (auction strategies, backtracking modes, the bound, the time limit)
//! and what it reports: outcomes, the step log's events, work counters.

use super::*;

/// How candidates bid for a node.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AuctionStrategy {
    /// The thesis's marginal cost: how much later the platform is free again.
    MarginalCost,
    /// When the task would end on that platform.
    EarliestFinish,
    /// Team-aware: the whole TST's earliest end after tentatively allocating the node
    /// (ties broken by the task's own end).
    Makespan,
    /// Team-aware with lookahead: the TST's earliest end after tentatively allocating the
    /// node and then the next [`Settings::lookahead`] leaves greedily (earliest finish), so that a
    /// bid accounts for what taking the task does to the tasks right after it.
    Lookahead,
    /// Like `Lookahead`, with the thesis's marginal cost as the rollout's choice.
    LookaheadMarginal,
}

/// How many leaves the lookahead bid rolls out by default.
pub const LOOKAHEAD: usize = 9;

impl AuctionStrategy {
    /// Every strategy, best first.
    pub const ALL: [AuctionStrategy; 5] = [
        AuctionStrategy::Lookahead,
        AuctionStrategy::LookaheadMarginal,
        AuctionStrategy::Makespan,
        AuctionStrategy::EarliestFinish,
        AuctionStrategy::MarginalCost,
    ];

    /// Its command-line name.
    pub fn name(self) -> &'static str {
        match self {
            AuctionStrategy::MarginalCost => "marginal-cost",
            AuctionStrategy::EarliestFinish => "earliest-finish",
            AuctionStrategy::Makespan => "makespan",
            AuctionStrategy::Lookahead => "lookahead",
            AuctionStrategy::LookaheadMarginal => "lookahead-marginal",
        }
    }

    /// Looks a name up.
    pub fn from_name(s: &str) -> Option<AuctionStrategy> {
        AuctionStrategy::ALL.into_iter().find(|a| a.name() == s)
    }
}

/// How the search backtracks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backtracking {
    /// To the latest decision (sections 4.5 and 5.4.9: no protocol of its own).
    Chronological,
    /// Conflict-directed: to the latest decision the failure's conflict cycles depend on.
    Backjumping,
    /// The thesis's backjumping (section 4.5.1): Search Upwards disconnects the allocated
    /// branches left of the failure point, level by level, until the failed node fits;
    /// Search Downwards reconnects them and disconnects them again one at a time in reverse
    /// allocation order, descending into the branch whose removal lets it fit, down to the
    /// backjump point.
    SearchUpDown,
}

impl Backtracking {
    /// Every mode.
    pub const ALL: [Backtracking; 3] = [
        Backtracking::Chronological,
        Backtracking::Backjumping,
        Backtracking::SearchUpDown,
    ];

    /// Its command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Backtracking::Chronological => "chronological",
            Backtracking::Backjumping => "backjumping",
            Backtracking::SearchUpDown => "search-up-down",
        }
    }

    /// Looks a name up.
    pub fn from_name(s: &str) -> Option<Backtracking> {
        Backtracking::ALL.into_iter().find(|b| b.name() == s)
    }
}

/// Which of rade's prunings the search uses beyond the TST's own constraints (thesis
/// chapter 4's search has none of them). Each keeps the search complete; each only removes
/// states that have no allocation under the bound.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Prune {
    /// Only the TST's constraints and those of the allocations made: an unallocated leaf
    /// may take no time at all, and no bound is checked ahead of the allocations. The
    /// thesis's search.
    None,
    /// Every unallocated leaf kept at its least duration in the network, and the energy and
    /// chain bounds: cuts that compare what is left to do with the time left.
    Bounds,
    /// Bounds, and dominance of failed states (up to interchangeable platforms). The default.
    All,
}

impl Prune {
    /// Every level.
    pub const ALL: [Prune; 3] = [Prune::None, Prune::Bounds, Prune::All];

    /// Its command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Prune::None => "none",
            Prune::Bounds => "bounds",
            Prune::All => "all",
        }
    }

    /// Looks a name up.
    pub fn from_name(s: &str) -> Option<Prune> {
        Prune::ALL.into_iter().find(|p| p.name() == s)
    }
}

/// What the search did, step by step (see [`Search::record`]), with node and platform names.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Event {
    /// The auction's order of the bidders for a node.
    Auction { node: String, order: Vec<String> },
    /// The node's constraints on that platform were added and are consistent.
    Allocated { node: String, platform: String },
    /// They were inconsistent: not allocated.
    Rejected { node: String, platform: String },
    /// An allocation taken back when backtracking.
    Undone { node: String, platform: String },
    /// No candidate fits `failed`; the search goes back to `to` (None: no allocation).
    Backtrack { failed: String, to: Option<String> },
    /// Search Upwards/Downwards: with the allocations of `disconnected` removed, does the
    /// failed node fit?
    Test {
        failed: String,
        disconnected: Vec<String>,
        fits: bool,
    },
    /// Section 5.4.9: Search Upwards for `failed` left this search's part of the TST: the
    /// delegator above goes on (logged by both).
    HandedUp { failed: String },
}

/// Search settings.
#[derive(Debug, Clone, Copy)]
pub struct Settings {
    pub strategy: AuctionStrategy,
    pub backtracking: Backtracking,
    /// The user constraint `root.TE <= bound`.
    pub bound: Option<i64>,
    /// Stop searching after this long.
    pub time_limit: Duration,
    /// Leaves the lookahead strategy rolls out per bid.
    pub lookahead: usize,
    /// Limited discrepancy search: allow at most this many nodes to take other than their
    /// auction's winner (`None`: no limit, a complete search). A search cut by the limit
    /// that finds nothing is [`Outcome::Stopped`], never `Infeasible`.
    pub discrepancies: Option<u32>,
    /// With a bound, try first the candidate that heads the node's chain in the chain
    /// bound's least-work assignment (see [`crate::chains`]), then the others in bid order.
    /// `false`: strictly in bid order, as the thesis does.
    pub steer: bool,
    /// Which of rade's prunings to use ([`Prune::All`], the default; [`Prune::None`]: the
    /// thesis's search).
    pub prune: Prune,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            strategy: AuctionStrategy::Lookahead,
            backtracking: Backtracking::Backjumping,
            bound: None,
            time_limit: Duration::from_secs(60),
            lookahead: LOOKAHEAD,
            discrepancies: None,
            steer: true,
            prune: Prune::All,
        }
    }
}

/// One allocated node.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Allocated {
    pub node: String,
    pub platform: usize,
    pub start: i64,
    pub end: i64,
}

/// What the search found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Outcome {
    /// An allocation, every node in depth-first order, with its earliest schedule.
    Allocated {
        nodes: Vec<Allocated>,
        makespan: i64,
    },
    /// The search was exhaustive: no allocation meets the constraints.
    Infeasible,
    /// The time limit stopped the search before it could decide.
    Stopped,
}

/// Work counters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counters {
    /// Auctions run.
    pub auctions: u64,
    /// Allocations tried (candidates whose constraints were added and checked).
    pub tries: u64,
    /// Consistency checks of the temporal network (local CSP invocations).
    pub checks: u64,
    /// Allocations undone.
    pub undos: u64,
    /// Backjumps over at least one decision.
    pub backjumps: u64,
    /// Nodes cut by the energy lower bound or the chain bound.
    pub energy_cuts: u64,
    /// Nodes cut because an earlier search state that failed dominates theirs.
    pub dominance_cuts: u64,
    /// Subtrees delegated to the platform in charge of them (see [`Search::in_charge`]).
    pub subtree_delegations: u64,
    /// Activation messages to the allocator of a delegated subtree.
    pub activations: u64,
    /// Section 5.4.9's activations: questions to a failure point allocator on another
    /// platform (can the failure point be allocated with these parts disconnected?).
    pub failure_point_activations: u64,
    /// Search Downwards asked of the platform in charge of a branch (section 5.4.9).
    pub downward_searches: u64,
}

impl std::fmt::Display for Event {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Event::Auction { node, order } => write!(f, "auction {node}: {}", order.join(" ")),
            Event::Allocated { node, platform } => write!(f, "allocate {node} to {platform}"),
            Event::Rejected { node, platform } => {
                write!(f, "reject {node} on {platform}: inconsistent")
            }
            Event::Undone { node, platform } => write!(f, "undo {node} on {platform}"),
            Event::Backtrack { failed, to } => match to {
                Some(to) => write!(f, "no candidate fits {failed}: back to {to}"),
                None => write!(f, "no candidate fits {failed}: no allocation"),
            },
            Event::HandedUp { failed } => write!(
                f,
                "no allocation of {failed} with this part disconnected: search upwards goes on above"
            ),
            Event::Test {
                failed,
                disconnected,
                fits,
            } => write!(
                f,
                "test {failed} with [{}] disconnected: {}",
                disconnected.join(" "),
                if *fits { "fits" } else { "does not fit" }
            ),
        }
    }
}

impl Counters {
    /// Adds another search's work.
    pub fn add(&mut self, b: &Counters) {
        self.auctions += b.auctions;
        self.tries += b.tries;
        self.checks += b.checks;
        self.undos += b.undos;
        self.backjumps += b.backjumps;
        self.energy_cuts += b.energy_cuts;
        self.dominance_cuts += b.dominance_cuts;
        self.subtree_delegations += b.subtree_delegations;
        self.activations += b.activations;
        self.failure_point_activations += b.failure_point_activations;
        self.downward_searches += b.downward_searches;
    }
}
