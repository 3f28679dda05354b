//! AllocateTST (thesis section 4.5) as plain types: the search that the delegation agents
//! run, over a TST and a set of platforms.
//!
//! The search is depth-first over the TST's nodes. For each node it looks up the candidates
//! (platforms with the capability), runs an auction among them with an [`AuctionStrategy`],
//! and tries them in bid order: allocating a leaf adds its resource constraints (minimum
//! duration from the platform's previous position) and its booking constraint (it starts
//! after the platform's previous exclusive task) to the temporal network, which is checked
//! at once; an inconsistent allocation is undone. When no candidate fits, the search
//! backtracks, chronologically, by conflict-directed backjumping (the temporal core
//! explains every rejection by a cycle of constraints, each constraint is tagged with the
//! decisions it depends on, and the search jumps back to the latest of them), or by the
//! thesis's Search Upwards / Search Downwards (section 4.5.1; [`Backtracking::SearchUpDown`]).
//!
//! Sound pruning keeps the search complete: every leaf not yet allocated is kept in the
//! network with the shortest duration any capable platform could achieve, so a bound fails
//! as early as the structure allows. With a bound, the search is exhaustive: it finds an
//! allocation whenever one exists, or proves there is none (unless its time limit stops it,
//! which the outcome says).
//!
//! The search is distributed by who is in charge (section 4.5: "a platform is in charge of
//! all nodes below a node it has been allocated"): with [`Search::in_charge`], a composite
//! node allocated to another platform is a delegation of its subtree ([`Step::NeedSubtree`]),
//! which that platform allocates with its own [`Search::within`] the allocation so far; a
//! failure that depends on decisions inside a delegated subtree is an activation of its
//! allocator ([`Search::resume`] with the conflict), section 5.4.9's backjumping protocol.
//! [`Search::run`] drives such nested searches in one thread.
//!
//! More prunings keep bounded searches complete: dominance of failed states, up to
//! swapping platforms the model calls interchangeable ([`PlatformModel::interchangeable`]),
//! the energy bound, and the chain bound ([`crate::chains`]): the least work the remaining
//! leaves need, empty legs included, as an assignment of each to its predecessor on a
//! platform ([`PlatformModel::duration_after`]), against the time the platforms have left.
//! Its assignment also steers the search ([`Settings::steer`]): the candidate it makes head
//! the node's chain is tried first, then the others in bid order; the thesis's strict bid
//! order is `steer: false` (`--order bids`), which the thesis replays use. The anytime improvement of unbounded allocations searches
//! neighbourhoods of the best one ([`Windows`]); the tightest search tightens the bound
//! ([`TighteningPlan`]).
//!
//! This module is what one allocator computes; [`crate::delegation`] runs it with the
//! auctions as ACL conversations ([`Search::step`] asks for one, [`Search::supply_auction`]
//! answers with the bidders' order and durations), the subtree requests and activations as
//! ACL requests to the platforms in charge, and asks it for the next allocation
//! ([`Search::next`]) when a delegation is refused. [`Search::record`] keeps a step log
//! (`rade allocate --explain`).

use std::collections::{BTreeSet, HashMap};
use std::time::{Duration, Instant};

use rade_constraints::temporal::{Conflict, EdgeId, Point, Stn, ORIGIN};
use rade_tst::{Node, Task};

use crate::chains::Chains;

/// What AllocateTST needs to know about the platforms.
pub trait PlatformModel {
    /// How many platforms.
    fn platforms(&self) -> usize;
    /// A platform's name.
    fn name(&self, p: usize) -> &str;
    /// The capability names platform `p` registers in the DF.
    fn capabilities(&self, p: usize) -> Vec<String>;
    /// Can platform `p` take `node` (composite nodes included)?
    fn capable(&self, p: usize, node: &Node) -> bool;
    /// The minimum duration of leaf `node` on `p`, after `history`: the exclusive tasks `p`
    /// does before it, in order (empty: it starts from its start state).
    fn duration(&self, p: usize, history: &[&Node], node: &Node) -> i64;
    /// A lower bound of the duration of `node` on any capable platform.
    fn min_duration(&self, node: &Node) -> i64;
    /// Does `node` occupy its platform exclusively?
    fn exclusive(&self, node: &Node) -> bool;
    /// A lower bound on leaf `node`'s duration on `p` when `prev` is the exclusive task `p`
    /// does just before it, whatever `p` did before that. `None` (the default): the model
    /// cannot say, and the search assumes [`PlatformModel::min_duration`]. The search's
    /// chain bound (see [`crate::chains`]) is as strong as these are tight.
    fn duration_after(&self, _p: usize, _prev: &Node, _node: &Node) -> Option<i64> {
        None
    }
    /// A key of platform `p`'s state after `history` such that equal keys give every later
    /// task the same duration on `p` (its position, for a UAV). `None` (the default): the
    /// model cannot say, and the search does not compare states (no dominance pruning).
    fn state_key(&self, _p: usize, _history: &[&Node]) -> Option<[u64; 2]> {
        None
    }
    /// Platforms with the same `Some` class are interchangeable: capable of the same leaves,
    /// equally exclusive, and with equal [`PlatformModel::state_key`]s they give every leaf
    /// the same duration (they may differ in composite nodes, which take no time and never
    /// enter a history). The search then compares states up to swapping such platforms:
    /// P1 at the carrier free at 40 and P2 at a box free at 30 is the same state as the other
    /// way round. `None` (the default): the platform is like no other.
    fn interchangeable(&self, _p: usize) -> Option<u64> {
        None
    }
    /// The capability (the DF service type) a platform needs to take `node`: the action's
    /// name for a leaf, [`COORDINATE`] for a composite node.
    fn capability(&self, node: &Node) -> String {
        if node.is_leaf() {
            node.kind().to_string()
        } else {
            COORDINATE.to_string()
        }
    }
}

/// The capability of coordinating a composite node's children.
pub const COORDINATE: &str = "coordinate";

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
    }
}

struct Decision {
    platform: usize,
    edges: Vec<EdgeId>,
    /// The same constraints as (from, to, gap), to reconnect them after a disconnection.
    triples: Vec<(Point, Point, i64)>,
    /// The decisions they depend on: `support.0..=support.1`.
    support: (usize, usize),
}

/// A node of the depth-first search in progress.
#[derive(Debug)]
struct Frame {
    j: usize,
    /// The candidates in bid order, once the auction is done.
    candidates: Option<Vec<usize>>,
    next: usize,
    conflict: BTreeSet<usize>,
    /// Durations the bidders stated, by platform (a bid overrides the search's own model).
    durations: HashMap<usize, i64>,
    /// The search state when the frame was entered, if it can be compared (see
    /// [`Search::dominated`]).
    state: Option<State>,
    /// Every admissible candidate was offered (none refused to bid): only then does the
    /// frame's failure say something about its state.
    every_candidate: bool,
    /// The platform in charge of this composite node's subtree, which it allocated (see
    /// [`Search::in_charge`]); the decisions below the node are its proposal.
    remote: Option<usize>,
}

/// What the rest of the search depends on at a node: per platform its state key and when it
/// is free, and the earliest times of the points the remaining nodes are constrained by.
#[derive(Debug, Clone)]
struct State {
    /// Per platform (in canonical order, see [`Search::state_at`]) its class and state key.
    keys: Vec<[u64; 3]>,
    times: Vec<i64>,
}

impl Frame {
    fn new(j: usize) -> Frame {
        Frame {
            j,
            candidates: None,
            next: 0,
            conflict: BTreeSet::new(),
            durations: HashMap::new(),
            state: None,
            every_candidate: true,
            remote: None,
        }
    }
}

/// A node's allocation as a subtree search is given it or proposes it: its platform and,
/// for a leaf, the duration its bidder stated.
pub type Given = (usize, Option<i64>);

/// The answer of the platform in charge of a subtree (see [`Search::supply_subtree`]): its
/// allocation, or why there is none (`None`: it cannot say, out of time).
pub type SubtreeAnswer = Result<Vec<Given>, Option<BTreeSet<usize>>>;

