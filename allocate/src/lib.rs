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
//! failure that depends on decisions inside a delegated subtree is a subtree activation of
//! its allocator ([`Search::resume`] with the conflict). With
//! [`Backtracking::SearchUpDown`], Search Upwards/Downwards crosses platforms by section
//! 5.4.9's backjumping protocol (`failure_point.rs`: [`Step::NeedFits`],
//! [`Step::NeedDownwards`], [`FailurePoint`]): each platform runs the levels it is in charge
//! of and asks the failure point allocator. [`Search::run`] drives such nested searches in
//! one thread.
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
//! What rade adds to the thesis's search has a switch, so that the thesis's own algorithm
//! runs beside it: [`Settings::prune`] ([`Prune::None`]: only the TST's constraints and
//! those of the allocations made, as the thesis searches; [`Prune::Bounds`]: least
//! durations, energy and chain bounds; [`Prune::All`], the default: and dominance) and
//! [`Settings::steer`]. Conflict-directed backjumping jumps because every failure names
//! only what it depends on: a rejection's cycle is narrowed where it stays positive with a
//! leaf's duration lowered to what the leaf takes after any history its conflict allows,
//! and each cut's conflict set holds the platforms' last tasks and the paths that make them
//! late (`prune.rs`, `Search::cut_conflict`), not every earlier decision. A DisCSP check's
//! no, with the platforms' own constraints, is explained the same way
//! ([`Search::explain_own`]) and fails the step ([`Search::reject_prefix`]).
//!
//! This crate is what one allocator computes; the delegation agents (`rade_agents::delegation`)
//! run it with the auctions as ACL conversations ([`Search::step`] asks for one,
//! [`Search::supply_auction`] answers with the bidders' order and durations), the subtree
//! requests and activations as ACL requests to the platforms in charge, and ask it for the
//! next allocation ([`Search::next`]) when a delegation is refused. [`Search::record`] keeps
//! a step log (`rade allocate --explain`).
//!
//! # Using it
//!
//! A search alone over a team of two UAVs that scan (uav0 in 10 time steps, uav1 in 15)
//! and a TST in the thesis's text syntax: two scans at once, done by 15. The search
//! allocates within the bound, or proves that nothing does.
//!
//! ```
//! use rade_allocate::{Outcome, PlatformModel, Search, Settings};
//! use rade_tst::Node;
//!
//! struct Team;
//! impl PlatformModel for Team {
//!     fn platforms(&self) -> usize { 2 }
//!     fn name(&self, p: usize) -> &str { ["uav0", "uav1"][p] }
//!     fn capabilities(&self, _: usize) -> Vec<String> { vec!["scan".into()] }
//!     fn capable(&self, _: usize, _: &Node) -> bool { true }
//!     fn duration(&self, p: usize, _history: &[&Node], _: &Node) -> i64 { [10, 15][p] }
//!     fn min_duration(&self, _: &Node) -> i64 { 10 }
//!     fn exclusive(&self, node: &Node) -> bool { node.is_leaf() }
//! }
//!
//! let tst = rade_tst::parse(
//!     "tau0(TS0, TE0) = with TS1, TE1, TS2, TE2 concurrent \
//!        tau1(TS1, TE1) = scan(TS1, TE1, A); tau2(TS2, TE2) = scan(TS2, TE2, B)",
//! )?;
//! let bounded = |bound| Settings { bound: Some(bound), ..Settings::default() };
//! match Search::new(&Team, &tst, bounded(15))?.run() {
//!     // Each node with its platform (an index into the model) and booked times.
//!     Outcome::Allocated { makespan, nodes } => {
//!         assert_eq!(makespan, 15);
//!         let platform = |n: &str| nodes.iter().find(|a| a.node == n).map(|a| a.platform);
//!         // uav0 alone would take 20: one scan each.
//!         assert_ne!(platform("tau1"), platform("tau2"));
//!     }
//!     other => panic!("two UAVs scan both areas by 15: {other:?}"),
//! }
//! // By 12 uav1 cannot scan, and uav0 cannot do both: proved, not guessed.
//! assert!(matches!(Search::new(&Team, &tst, bounded(12))?.run(), Outcome::Infeasible));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! # What it guarantees
//!
//! - **Completeness.** With a bound, a search that ends without an allocation has proved
//!   there is none ([`Outcome::Infeasible`]); only its time limit or an answer it cannot use
//!   stops it short, and then it says so ([`Outcome::Stopped`]), never claims infeasibility.
//! - **Sound pruning.** Every pruning (least durations of the unallocated leaves, the
//!   energy and chain bounds, dominance of failed states up to interchangeable platforms,
//!   conflict-directed backjumping, Search Upwards/Downwards) removes only states with no
//!   allocation under the bound, at every magnitude `rade_constraints::limits` admits;
//!   steering only reorders candidates. Property-tested against brute force
//!   (`platforms/tests/allocate_props.rs`).
//! - **Three backtracking modes**, the same verdicts: [`Backtracking::Chronological`],
//!   [`Backtracking::Backjumping`] (the default) and [`Backtracking::SearchUpDown`] (the
//!   thesis's section 4.5.1, run across platforms by section 5.4.9's protocol).
//! - **Distribution.** A search whose subtrees are allocated by the platforms in charge
//!   ([`Search::in_charge`], [`Search::within`]) reaches the verdicts of the search alone.
//!
//! Beside the search are the other plain algorithms the agents share: what is left of a
//! TST after some nodes are done and a repair's plan ([`repair`]), the run-time expansion
//! of loop and select stages ([`expand`]), and the records a mission carries ([`Entry`],
//! [`Executed`]), whose SL form is `rade-ontology`'s. No actix, no runtime, no agent: the
//! crate depends on `rade-acl` (a TST's conditions are `query-if` messages),
//! `rade-constraints` and `rade-tst` (checked by the tidy test).
//!
//! Hand-written, as rade's own contribution: AllocateTST with its auction strategies,
//! pruning and backtracking, and the chain bound's assignment solver (it runs at every
//! search node on buffers kept between calls).
//!
//! The code is split by concern: [`PlatformModel`] (`model.rs`), settings and reports
//! (`settings.rs`), the temporal network (`network.rs`), auctions (`auction.rs`), pruning
//! (`prune.rs`) with the chain bound ([`chains`]), backtracking (`backtrack.rs`), section
//! 5.4.9's failure point (`failure_point.rs`), the search loop (`step.rs`), distribution by
//! who is in charge (`in_charge.rs`), tightening and the portfolio (`tighten.rs`), and
//! neighbourhood improvement (`windows.rs`); this file holds the [`Search`] type itself and
//! its accessors.