/// What the search needs next.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Step {
    /// Auction node `node` (an index into [`Search::order`]) among `candidates` (platform
    /// indices) and hand the result to [`Search::supply_bids`].
    NeedAuction { node: usize, candidates: Vec<usize> },
    /// Composite node `node` is allocated to `platform`, which is then in charge of its
    /// subtree (thesis section 4.5): it must allocate the subtree and answer through
    /// [`Search::supply_subtree`]. With `activation: None` this is a delegation (the
    /// platform starts a [`Search::within`] the allocation so far, [`Search::given`]);
    /// with `Some(conflict)` it is section 5.4.9's activation message to the failure point
    /// allocator: a failure here depends on decisions inside that subtree, and the platform
    /// must resume its search with the conflict ([`Search::resume`]) for its next
    /// allocation of the subtree.
    NeedSubtree {
        node: usize,
        platform: usize,
        activation: Option<BTreeSet<usize>>,
    },
    /// The search is over.
    Done(Outcome),
}

/// A search's temporal network (see [`Search::network`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Network {
    /// Per point, the node (index into [`Search::order`]) it is the start or end of.
    pub node_of: Vec<Option<usize>>,
    pub edges: Vec<rade_constraints::temporal::Edge>,
    /// The earliest schedule of every point.
    pub schedule: Vec<i64>,
}

/// What a bidder is told about the allocation in progress (see [`Search::bid_context`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BidContext {
    pub earliest: i64,
    pub free: i64,
    pub history: Vec<String>,
}

/// One AllocateTST search over a TST.
pub struct Search<'a, M: PlatformModel + ?Sized> {
    model: &'a M,
    order: Vec<&'a Node>,
    start: Vec<Point>,
    end: Vec<Point>,
    stn: Stn,
    root_end: Point,
    decisions: Vec<Decision>,
    /// Which decisions each edge depends on (edges of the structure depend on none).
    edge_support: HashMap<EdgeId, (usize, usize)>,
    settings: Settings,
    deadline: Instant,
    stopped: bool,
    /// `remaining[j]`: the least work the exclusive leaves from `j` on need in all.
    remaining: Vec<i64>,
    /// The chain bound's data, with a bound (see [`crate::chains`]).
    chains: Option<Chains>,
    suggested: Option<(usize, usize)>,
    /// Per platform, the decisions (node indices) of its exclusive tasks, in order.
    tasks: Vec<Vec<usize>>,
    /// The same tasks' nodes: the platform's history for its resource model.
    task_nodes: Vec<Vec<&'a Node>>,
    /// The depth-first search in progress, innermost frame last.
    stack: Vec<Frame>,
    /// A failed subtree's conflict set, for the top frame to take.
    pending: Option<BTreeSet<usize>>,
    /// The candidates of the auction the search waits for.
    awaiting: Option<Vec<usize>>,
    finished: Option<Outcome>,
    /// `parent[j]`: the index of node `j`'s parent (`None` for the root).
    parent: Vec<Option<usize>>,
    /// `end_of[j]`: one past the last node of `j`'s subtree (subtrees are contiguous in
    /// depth-first order).
    end_of: Vec<usize>,
    /// What the search did, if asked to record it.
    events: Option<Vec<Event>>,
    /// `frontier[j]`: the points of nodes before `j` that a constraint links to a node from
    /// `j` on (`None`: states cannot be compared in this TST).
    frontier: Option<Vec<Vec<Point>>>,
    /// Failed states by node and platform keys: a later state no better in every time fails.
    failed: Vec<HashMap<Vec<[u64; 3]>, Failed>>,
    failed_size: usize,
    /// Per platform its interchangeability class (unique unless the model says otherwise).
    classes: Vec<u64>,
    /// States are compared up to swapping interchangeable platforms (see
    /// [`PlatformModel::interchangeable`]); turned off for good when a bidder refuses, since a
    /// refusal tells platforms of one class apart.
    symmetric: bool,
    /// A candidate was skipped by the discrepancy limit: the search is not complete.
    limited: bool,
    /// Composite nodes allocated to a platform other than `me` are delegated with their
    /// subtree (see [`Search::in_charge`]).
    delegating: bool,
    me: Option<usize>,
    /// The nodes this search allocates: `floor..ceiling` (all, unless [`Search::within`]).
    floor: usize,
    ceiling: usize,
    /// Why the search failed, once it has: the decisions before `floor` it depends on.
    conflict_out: Option<BTreeSet<usize>>,
    /// The subtree the search waits for (node, platform, activation).
    awaiting_subtree: Option<(usize, usize, Option<BTreeSet<usize>>)>,
    /// Delegated subtrees no longer used, for the driver to release.
    released: Vec<(usize, usize)>,
    /// Per node, the platform it must take (see [`Search::fix`]).
    fixed: Vec<Option<usize>>,
    /// With [`Search::run`]: the searches of the subtrees delegated, by node, and the work
    /// of those released.
    children: HashMap<usize, Search<'a, M>>,
    released_work: Counters,
    pub counters: Counters,
}

/// The failed states of one node and platform keys: their times, flat, and each one's sum
/// (a state can only dominate one whose times sum to no less, a cheap first test).
#[derive(Debug, Default)]
struct Failed {
    sums: Vec<i64>,
    times: Vec<i64>,
}

impl Failed {
    /// Is some kept state no later than `t` in every time?
    fn dominates(&self, t: &[i64]) -> bool {
        let (w, sum) = (t.len(), t.iter().sum::<i64>());
        self.sums.iter().enumerate().any(|(i, &s)| {
            s <= sum
                && self.times[i * w..(i + 1) * w]
                    .iter()
                    .zip(t)
                    .all(|(a, b)| a <= b)
        })
    }

    /// Keeps `t`, dropping the kept states it dominates.
    fn insert(&mut self, t: &[i64]) {
        let (w, sum) = (t.len(), t.iter().sum::<i64>());
        let mut kept = 0;
        for i in 0..self.sums.len() {
            let row = i * w..(i + 1) * w;
            let dominated =
                self.sums[i] >= sum && self.times[row.clone()].iter().zip(t).all(|(a, b)| b <= a);
            if !dominated {
                if kept != i {
                    self.sums[kept] = self.sums[i];
                    self.times.copy_within(row, kept * w);
                }
                kept += 1;
            }
        }
        self.sums.truncate(kept);
        self.times.truncate(kept * w);
        self.sums.push(sum);
        self.times.extend_from_slice(t);
    }
}

/// How many times the failed-state store keeps at most (about 16 MB).
const FAILED_CAPACITY: usize = 2_000_000;

/// Why a TST cannot be searched.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum SearchError {
    #[error("the TST's structure alone is inconsistent (check its where-constraints): {0}")]
    Structure(String),
    #[error("node {0} is a loop, select or goal, which must be expanded before allocation")]
    Unexpanded(String),
    #[error("node {node}: `{constraint}` cannot be searched: {reason}")]
    Constraint {
        node: String,
        constraint: String,
        reason: String,
    },
}