mod auction;
mod backtrack;
pub mod chains;
pub mod expand;
mod failure_point;
mod in_charge;
mod model;
pub mod monitor;
mod network;
mod prune;
mod records;
pub mod repair;
mod settings;
mod step;
mod tighten;
mod windows;

use std::collections::{BTreeSet, HashMap};
use std::time::{Duration, Instant};

use rade_constraints::temporal::{Conflict, Edge, EdgeId, Point, Stn, ORIGIN};
use rade_tst::{Node, Task};

use crate::chains::Chains;
pub use records::{Entry, Executed, NodeOutcome};

pub use backtrack::{UpDown, UpDownStep};
pub use failure_point::FailurePoint;
pub use model::{PlatformModel, COORDINATE};
pub use settings::{
    Allocated, AuctionStrategy, Backtracking, Counters, Event, Outcome, Prune, Settings, LOOKAHEAD,
};
pub use tighten::{
    next_bound, portfolio, tightest, tightest_from, tightest_with, TighteningPlan, Tightest,
};
pub use windows::{improve_by_windows, WindowWalk, Windows};

use prune::{Cut, Failed};

struct Decision {
    platform: usize,
    edges: Vec<EdgeId>,
    /// The same constraints as (from, to, gap), to reconnect them after a disconnection.
    triples: Vec<(Point, Point, i64)>,
    /// The decisions they depend on: `support.0..=support.1`.
    support: (usize, usize),
}

/// A leaf's durations on a platform after each possible previous task (`usize::MAX`: none),
/// shortest first (see `Search::floors_of`).
type Floors = std::sync::Arc<Vec<(i64, usize)>>;

/// Which decisions each edge of the network depends on, by edge id (ids are dense: the
/// network reuses those of removed edges), so that looking one up costs an index.
#[derive(Debug, Default)]
struct Supports(Vec<Option<(usize, usize)>>);

impl Supports {
    fn insert(&mut self, id: EdgeId, support: (usize, usize)) {
        let i = id.0 as usize;
        if self.0.len() <= i {
            self.0.resize(i + 1, None);
        }
        self.0[i] = Some(support);
    }

    fn remove(&mut self, id: &EdgeId) {
        if let Some(s) = self.0.get_mut(id.0 as usize) {
            *s = None;
        }
    }

    fn get(&self, id: &EdgeId) -> Option<&(usize, usize)> {
        self.0.get(id.0 as usize).and_then(Option::as_ref)
    }
}