impl<M: PlatformModel + ?Sized> std::fmt::Debug for Search<'_, M> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Search")
            .field("nodes", &self.order.len())
            .field("allocated", &self.decisions.len())
            .field("counters", &self.counters)
            .finish()
    }
}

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
            if n.is_leaf() {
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
        for n in &order {
            for rel in &n.constraints {
                add_where(&mut stn, &points, n, rel)?;
            }
        }
        if let Some(b) = settings.bound {
            stn.add_upper(ORIGIN, root_end, b).map_err(|_| {
                SearchError::Structure(format!(
                    "the bound {b} is below what the structure alone needs"
                ))
            })?;
        }
        let mut remaining = vec![0i64; order.len() + 1];
        for j in (0..order.len()).rev() {
            let w = if order[j].is_leaf() && model.exclusive(order[j]) {
                model.min_duration(order[j])
            } else {
                0
            };
            remaining[j] = remaining[j + 1] + w;
        }
        // Dominance needs a network where being earlier never hurts: no upper bound between
        // two nodes' points (only against the origin, as the bound is), and no compound
        // tasks or pre-assigned platforms (admissibility would depend on earlier choices).
        let comparable = order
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
            (0..=order.len())
                .map(|j| {
                    let mut pts: Vec<Point> = links
                        .iter()
                        .filter(|(mine, other, _)| *mine < j && *other >= j)
                        .map(|(_, _, p)| *p)
                        .collect();
                    pts.sort_by_key(|p| p.0);
                    pts.dedup();
                    pts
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
            edge_support: HashMap::new(),
            settings,
            deadline,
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
            floor: 0,
            ceiling: order_len,
            conflict_out: None,
            awaiting_subtree: None,
            released: Vec::new(),
            children: HashMap::new(),
            released_work: Counters::default(),
            fixed: Vec::new(),
            counters: Counters::default(),
        })
    }

    /// The state at node `j` (the decisions before it made), if it can be compared: per
    /// platform its class, state key and free time, and the frontier's earliest times.
    /// Interchangeable platforms are listed sorted by key and time, so two states that differ
    /// by swapping such platforms look alike, and componentwise comparison of the sorted times
    /// of equal keys is exactly "some swap makes every time no earlier".
    fn state_at(&self, j: usize) -> Option<State> {
        let frontier = self.frontier.as_ref()?.get(j)?;
        let n = self.model.platforms();
        let mut per: Vec<([u64; 3], i64)> = Vec::with_capacity(n);
        for p in 0..n {
            let [a, b] = self.model.state_key(p, &self.task_nodes[p])?;
            let class = if self.symmetric {
                self.classes[p]
            } else {
                (1 << 63) | p as u64
            };
            let free = self.free_before(p, self.decisions.len());
            per.push(([class, a, b], free));
        }
        if self.symmetric {
            per.sort_unstable();
        }
        let keys = per.iter().map(|x| x.0).collect();
        let mut times: Vec<i64> = per.iter().map(|x| x.1).collect();
        times.extend(frontier.iter().map(|&pt| self.stn.earliest(pt)));
        Some(State { keys, times })
    }

    /// Is `state` at node `j` no better than a state there that failed? Then it fails too:
    /// the same platform states, and every time at least as late, in a network where
    /// later never helps.
    fn dominated(&self, j: usize, state: &State) -> bool {
        self.failed
            .get(j)
            .and_then(|m| m.get(&state.keys))
            .is_some_and(|f| f.dominates(&state.times))
    }

    fn remember_failure(&mut self, j: usize, state: State) {
        if self.failed_size + state.times.len() > FAILED_CAPACITY {
            return;
        }
        if self.failed.len() <= j {
            self.failed.resize_with(j + 1, HashMap::new);
        }
        self.failed_size += state.times.len();
        self.failed[j]
            .entry(state.keys)
            .or_default()
            .insert(&state.times);
    }

    /// Takes the state of frame `top` (node `j`) on entering it; true if a failed state
    /// dominates it.
    fn frame_state(&mut self, top: usize, j: usize) -> bool {
        let Some(state) = self.state_at(j) else {
            return false;
        };
        if self.dominated(j, &state) {
            return true;
        }
        self.stack[top].state = Some(state);
        false
    }

    /// Records every step from now on (see [`Search::events`]).
    pub fn record(&mut self) {
        self.events.get_or_insert_with(Vec::new);
    }

    /// The steps recorded.
    pub fn events(&self) -> &[Event] {
        self.events.as_deref().unwrap_or(&[])
    }

    fn log(&mut self, e: impl FnOnce(&Self) -> Event) {
        if self.events.is_some() {
            let e = e(self);
            if let Some(v) = self.events.as_mut() {
                v.push(e);
            }
        }
    }

    fn names(&self, j: usize, p: usize) -> (String, String) {
        (self.order[j].name.clone(), self.model.name(p).to_string())
    }

    /// Can `p` take node `j` here: capable, the operator's pre-assigned platform if there is
    /// one, and the platform of any earlier node of the same compound task.
    fn admissible(&self, p: usize, j: usize) -> bool {
        let node = self.order[j];
        if !self.allowed(p, j) {
            return false;
        }
        if let Some(g) = &node.compound {
            if let Some(d) = (0..j).find(|&d| self.order[d].compound.as_ref() == Some(g)) {
                return self.decisions[d].platform == p;
            }
        }
        true
    }

    /// A lower bound on the makespan of any completion of the first `j` decisions: every
    /// platform does its remaining tasks after its current last one (tasks are booked in
    /// depth-first order), so the platforms' free times plus the least remaining work, over
    /// the number of platforms, cannot be beaten.
    fn energy_bound(&self, j: usize) -> i64 {
        let n = self.model.platforms() as i64;
        if n == 0 || self.remaining[j] == 0 {
            return 0;
        }
        let free: i64 = (0..self.model.platforms())
            .map(|p| self.free_before(p, j))
            .sum();
        let total = free + self.remaining[j];
        (total + n - 1) / n
    }

    /// Can `p` take node `j` whatever the earlier decisions: capable, and the platform fixed
    /// or pre-assigned, if any.
    fn allowed(&self, p: usize, j: usize) -> bool {
        let node = self.order[j];
        self.model.capable(p, node)
            && self.fixed.get(j).copied().flatten().is_none_or(|f| f == p)
            && node
                .platform
                .as_ref()
                .is_none_or(|w| self.model.name(p) == w)
    }

    /// The chain bound's data for this search (see [`crate::chains`]).
    fn new_chains(&self) -> Chains {
        let leaves: Vec<usize> = (0..self.order.len())
            .filter(|&j| self.order[j].is_leaf() && self.model.exclusive(self.order[j]))
            .collect();
        Chains::new(leaves, self.model.platforms(), |j, p| self.allowed(p, j))
    }

    /// Does the chain bound (see [`crate::chains`]) rule out every completion of the
    /// decisions before `j` (all made) within the bound?
    fn chains_exceed(&mut self, j: usize) -> bool {
        let Some(bound) = self.settings.bound else {
            return false;
        };
        let mut chains = match self.chains.take() {
            Some(c) => c,
            None => self.new_chains(),
        };
        let from = chains.leaves.partition_point(|&l| l < j);
        let free: Vec<i64> = (0..self.model.platforms())
            .map(|p| self.free_before(p, self.decisions.len()))
            .collect();
        let (model, order, history) = (self.model, &self.order, &self.task_nodes);
        let out = chains.exceeds(
            from,
            &free,
            bound,
            |p, leaf| model.duration(p, &history[p], order[leaf]),
            |i, j, both| {
                let (prev, node) = (order[i], order[j]);
                both.iter()
                    .map(|&p| {
                        model
                            .duration_after(p, prev, node)
                            .unwrap_or_else(|| model.min_duration(node))
                    })
                    .min()
                    .unwrap_or(0)
            },
        );
        self.suggested = chains.first_platform().map(|p| (j, p));
        self.chains = Some(chains);
        out
    }

    /// When platform `p` is free before node `j`: the earliest end of its exclusive task
    /// before `j` (0 if none).
    fn free_before(&self, p: usize, j: usize) -> i64 {
        self.previous(p, j)
            .map(|q| self.stn.earliest(self.end[q]))
            .unwrap_or(0)
    }

    /// The exclusive predecessor of node `j` on platform `p` among decisions `< j`.
    fn previous(&self, p: usize, j: usize) -> Option<usize> {
        if j == self.decisions.len() {
            return self.tasks[p].last().copied();
        }
        (0..j).rev().find(|&d| {
            self.decisions[d].platform == p
                && self.order[d].is_leaf()
                && self.model.exclusive(self.order[d])
        })
    }

    /// Records a decision for the next node, and its platform's task list.
    fn push_decision(&mut self, d: Decision) {
        let j = self.decisions.len();
        if self.order[j].is_leaf() && self.model.exclusive(self.order[j]) {
            self.tasks[d.platform].push(j);
            self.task_nodes[d.platform].push(self.order[j]);
        }
        self.decisions.push(d);
    }

    /// Takes back the latest decision.
    fn pop_decision(&mut self) -> Option<Decision> {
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
    fn support_for(&self, p: usize, j: usize) -> (usize, usize) {
        // A leaf's duration depends on the platform's history, exclusive or not.
        let from = if self.order[j].is_leaf() {
            self.previous(p, j).unwrap_or(0)
        } else {
            j
        };
        (from, j)
    }

    /// The constraints allocating leaf `j` to `p` adds, as (from, to, gap).
    fn edges_for(&self, p: usize, j: usize) -> Vec<(Point, Point, i64)> {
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
        out
    }

    fn try_add(&mut self, p: usize, j: usize) -> Result<Decision, BTreeSet<usize>> {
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
    fn try_add_with(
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
                Err(Conflict { cycle, .. }) => {
                    let mut why: BTreeSet<usize> = (support.0..=support.1).collect();
                    for e in cycle {
                        if let Some(&(a, b)) = self.edge_support.get(&e) {
                            why.extend(a..=b);
                        }
                    }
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

    /// Section 4.5.1's backjump point for failed node `f` (every candidate was tried): the
    /// decision to revise, or `None` if no allocation exists.
    ///
    /// A disconnected allocation keeps its node in the network with its least duration, and
    /// the failed node is tested with the least duration any history could give it (its
    /// platform's connected history, or that with any disconnected task last), so a test
    /// that fails proves that no re-allocation of the disconnected nodes helps: jumping over
    /// them keeps the search complete.
    fn backjump_point(&mut self, f: usize) -> Option<usize> {
        // If the node fits as things stand, its candidates failed because of the nodes
        // after it, which backtracked to it: go back chronologically.
        if self.fits(f, &[]) {
            return f.checked_sub(1);
        }
        // Search Upwards: the units of allocation left of the failure point, level by level.
        let mut units: Vec<usize> = Vec::new();
        let mut c = f;
        let fits_at = loop {
            let a = self.parent[c]?;
            let left: Vec<usize> = self.children_of(a).into_iter().filter(|&b| b < c).collect();
            if left.is_empty() {
                // Nothing more to disconnect at this level.
                c = a;
                if self.parent[c].is_none() {
                    break false;
                }
                continue;
            }
            units.extend(left.iter().rev());
            let disconnected: Vec<usize> = units.iter().flat_map(|&b| b..self.end_of[b]).collect();
            if self.fits(f, &disconnected) {
                break true;
            }
            c = a;
            if self.parent[c].is_none() {
                break false;
            }
        };
        if !fits_at {
            return None;
        }
        // Search Downwards: disconnect the units one at a time, latest allocated first; the
        // one whose removal lets the failed node fit holds the backjump point.
        let mut kept: Vec<usize> = Vec::new();
        let mut queue = units;
        loop {
            let mut found = None;
            for (i, &b) in queue.iter().enumerate() {
                kept.extend(b..self.end_of[b]);
                if self.fits(f, &kept) {
                    found = Some(i);
                    break;
                }
            }
            let i = found?;
            let b = queue[i];
            if self.order[b].is_leaf() {
                return Some(b);
            }
            // Reconnect the branch and look inside it, latest child first.
            kept.retain(|&d| d < b || d >= self.end_of[b]);
            let mut inner: Vec<usize> = self.children_of(b);
            inner.reverse();
            if inner.is_empty() {
                return Some(b);
            }
            queue = inner;
        }
    }

    fn children_of(&self, a: usize) -> Vec<usize> {
        (a + 1..self.end_of[a])
            .filter(|&k| self.parent[k] == Some(a))
            .collect()
    }

    /// Does the failed node `f` fit on some candidate with the allocations of
    /// `disconnected` (decision indices) taken out of the network?
    fn fits(&mut self, f: usize, disconnected: &[usize]) -> bool {
        let gone: BTreeSet<usize> = disconnected.iter().copied().filter(|&d| d < f).collect();
        // Take the constraints of the disconnected decisions out.
        for &d in &gone {
            let edges = std::mem::take(&mut self.decisions[d].edges);
            for id in edges.into_iter().rev() {
                self.stn.remove(id);
                self.edge_support.remove(&id);
            }
        }
        let node = self.order[f];
        let mut fits = false;
        for p in 0..self.model.platforms() {
            if !self.admissible(p, f) {
                continue;
            }
            let connected: Vec<usize> = (0..f)
                .filter(|&d| {
                    !gone.contains(&d)
                        && self.decisions[d].platform == p
                        && self.order[d].is_leaf()
                        && self.model.exclusive(self.order[d])
                })
                .collect();
            let history: Vec<&Node> = connected.iter().map(|&d| self.order[d]).collect();
            let mut edges = Vec::new();
            if node.is_leaf() {
                let mut d = self.model.duration(p, &history, node);
                for &x in &gone {
                    let xn = self.order[x];
                    if xn.is_leaf() && self.model.exclusive(xn) && self.model.capable(p, xn) {
                        let mut h = history.clone();
                        h.push(xn);
                        d = d.min(self.model.duration(p, &h, node));
                    }
                }
                edges.push((self.start[f], self.end[f], d));
                if self.model.exclusive(node) {
                    if let Some(&q) = connected.last() {
                        edges.push((self.end[q], self.start[f], 0));
                    }
                }
            }
            let mut ids = Vec::new();
            let mut ok = true;
            for (a, b, g) in edges {
                self.counters.checks += 1;
                match self.stn.add(a, b, g) {
                    Ok(id) => ids.push(id),
                    Err(_) => {
                        ok = false;
                        break;
                    }
                }
            }
            for id in ids.into_iter().rev() {
                self.stn.remove(id);
            }
            if ok {
                fits = true;
                break;
            }
        }
        // Reconnect, in allocation order.
        for &d in &gone {
            let triples = self.decisions[d].triples.clone();
            let support = self.decisions[d].support;
            let mut ids = Vec::new();
            for (a, b, g) in triples {
                match self.stn.add(a, b, g) {
                    Ok(id) => {
                        self.edge_support.insert(id, support);
                        ids.push(id);
                    }
                    Err(c) => {
                        // The same constraints were consistent before: this is a bug.
                        tracing::error!("reconnecting a disconnected allocation failed: {c}");
                    }
                }
            }
            self.decisions[d].edges = ids;
        }
        let names: Vec<String> = gone.iter().map(|&d| self.order[d].name.clone()).collect();
        self.log(|s| Event::Test {
            failed: s.order[f].name.clone(),
            disconnected: names,
            fits,
        });
        fits
    }

    /// Greedily allocates up to `horizon` leaves after `j` (earliest finish), reads the
    /// TST's earliest end, and undoes them.
    fn rollout(&mut self, j: usize, horizon: usize) -> i64 {
        let marginal = self.settings.strategy == AuctionStrategy::LookaheadMarginal;
        let mut pushed = 0;
        let mut leaves = 0;
        let mut k = j + 1;
        while k < self.order.len() && leaves < horizon {
            let node = self.order[k];
            let cands: Vec<usize> = (0..self.model.platforms())
                .filter(|&p| self.admissible(p, k))
                .collect();
            let best = if node.is_leaf() {
                cands.iter().copied().min_by_key(|&p| {
                    let edges = self.edges_for(p, k);
                    let prev_end = self.free_before(p, k);
                    let d = edges.first().map(|e| e.2).unwrap_or(0);
                    let end = self.stn.earliest(self.start[k]).max(prev_end) + d;
                    if marginal {
                        (end - prev_end, p)
                    } else {
                        (end, p)
                    }
                })
            } else {
                cands.first().copied()
            };
            let Some(best) = best else { break };
            match self.try_add(best, k) {
                Ok(d) => {
                    self.push_decision(d);
                    pushed += 1;
                }
                Err(_) => break,
            }
            if node.is_leaf() {
                leaves += 1;
            }
            k += 1;
        }
        let mk = self.stn.earliest(self.root_end);
        for _ in 0..pushed {
            self.drop_last();
        }
        mk
    }

    /// Removes the latest decision without counting it as an undo of the search.
    fn drop_last(&mut self) {
        if let Some(d) = self.pop_decision() {
            for id in d.edges.into_iter().rev() {
                self.stn.remove(id);
                self.edge_support.remove(&id);
            }
        }
    }

    fn undo(&mut self) {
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

    fn bid(&mut self, p: usize, j: usize) -> (i64, i64) {
        let node = self.order[j];
        let edges = self.edges_for(p, j);
        let est = |s: &Self| s.stn.earliest(s.start[j]);
        let task_end = || -> i64 {
            let prev_end = self.free_before(p, j);
            let d = edges.first().map(|e| e.2).unwrap_or(0);
            est(self).max(prev_end) + d
        };
        match self.settings.strategy {
            AuctionStrategy::MarginalCost => {
                let prev_end = self.free_before(p, j);
                (task_end() - prev_end, p as i64)
            }
            AuctionStrategy::EarliestFinish => (task_end(), p as i64),
            AuctionStrategy::Lookahead | AuctionStrategy::LookaheadMarginal => {
                let own = task_end();
                if !node.is_leaf() {
                    return (0, p as i64);
                }
                match self.try_add(p, j) {
                    Err(_) => (i64::MAX / 2, own),
                    Ok(d) => {
                        self.push_decision(d);
                        let mk = self.rollout(j, self.settings.lookahead);
                        self.drop_last();
                        (mk, own)
                    }
                }
            }
            AuctionStrategy::Makespan => {
                let own = task_end();
                if !node.is_leaf() {
                    return (0, p as i64);
                }
                let mut ids = Vec::new();
                let mut ok = true;
                for (a, b, g) in edges {
                    match self.stn.add(a, b, g) {
                        Ok(id) => ids.push(id),
                        Err(_) => {
                            ok = false;
                            break;
                        }
                    }
                }
                let mk = if ok {
                    self.stn.earliest(self.root_end)
                } else {
                    i64::MAX / 2
                };
                for id in ids.into_iter().rev() {
                    self.stn.remove(id);
                }
                (mk, own)
            }
        }
    }

    /// Advances the search until it needs an auction or is done. A delegation agent calls
    /// this, runs the auction among the candidates it names (real ACL conversations), and
    /// hands the result to [`Search::supply_bids`]; [`Search::run`] does the same with the
    /// bids of [`Settings::strategy`] computed here.
    pub fn step(&mut self) -> Step {
        loop {
            if let Some(o) = &self.finished {
                return Step::Done(o.clone());
            }
            if let Some(c) = &self.awaiting {
                let node = self.stack.last().map(|f| f.j).unwrap_or(0);
                return Step::NeedAuction {
                    node,
                    candidates: c.clone(),
                };
            }
            if let Some((node, platform, activation)) = &self.awaiting_subtree {
                return Step::NeedSubtree {
                    node: *node,
                    platform: *platform,
                    activation: activation.clone(),
                };
            }
            let Some(top) = self.stack.len().checked_sub(1) else {
                self.finished = Some(Outcome::Infeasible);
                continue;
            };
            let j = self.stack[top].j;
            if let Some(why) = self.pending.take() {
                // The subtree below the top frame's latest decision failed.
                while self.decisions.len() > j {
                    self.undo();
                }
                if let Some(q) = self.stack[top].remote.take() {
                    let inside = why.range(j + 1..self.end_of[j]).next().is_some();
                    if inside && !self.stopped {
                        // The failure depends on the delegated subtree: activate its
                        // allocator for its next allocation.
                        if let Ok(d) = self.try_add(q, j) {
                            self.push_decision(d);
                            self.counters.activations += 1;
                            self.awaiting_subtree = Some((j, q, Some(why)));
                            continue;
                        }
                    }
                    self.released.push((j, q));
                }
                let jump =
                    self.settings.backtracking != Backtracking::Chronological && !why.contains(&j);
                if self.stopped || jump {
                    if !self.stopped {
                        self.counters.backjumps += 1;
                    }
                    self.stack.pop();
                    self.fail_up(why);
                    continue;
                }
                let mut why = why;
                why.remove(&j);
                // A linear merge, not one insertion per element.
                self.stack[top].conflict.append(&mut why);
            }
            if self.stack[top].candidates.is_none() {
                if j == self.ceiling {
                    self.succeed();
                    continue;
                }
                if Instant::now() > self.deadline {
                    self.stopped = true;
                    self.stack.pop();
                    self.fail_up(BTreeSet::new());
                    continue;
                }
                self.suggested = None;
                if let Some(b) = self.settings.bound {
                    if self.energy_bound(j) > b
                        || (j == self.decisions.len() && self.chains_exceed(j))
                    {
                        self.counters.energy_cuts += 1;
                        self.stack.pop();
                        // It depends on every earlier decision.
                        self.fail_up((0..j).collect());
                        continue;
                    }
                }
                if self.settings.bound.is_some() && self.frame_state(top, j) {
                    self.counters.dominance_cuts += 1;
                    self.stack.pop();
                    self.fail_up((0..j).collect());
                    continue;
                }
                let candidates: Vec<usize> = (0..self.model.platforms())
                    .filter(|&p| self.admissible(p, j))
                    .collect();
                self.counters.auctions += 1;
                self.awaiting = Some(candidates.clone());
                return Step::NeedAuction {
                    node: j,
                    candidates,
                };
            }
            // Try the top frame's next candidate.
            let mut descended = false;
            while let Some(p) = self.stack[top]
                .candidates
                .as_ref()
                .and_then(|c| c.get(self.stack[top].next).copied())
            {
                if let Some(limit) = self.settings.discrepancies {
                    // Frames below that took other than their first candidate.
                    let used = self.stack[..top].iter().filter(|f| f.next > 1).count() as u32;
                    if self.stack[top].next > 0 && used + 1 > limit {
                        self.limited = true;
                        break;
                    }
                }
                self.stack[top].next += 1;
                self.counters.tries += 1;
                match self.try_add(p, j) {
                    Err(why) => {
                        self.log(|s| {
                            let (node, platform) = s.names(j, p);
                            Event::Rejected { node, platform }
                        });
                        let mut why = why;
                        self.stack[top].conflict.append(&mut why)
                    }
                    Ok(d) => {
                        self.log(|s| {
                            let (node, platform) = s.names(j, p);
                            Event::Allocated { node, platform }
                        });
                        self.push_decision(d);
                        if self.delegating && !self.order[j].is_leaf() && self.me != Some(p) {
                            // The platform is in charge of the subtree: delegate it.
                            self.counters.subtree_delegations += 1;
                            self.awaiting_subtree = Some((j, p, None));
                        } else {
                            self.stack.push(Frame::new(j + 1));
                        }
                        descended = true;
                        break;
                    }
                }
            }
            if descended {
                continue;
            }
            let mut frame = self.stack.pop();
            if !self.stopped && self.settings.discrepancies.is_none() {
                if let Some(f) = frame.as_mut().filter(|f| f.every_candidate) {
                    if let Some(state) = f.state.take() {
                        self.remember_failure(j, state);
                    }
                }
            }
            let why: BTreeSet<usize> = match self.settings.backtracking {
                // Without conflict sets every earlier decision is suspect.
                Backtracking::Chronological => (0..j).collect(),
                Backtracking::Backjumping => frame.map(|f| f.conflict).unwrap_or_default(),
                Backtracking::SearchUpDown => self.backjump_point(j).into_iter().collect(),
            };
            self.log(|s| Event::Backtrack {
                failed: s.order[j].name.clone(),
                to: why.iter().max().map(|&k| s.order[k].name.clone()),
            });
            self.fail_up(why);
        }
    }

    /// The auction's result for the node [`Step::NeedAuction`] named: the candidates to try,
    /// best first. Candidates the search did not offer are ignored; offered ones left out
    /// (a refused bid) are not tried, so the search is complete over the bidders.
    pub fn supply_bids(&mut self, ordered: Vec<usize>) {
        let Some(offered) = self.awaiting.take() else {
            return;
        };
        let mut seen = BTreeSet::new();
        let mut ordered: Vec<usize> = ordered
            .into_iter()
            .filter(|p| offered.contains(p) && seen.insert(*p))
            .collect();
        // With a bound, the platform whose chain the node heads in the chain bound's
        // least-work assignment goes first (a team-wide view no single bid has); the rest
        // keep their bid order.
        let top = self.stack.last().map(|f| f.j);
        if let Some((j, p)) = self.suggested.take() {
            if Some(j) == top && self.settings.steer {
                if let Some(i) = ordered.iter().position(|&q| q == p) {
                    ordered[..=i].rotate_right(1);
                }
            }
        }
        let every = ordered.len() == offered.len();
        if let Some(f) = self.stack.last_mut() {
            f.every_candidate = every;
        }
        if !every && self.symmetric {
            // A refusal tells interchangeable platforms apart: what failed up to a swap may
            // not fail now. Compare states platform by platform from here on.
            self.symmetric = false;
            self.failed.clear();
            self.failed_size = 0;
            for f in &mut self.stack {
                f.state = None;
            }
        }
        if self.events.is_some() {
            if let Some(j) = self.stack.last().map(|f| f.j) {
                let order = ordered
                    .iter()
                    .map(|&p| self.model.name(p).to_string())
                    .collect();
                let node = self.order[j].name.clone();
                self.log(|_| Event::Auction { node, order });
            }
        }
        if let Some(f) = self.stack.last_mut() {
            f.candidates = Some(ordered);
        }
    }

    /// [`Search::supply_bids`] with the durations the bidders stated: `(platform, duration)`
    /// best first. A stated duration replaces the search's own model of that platform for
    /// this node (the bidder's resource model is the authority on its platform).
    pub fn supply_auction(&mut self, ordered: Vec<(usize, Option<i64>)>) {
        let durations: HashMap<usize, i64> = ordered
            .iter()
            .filter_map(|&(p, d)| d.map(|d| (p, d)))
            .collect();
        self.supply_bids(ordered.into_iter().map(|(p, _)| p).collect());
        if let Some(f) = self.stack.last_mut() {
            f.durations = durations;
        }
    }

    /// After [`Step::Done`] with an allocation: search on for the next consistent allocation
    /// (the one found is treated as rejected), which is how a delegator that does not
    /// approve an allocation, or whose delegation of it failed, asks for another. Calling it
    /// in any other state does nothing.
    pub fn next(&mut self) {
        // Every decision is suspect: resume chronologically at the last node.
        self.resume((0..self.ceiling).collect());
    }

    /// After [`Step::Done`] with an allocation: search on for the next allocation as if
    /// the decisions in `conflict` (node indices) together could not stand, which is what
    /// an activation message says ([`Step::NeedSubtree`]): the search backtracks to the
    /// latest of them inside its part of the TST (chronologically, if so set), or fails
    /// at once, with [`Search::conflict`], if none is. Calling it in any other state does
    /// nothing.
    pub fn resume(&mut self, conflict: BTreeSet<usize>) {
        if !matches!(self.finished, Some(Outcome::Allocated { .. })) {
            return;
        }
        self.finished = None;
        let n = self.ceiling;
        if self.stack.last().is_some_and(|f| f.j == n) {
            self.stack.pop();
        }
        self.fail_up(conflict);
    }

    /// Delegate composite nodes allocated to a platform other than `me` (the platform
    /// running this search; `None`: an operator, which delegates every one) with their
    /// subtrees: the search then asks for them with [`Step::NeedSubtree`] instead of
    /// descending into them itself. This is how AllocateTST is distributed: "a platform is
    /// in charge of all nodes below a node it has been allocated" (section 4.5.1).
    pub fn in_charge(&mut self, me: Option<usize>) {
        self.delegating = true;
        self.me = me;
    }

    /// The search of the subtree of node `root` by the platform in charge of it: every node
    /// up to and including `root` is allocated as `given` says (platform, and the duration
    /// its bidder stated for a leaf), the nodes after the subtree stay at their least
    /// durations, and the search allocates the subtree's nodes only; its allocation lists
    /// the nodes up to the subtree's last. A failure names the given decisions it depends
    /// on ([`Search::conflict`]).
    pub fn within(
        model: &'a M,
        tst: &'a Node,
        settings: Settings,
        given: &[Given],
        root: usize,
    ) -> Result<Self, SearchError> {
        let mut s = Search::new(model, tst, settings)?;
        if root >= s.order.len() || given.len() != root + 1 {
            return Err(SearchError::Structure(format!(
                "a subtree search needs the allocation of every node up to its root: {} given for root {root} of {}",
                given.len(),
                s.order.len()
            )));
        }
        s.stack.clear();
        for (k, &(p, d)) in given.iter().enumerate() {
            if p >= model.platforms() {
                return Err(SearchError::Structure(format!(
                    "node {}: no platform {p}",
                    s.order[k].name
                )));
            }
            match s.try_add_with(p, k, d) {
                Ok(dec) => s.push_decision(dec),
                Err(_) => {
                    return Err(SearchError::Structure(format!(
                        "the allocation given up to {} is inconsistent",
                        s.order[k].name
                    )))
                }
            }
        }
        s.floor = root + 1;
        s.ceiling = s.end_of[root];
        s.stack.push(Frame::new(root + 1));
        Ok(s)
    }

    /// The allocation of nodes `0..=j` as [`Search::within`] takes it: per node its platform
    /// and, for a leaf, the duration its constraints hold.
    pub fn given(&self, j: usize) -> Vec<Given> {
        self.decisions
            .iter()
            .take(j + 1)
            .enumerate()
            .map(|(k, d)| {
                let dur = self.order[k]
                    .is_leaf()
                    .then(|| d.triples.first().map(|t| t.2))
                    .flatten();
                (d.platform, dur)
            })
            .collect()
    }

    /// The answer to [`Step::NeedSubtree`]: the subtree's allocation (per node after the
    /// subtree's root, in depth-first order, its platform and a leaf's duration), or the
    /// failure's conflict (the decisions it depends on, none inside the subtree; `None`: the
    /// allocator stopped, out of time, and so does this search). A proposal that does not
    /// fit this search's network counts as a failure that depends on every earlier
    /// decision.
    pub fn supply_subtree(&mut self, answer: SubtreeAnswer) {
        let Some((j, q, _)) = self.awaiting_subtree.take() else {
            return;
        };
        let Some(top) = self
            .stack
            .len()
            .checked_sub(1)
            .filter(|&t| self.stack[t].j == j)
        else {
            return;
        };
        let end = self.end_of[j];
        let why = match answer {
            Ok(entries) if entries.len() == end - j - 1 => {
                let mut failed = None;
                for (k, (p, d)) in (j + 1..end).zip(entries) {
                    let fit = p < self.model.platforms() && self.admissible(p, k);
                    match fit.then(|| self.try_add_with(p, k, d)) {
                        Some(Ok(dec)) => self.push_decision(dec),
                        _ => {
                            failed = Some((0..j).collect());
                            break;
                        }
                    }
                }
                match failed {
                    None => {
                        self.stack[top].remote = Some(q);
                        self.stack.push(Frame::new(end));
                        return;
                    }
                    Some(why) => why,
                }
            }
            Ok(_) => (0..j).collect(),
            Err(Some(why)) => why,
            Err(None) => {
                // The allocator ran out of time (or cannot say why): so does this search.
                self.stopped = true;
                (0..j).collect()
            }
        };
        while self.decisions.len() > j {
            self.undo();
        }
        self.released.push((j, q));
        self.stack[top]
            .conflict
            .extend(why.into_iter().filter(|&d| d < j));
    }

    /// Delegated subtrees (node, platform) this search no longer uses since the last call:
    /// their allocators can forget them.
    pub fn take_released(&mut self) -> Vec<(usize, usize)> {
        std::mem::take(&mut self.released)
    }

    /// Why the search failed: the decisions before its part of the TST that the failure
    /// depends on (after [`Step::Done`] with no allocation).
    pub fn conflict(&self) -> Option<&BTreeSet<usize>> {
        self.conflict_out.as_ref()
    }

    /// One past the last node of node `j`'s subtree (subtrees are contiguous in depth-first
    /// order).
    pub fn end_of(&self, j: usize) -> usize {
        self.end_of[j]
    }

    /// What a bidder needs to know to bid for node `j` on platform `p` in the allocation so
    /// far: when the node can start at the earliest, when `p` is free (the end of its last
    /// exclusive task here), and those tasks' names in order (the platform's tentative
    /// history, which sets its state).
    pub fn bid_context(&self, p: usize, j: usize) -> BidContext {
        let free = self.free_before(p, j);
        BidContext {
            earliest: self.stn.earliest(self.start[j]),
            free,
            history: self.task_nodes[p].iter().map(|n| n.name.clone()).collect(),
        }
    }

    /// The search's own auction: `candidates` ordered by [`Settings::strategy`].
    pub fn own_bids(&mut self, node: usize, candidates: &[usize]) -> Vec<usize> {
        let mut bids: Vec<((i64, i64), usize)> =
            candidates.iter().map(|&p| (self.bid(p, node), p)).collect();
        bids.sort();
        bids.into_iter().map(|(_, p)| p).collect()
    }

    fn fail_up(&mut self, why: BTreeSet<usize>) {
        if self.stack.is_empty() {
            let floor = self.floor;
            self.conflict_out = Some(why.into_iter().filter(|&d| d < floor).collect());
            self.finished = Some(if self.stopped || self.limited {
                Outcome::Stopped
            } else {
                Outcome::Infeasible
            });
        } else {
            self.pending = Some(why);
        }
    }

    fn succeed(&mut self) {
        // The stack stays: [`Search::next`] resumes from it.
        let nodes = self
            .order
            .iter()
            .take(self.decisions.len())
            .enumerate()
            .map(|(i, n)| Allocated {
                node: n.name.clone(),
                platform: self.decisions[i].platform,
                start: self.stn.earliest(self.start[i]),
                end: self.stn.earliest(self.end[i]),
            })
            .collect();
        self.finished = Some(Outcome::Allocated {
            nodes,
            makespan: self.stn.earliest(self.root_end),
        });
    }

    /// Runs the search to the end with its own auctions. With [`Search::in_charge`], each
    /// subtree it delegates is allocated by a search of the platform in charge of it (its
    /// own [`Search::within`], itself in charge for that platform), which activation
    /// messages resume: the distributed algorithm in one thread, as the delegation agents
    /// run it over ACL ([`Search::total_counters`] adds their work).
    pub fn run(&mut self) -> Outcome {
        loop {
            for (j, _) in self.take_released() {
                if let Some(c) = self.children.remove(&j) {
                    self.released_work.add(&c.total_counters());
                }
            }
            match self.step() {
                Step::NeedAuction { node, candidates } => {
                    let ordered = self.own_bids(node, &candidates);
                    self.supply_bids(ordered);
                }
                Step::NeedSubtree {
                    node,
                    platform,
                    activation,
                } => {
                    let answer = self.run_subtree(node, platform, activation);
                    self.supply_subtree(answer);
                }
                Step::Done(o) => return o,
            }
        }
    }

    /// This search's work and that of the subtree searches [`Search::run`] ran for it.
    pub fn total_counters(&self) -> Counters {
        let mut c = self.counters;
        c.add(&self.released_work);
        for child in self.children.values() {
            c.add(&child.total_counters());
        }
        c
    }

    /// [`Search::run`]'s delegation: the search of platform `q`, in charge of node `j`'s
    /// subtree, started or activated, run to its answer.
    fn run_subtree(
        &mut self,
        j: usize,
        q: usize,
        activation: Option<BTreeSet<usize>>,
    ) -> SubtreeAnswer {
        let end = self.end_of[j];
        let mut child = match (activation, self.children.remove(&j)) {
            (Some(why), Some(mut c)) => {
                c.resume(why);
                c
            }
            // Nothing to resume: say nothing rather than something unsound.
            (Some(_), None) => return Err(None),
            (None, stale) => {
                if let Some(c) = stale {
                    self.released_work.add(&c.total_counters());
                }
                let mut settings = self.settings;
                settings.time_limit = self.deadline.saturating_duration_since(Instant::now());
                let given = self.given(j);
                let mut c = Search::within(self.model, self.order[0], settings, &given, j)
                    .map_err(|_| Some((0..j).collect::<BTreeSet<usize>>()))?;
                c.in_charge(Some(q));
                c
            }
        };
        let answer = match child.run() {
            Outcome::Allocated { .. } => Ok(child.given(end - 1).split_off(j + 1)),
            Outcome::Infeasible => Err(Some(child.conflict().cloned().unwrap_or_default())),
            Outcome::Stopped => Err(None),
        };
        self.children.insert(j, child);
        answer
    }

    /// The nodes in search (depth-first) order.
    pub fn order(&self) -> &[&'a Node] {
        &self.order
    }

    /// The temporal network as it stands: every point (the origin is point 0) with the node
    /// it belongs to, and every constraint as an edge `t[to] >= t[from] + gap`. After an
    /// allocation it is the allocation's whole constraint network (structure, the TST's own
    /// constraints, the bound, resource and booking constraints, and the lower bounds).
    pub fn network(&self) -> Network {
        let mut node_of = vec![None; self.stn.len()];
        for j in 0..self.order.len() {
            node_of[self.start[j].0 as usize] = Some(j);
            node_of[self.end[j].0 as usize] = Some(j);
        }
        Network {
            node_of,
            edges: self.stn.edges().map(|(_, e)| e).collect(),
            schedule: self.stn.schedule().to_vec(),
        }
    }

    /// A lower bound of any allocation's makespan: the root's earliest end with every leaf
    /// at its least duration (and the bound, if any, left out of account), or the energy
    /// bound if higher.
    pub fn lower_bound(&self) -> i64 {
        self.stn.earliest(self.root_end).max(self.energy_bound(0))
    }

    /// Per node (in [`Search::order`]), the platform allocated so far.
    pub fn allocated(&self) -> Vec<Option<usize>> {
        (0..self.order.len())
            .map(|j| self.decisions.get(j).map(|d| d.platform))
            .collect()
    }

    /// Per node, its parent's index (`None` for the root).
    pub fn parents(&self) -> Vec<Option<usize>> {
        self.parent.clone()
    }

    /// The platforms nodes are fixed to (see [`Search::fix`]; empty: none).
    pub fn fixed(&self) -> &[Option<usize>] {
        &self.fixed
    }

    /// Restricts node `j` to platform `fixed[j]` where that is `Some` (before the search
    /// starts): a neighbourhood of an allocation, as [`Windows`] searches it.
    /// Fixed platforms tell alike platforms apart, so states are then compared platform by
    /// platform.
    pub fn fix(&mut self, fixed: Vec<Option<usize>>) {
        self.fixed = fixed;
        // Built anew on first use, with these platforms allowed.
        self.chains = None;
        self.symmetric = false;
        self.failed.clear();
        self.failed_size = 0;
        for f in &mut self.stack {
            f.state = None;
        }
    }

    /// How long the search may still run before its time limit stops it.
    pub fn time_left(&self) -> Duration {
        self.deadline.saturating_duration_since(Instant::now())
    }

    /// The settings the search runs with.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// The outcome, once the search is over (until [`Search::next`] resumes it).
    pub fn outcome(&self) -> Option<&Outcome> {
        self.finished.as_ref()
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

/// The result of a tightest-allocation search.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Tightest {
    pub best: Outcome,
    /// The search below the best makespan was exhaustive.
    pub proven: bool,
    pub counters: Counters,
}

/// Finds the tightest allocation by tightening the bound below each allocation found, until
/// a search proves none is tighter (or the time limit runs out). See [`TighteningPlan`].
pub fn tightest<M: PlatformModel>(
    model: &M,
    tst: &Node,
    settings: Settings,
) -> Result<Tightest, SearchError> {
    tightest_from(model, tst, settings, None)
}

/// The schedule of bounds a tightest search tries.
///
/// A bounded search is heavy-tailed: just below a loose allocation the bound prunes little
/// and a depth-first search can spend minutes in one bad subtree, while a much tighter
/// bound prunes hard and finds an allocation in a fraction of a second (C4-P4: nothing at
/// 287 in 10 s, 267 at bound 268 in 0.5 s). So the plan probes well below the best
/// allocation, each probe in a short time slice with the lookahead auction (good at
/// finding): an allocation lowers the best, a complete failure raises the floor of what is
/// proven impossible, a timeout moves the next probe closer to the best. Once the probes
/// reach one below the best, complete searches with all the time left and the cheap
/// earliest-finish auction split what is left between the floor and the best a quarter of
/// the way up from the floor ([`next_bound`]): with the chain bound, a search at or below
/// the tightest finds or refutes fast (C4-P4: 225 refuted in 10-14 s, 226 met in 10-12 s),
/// while one above it and below a loose best wanders (227: not in 60 s). The result is
/// proven when the floor reaches one below the best.
#[derive(Debug, Clone, Copy)]
pub struct TighteningPlan {
    /// Strategy of the probes.
    pub probe: AuctionStrategy,
    /// Strategy of the final, unsliced searches between the floor and the best.
    pub proof: AuctionStrategy,
    /// A probe's time slice.
    pub slice: Duration,
    /// Before the first probe, search neighbourhoods of the best allocation ([`Windows`])
    /// for at most this long: a far tighter start for the probes on large TSTs (C4-P4:
    /// from 325 to 233 in a second).
    pub windows: Duration,
}

impl Default for TighteningPlan {
    fn default() -> Self {
        TighteningPlan {
            probe: AuctionStrategy::Lookahead,
            proof: AuctionStrategy::EarliestFinish,
            slice: Duration::from_millis(250),
            windows: Duration::from_secs(1),
        }
    }
}

/// The tightening plan's next bound below the best makespan `hi`, and whether it is searched
/// completely (`true`) rather than probed: `step` below the best, above the `floor` (every
/// bound up to it is refuted) and the highest bound a probe got `stuck` at. Once that is one
/// below the best, complete searches split what is left between the floor and the best, a
/// quarter of the way up: at and below the tightest the chain bound cuts hard, so a complete
/// search there finds or refutes fast, while one above the tightest and below a loose best
/// wanders (C4-P4: bound 226 is met in 12 s, 227 not in 60). Halfway, as first written,
/// landed on such a bound in one run of three.
pub fn next_bound(hi: i64, floor: i64, stuck: i64, step: i64) -> (i64, bool) {
    let bound = (hi - step)
        .max(floor.saturating_add(1))
        .max(stuck.saturating_add(1))
        .min(hi - 1);
    if bound != hi - 1 {
        return (bound, false);
    }
    // A quarter of the way up from the floor, not half: a search above the tightest (and
    // below a looser best) is the one that wanders, so lean towards refutations, which are
    // fast well below the tightest.
    let f = floor.max(0);
    let mid = (f + (hi - f) / 4).max(floor.saturating_add(1)).min(hi - 1);
    (mid, true)
}

/// [`tightest`], starting from a known allocation (say, the [`portfolio`]'s) instead of a
/// first search of its own.
pub fn tightest_from<M: PlatformModel>(
    model: &M,
    tst: &Node,
    settings: Settings,
    initial: Option<(Outcome, Counters)>,
) -> Result<Tightest, SearchError> {
    tightest_with(model, tst, settings, initial, TighteningPlan::default())
}

/// [`tightest_from`] with an explicit plan.
pub fn tightest_with<M: PlatformModel>(
    model: &M,
    tst: &Node,
    settings: Settings,
    initial: Option<(Outcome, Counters)>,
    plan: TighteningPlan,
) -> Result<Tightest, SearchError> {
    let started = Instant::now();
    let mut counters = Counters::default();
    let mut best = match initial {
        Some((o, c)) => {
            counters.add(&c);
            o
        }
        None => {
            let mut s = Search::new(model, tst, settings)?;
            let o = s.run();
            counters.add(&s.counters);
            o
        }
    };
    if !plan.windows.is_zero() && matches!(best, Outcome::Allocated { .. }) {
        best = improve_by_windows(
            model,
            tst,
            settings,
            best,
            plan.windows.min(settings.time_limit / 4),
            Windows::default(),
            &mut counters,
        )?;
    }
    let mut proven = matches!(best, Outcome::Infeasible);
    // Every bound up to `floor` is proven to admit no allocation.
    let mut floor = match Search::new(
        model,
        tst,
        Settings {
            bound: None,
            ..settings
        },
    ) {
        Ok(s) => s.lower_bound() - 1,
        Err(_) => i64::MIN,
    };
    // The highest bound a probe timed out at: later probes stay above it (hard ground).
    let mut stuck = i64::MIN;
    let mut step: i64 = 0;
    while let Outcome::Allocated { makespan: hi, .. } = best {
        let left = settings.time_limit.saturating_sub(started.elapsed());
        if left.is_zero() {
            break;
        }
        if floor >= hi - 1 {
            proven = true;
            break;
        }
        if step == 0 {
            step = (hi / 16).max(1);
        }
        let (bound, last) = next_bound(hi, floor, stuck, step);
        let tighter = Settings {
            bound: Some(bound),
            time_limit: if last { left } else { plan.slice.min(left) },
            strategy: if last { plan.proof } else { plan.probe },
            ..settings
        };
        let next = if last {
            match Search::new(model, tst, tighter) {
                Ok(mut s) => {
                    let o = s.run();
                    counters.add(&s.counters);
                    o
                }
                Err(SearchError::Structure(_)) => Outcome::Infeasible,
                Err(e) => return Err(e),
            }
        } else {
            probe(model, tst, tighter, &mut counters)?
        };
        tracing::debug!(bound, last, ?next, "tightening");
        match next {
            Outcome::Allocated { .. } => best = next,
            Outcome::Infeasible => {
                floor = bound;
                // The optimum is in (bound, hi]: halve the distance.
                step = ((hi - 1 - floor) / 2).max(1);
            }
            Outcome::Stopped if last => break,
            Outcome::Stopped => {
                stuck = stuck.max(bound);
                step = (step / 2).max(1);
            }
        }
    }
    Ok(Tightest {
        best,
        proven,
        counters,
    })
}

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
}

impl Default for Windows {
    fn default() -> Self {
        Windows {
            width: 8,
            slice: Duration::from_millis(50),
            strategy: AuctionStrategy::Lookahead,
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
    while let Outcome::Allocated { nodes, makespan } = &best {
        let left = budget.saturating_sub(started.elapsed());
        if left.is_zero() {
            break;
        }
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
        let o = s.run();
        counters.add(&s.total_counters());
        walk.found(&o);
        if matches!(o, Outcome::Allocated { .. }) {
            best = o;
        }
    }
    Ok(best)
}

/// A probe below the best allocation: limited discrepancy search (the auction's order
/// followed at every node but 0, then 1, 2, ... of them) within the settings' time limit,
/// then, if time is left, the complete search. `Infeasible` only from a complete search.
fn probe<M: PlatformModel + ?Sized>(
    model: &M,
    tst: &Node,
    settings: Settings,
    counters: &mut Counters,
) -> Result<Outcome, SearchError> {
    let started = Instant::now();
    for k in (0..=3).map(Some).chain([None]) {
        let left = settings.time_limit.saturating_sub(started.elapsed());
        if left.is_zero() {
            return Ok(Outcome::Stopped);
        }
        let run = Settings {
            discrepancies: k,
            time_limit: left,
            ..settings
        };
        let o = match Search::new(model, tst, run) {
            Ok(mut s) => {
                let o = s.run();
                counters.add(&s.counters);
                o
            }
            Err(SearchError::Structure(_)) => return Ok(Outcome::Infeasible),
            Err(e) => return Err(e),
        };
        match o {
            Outcome::Allocated { .. } | Outcome::Infeasible => return Ok(o),
            Outcome::Stopped => continue,
        }
    }
    Ok(Outcome::Stopped)
}

/// Runs the search once per auction strategy and keeps the allocation with the least
/// makespan (the first strategy wins ties). Without a bound every run allocates, so this
/// costs a few greedy passes; with a bound the first complete answer decides, since every
/// strategy's search is complete and they differ only in the order they try candidates.
pub fn portfolio<M: PlatformModel>(
    model: &M,
    tst: &Node,
    settings: Settings,
) -> Result<(Outcome, Counters, AuctionStrategy), SearchError> {
    let mut best: Option<(Outcome, AuctionStrategy)> = None;
    let mut counters = Counters::default();
    // The time limit is the portfolio's, not each strategy's.
    let started = Instant::now();
    for strategy in AuctionStrategy::ALL {
        let left = settings.time_limit.saturating_sub(started.elapsed());
        let mut s = Search::new(
            model,
            tst,
            Settings {
                strategy,
                time_limit: left,
                ..settings
            },
        )?;
        let o = s.run();
        counters.add(&s.counters);
        if settings.bound.is_some() && !matches!(o, Outcome::Stopped) {
            return Ok((o, counters, strategy));
        }
        let better = match (&o, &best) {
            (
                Outcome::Allocated { makespan, .. },
                Some((Outcome::Allocated { makespan: b, .. }, _)),
            ) => makespan < b,
            (Outcome::Allocated { .. }, _) => true,
            _ => best.is_none(),
        };
        if better {
            best = Some((o, strategy));
        }
    }
    let (o, s) = best.unwrap_or((Outcome::Stopped, AuctionStrategy::Lookahead));
    Ok((o, counters, s))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_plan_probes_then_splits_between_floor_and_best() {
        // A probe `step` below the best, kept above the floor and a stuck bound.
        assert_eq!(next_bound(240, 200, i64::MIN, 15), (225, false));
        assert_eq!(next_bound(240, 230, i64::MIN, 15), (231, false));
        assert_eq!(next_bound(240, 200, 236, 15), (237, false));
        // Down to one below the best: a complete search a quarter of the way up from the
        // floor.
        assert_eq!(next_bound(228, 218, i64::MIN, 1), (220, true));
        assert_eq!(next_bound(228, 224, i64::MIN, 1), (225, true));
        assert_eq!(next_bound(228, 226, i64::MIN, 1), (227, true));
        // Nothing known below: never under zero, never at or above the best.
        assert_eq!(next_bound(10, i64::MIN, i64::MIN, 1), (2, true));
        assert_eq!(next_bound(1, i64::MIN, i64::MIN, 1), (0, true));
    }

    #[test]
    fn failed_states_keep_only_the_undominated() {
        let mut f = Failed::default();
        f.insert(&[5, 5]);
        assert!(f.dominates(&[5, 5]) && f.dominates(&[6, 9]));
        assert!(!f.dominates(&[4, 9]) && !f.dominates(&[9, 4]));
        // Incomparable states are both kept; one dominating both replaces them.
        f.insert(&[3, 8]);
        assert!(f.dominates(&[3, 9]) && f.dominates(&[5, 6]));
        assert_eq!(f.sums.len(), 2);
        f.insert(&[3, 4]);
        assert_eq!(
            (f.sums.as_slice(), f.times.as_slice()),
            (&[7][..], &[3, 4][..])
        );
        // The sum test never hides a dominating state: equal sums compare in full.
        assert!(!f.dominates(&[4, 3]) && f.dominates(&[3, 4]));
    }
}