/// `earlier.P = later.P` (`equal`) or `earlier.P != later.P`, by node index.
#[derive(Debug, Clone, Copy)]
struct PlatformLink {
    earlier: usize,
    later: usize,
    equal: bool,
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
    /// with `Some(conflict)` it is a subtree activation: a failure here depends on
    /// decisions inside that subtree, and the platform must resume its search with the
    /// conflict ([`Search::resume`]) for its next allocation of the subtree.
    NeedSubtree {
        node: usize,
        platform: usize,
        activation: Option<BTreeSet<usize>>,
    },
    /// Section 5.4.9's activation of the failure point allocator (reached through subtree
    /// `via`, which this search delegated): can failure point `failure` be allocated with
    /// the decisions in `disconnected` taken out of the network? Answer with
    /// [`Search::supply_fits`] (the allocator answers with [`Search::fits_for`]).
    NeedFits {
        failure: usize,
        via: usize,
        disconnected: Vec<usize>,
    },
    /// Section 5.4.9's Search Downwards: the backjump point of failure point `failure` is
    /// in composite node `branch`'s subtree, which `platform` is in charge of; it searches
    /// downwards there with `disconnected` taken out ([`Search::downwards`]), asking the
    /// failure point allocator (this search's, `via: None`, or the one reached through
    /// subtree `via`). Answer with [`Search::supply_downwards`].
    NeedDownwards {
        branch: usize,
        platform: usize,
        failure: usize,
        via: Option<usize>,
        disconnected: Vec<usize>,
    },
    /// The search is over.
    Done(Outcome),
}

/// A search's temporal network (see [`Search::network`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Network {
    /// Per point, the node (index into [`Search::order`]) it is the start or end of.
    pub node_of: Vec<Option<usize>>,
    /// Per node (in [`Search::order`]), its start point and its end point.
    pub starts: Vec<usize>,
    pub ends: Vec<usize>,
    pub edges: Vec<rade_constraints::temporal::Edge>,
    /// The earliest schedule of every point.
    pub schedule: Vec<i64>,
}

/// What a bidder is told about the allocation in progress (see [`Search::bid_context`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BidContext {
    pub earliest: i64,
    pub free: i64,
    /// The platform's tentative tasks, by name, in order.
    pub history: Vec<String>,
    /// The same tasks as indices into [`Search::order`].
    pub tasks: Vec<usize>,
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
    edge_support: Supports,
    settings: Settings,
    deadline: Instant,
    /// A work budget besides the deadline: stop once this many tries were made
    /// ([`Search::limit_tries`]).
    max_tries: Option<u64>,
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
    /// Constraints between two nodes' platforms (`tau2.P != tau3.P`).
    links: Vec<PlatformLink>,
    /// Per node, the platforms it must (`true`) or must not take, by name.
    named: Vec<Vec<(bool, String)>>,
    /// The nodes this search allocates: `floor..ceiling` (all, unless [`Search::within`]).
    floor: usize,
    ceiling: usize,
    /// Why the search failed, once it has: the decisions before `floor` it depends on.
    conflict_out: Option<BTreeSet<usize>>,
    /// The subtree the search waits for (node, platform, activation).
    awaiting_subtree: Option<(usize, usize, Option<BTreeSet<usize>>)>,
    /// Section 5.4.9's Search Upwards / Downwards in progress (`failure_point.rs`).
    backjump: Option<failure_point::Backjump>,
    /// Paused at a failure point whose backjump point the delegator goes on locating.
    failure_point: Option<FailurePoint>,
    /// Delegated subtrees no longer used, for the driver to release.
    released: Vec<(usize, usize)>,
    /// Per node, the platform it must take (see [`Search::fix`]).
    fixed: Vec<Option<usize>>,
    /// With [`Search::run`]: the searches of the subtrees delegated, by node, and the work
    /// of those released.
    children: HashMap<usize, Search<'a, M>>,
    released_work: Counters,
    /// [`Search::duration_floor`]'s answers, by platform and node.
    floors: HashMap<(usize, usize), Floors>,
    /// Each node's least duration on any platform ([`PlatformModel::min_duration`]; 0 for
    /// a composite node).
    least: Vec<i64>,
    pub counters: Counters,
}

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

    /// This search's work and that of the subtree searches [`Search::run`] ran for it.
    pub fn total_counters(&self) -> Counters {
        let mut c = self.counters;
        c.add(&self.released_work);
        for child in self.children.values() {
            c.add(&child.total_counters());
        }
        c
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
            starts: self.start.iter().map(|p| p.0 as usize).collect(),
            ends: self.end.iter().map(|p| p.0 as usize).collect(),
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
        self.floors.clear();
        self.symmetric = false;
        self.failed.clear();
        self.failed_size = 0;
        for f in &mut self.stack {
            f.state = None;
        }
    }

    /// Stops the search, as its time limit does, once it has made `tries` tries in all
    /// (each candidate tried for a node is one): a bound on its work that does not depend
    /// on the machine's speed, so that a bounded search finds the same on any machine.
    pub fn limit_tries(&mut self, tries: u64) {
        self.max_tries = Some(tries);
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
