//! The delegation agent of a platform (thesis sections 4.2, 4.5 and 5.3.2): AllocateTST run
//! by agents that talk ACL.
//!
//! Every platform (and the operator station) runs one. It has two roles.
//!
//! **Delegator.** Asked to allocate a TST (a `fipa-request` in ontology [`rade_ontology::resource::ONTOLOGY`] with
//! `(allocate :tst "<TST text>" ...)`, see [`AllocateRequest`]), it answers `agree` and runs
//! AllocateTST ([`rade_allocate::Search`]) with every step that involves another platform
//! done as a real conversation:
//!
//! * **What it knows of the team**: only what the platforms publish in the DF. At setup it
//!   subscribes to the entries of the delegation ontology (`view.rs`): each platform's
//!   capabilities and the specification it chose to publish, which a [`TeamKnowledge`]
//!   (given at construction; e.g. `rade_platforms::told::CarrierKnowledge`) turns into the
//!   search's model, exact for a platform that published everything, lower bounds for one
//!   that did not ([`PlatformModel::exact`]).
//! * **Capability lookup** (section 5.4.1): a DF `search` for services of the node's
//!   capability type; the platforms are the services' `platform` property. One lookup per
//!   capability and job (the registrations do not change while it runs; each lookup is
//!   counted).
//! * **Auction** (section 5.4.2): a `fipa-request` `(bid ...)` to each candidate's interface
//!   agent, which passes it to the resource agent; the bid tells the bidder the allocation in
//!   progress (when the node can start, when the platform is free, its tentative tasks), and
//!   the answer gives the platform's own marginal cost, start and end. Candidates that refuse
//!   or do not answer in time are not tried. The search tries the bidders in the strategy's
//!   order: marginal cost and earliest finish rank by the bids; the team-aware strategies
//!   rank the bidders with the delegator's team model. The bidder's duration replaces the
//!   team model's for that node and platform. A node with a single candidate is not
//!   auctioned out but given to it directly (section 7.1), with the team model's duration,
//!   when that model is exact (the platform published its specification). Every bid
//!   describes the node and the tentative tasks (`resource::task_expr`): the bidder needs
//!   no copy of the TST.
//! * **Subtrees in charge** (section 4.5: "a platform is in charge of all nodes below a
//!   node it has been allocated"): with [`AllocateRequest::in_charge`] (the default), a
//!   composite node allocated to another platform is not searched here: the delegator asks
//!   that platform's interface, by a `fipa-request` in ontology
//!   [`rade_ontology::subtree::ALLOCATION_ONTOLOGY`] `(allocate-subtree ...)` with the allocation so
//!   far, to allocate the subtree. That platform's delegation agent runs
//!   [`Search::within`] the given allocation, itself in charge (its composite children on
//!   others are asked of them the same way), with its own lookups and auctions, and answers
//!   `allocation-succeeded` (the subtree's nodes, their platforms and stated durations, and
//!   a handle), a `refuse` with `allocation-failed` (the given decisions the failure
//!   depends on) or `allocation-stopped`; answers carry the work done, which the delegator adds to its
//!   report. When a later failure depends on decisions inside the subtree, the delegator
//!   sends `(activate :handle H :conflict (...))` (a subtree activation, rade's: see
//!   [`rade_ontology::subtree`]): the allocator resumes its kept search with the conflict
//!   ([`Search::resume`]) and answers with its next allocation of the subtree or a failure.
//! * **Section 5.4.9's backjumping protocol** (with `:backtracking search-up-down`,
//!   `backjump.rs`, contents in [`rade_ontology::backjumping`]): a subtree allocator whose Search
//!   Upwards leaves its part answers `allocation-failed` with the failure point; each
//!   delegator above runs its levels of Search Upwards/Downwards, every question an
//!   `activate-failure-point` to the failure point allocator (answered
//!   `allocation-succeeded` or `allocation-failed`), and a branch delegated to another
//!   platform is searched downwards by that platform (`search-downwards`, answered with the
//!   backjump point), which asks the allocator itself.
//!   `(release :handle H)` ends a kept search the delegator no longer needs; a lease
//!   (`:keep`) ends one it forgot. Bids and DF answers are shared between the subtree
//!   searches of one job on a platform. An answer the delegator cannot use (timeout,
//!   refusal, unreadable) stops its search as incomplete rather than count as a failure.
//! * **Delegation** (section 5.3.2, the Delegation Protocol, an extension of
//!   `fipa-contract-net`): once the search has an allocation, the delegator sends a `cfp`
//!   `(delegate :tst "<sub-TST>" :allocation (sequence (node ...) ...))` to the interface of
//!   the platform allocated the root. That platform's delegation agent books its own nodes
//!   with its resource agent and delegates each sub-TST rooted at a child allocated to
//!   another platform by the same protocol, recursively, in depth-first order; when the whole
//!   sub-TST is booked it answers `propose` with the allocated sub-TST, else `refuse` with
//!   the reason. The delegator's approval policy accepts (`accept-proposal` travels down the
//!   tree, every platform hands its tasks to its execution agent and answers `inform` when
//!   its sub-TST is accepted) or rejects, and then, as when a delegation is refused, the
//!   search goes on to the next consistent allocation ([`Search::next`]).
//!
//! * **Distributed consistency** (section 4.4): before delegating an allocation, and with
//!   [`rade_ontology::DisCspMode::EachStep`] after every allocation step as the thesis does, the delegator
//!   asks every platform with tasks for its own constraints on them and starts one DisCSP
//!   node agent per platform (`{platform}-discsp{k}`, each owning the time points of the
//!   nodes allocated to its platform and holding its platform's constraints), which check
//!   the network by distributed bounds propagation and report to the delegator (`check.rs`).
//!   The check can say no: an allocation the platforms' own state rules out within the
//!   bound is rejected and the search goes on; a consistent but later schedule replaces the
//!   delegator's.
//! * **Portfolio, tightening and the anytime improvement**: the job runs the strategies of
//!   the portfolio one search after the other, then with `:tightest` the probes of
//!   [`rade_allocate::TighteningPlan`], or, for `:improve` milliseconds without a bound,
//!   the neighbourhood searches of [`rade_allocate::Windows`]; every auction of every
//!   search is an ACL conversation.
//!
//! It answers with `inform` `(allocation ...)` (see [`AllocationResult`]): the allocation, or
//! that none meets the constraints (complete search) or that the time limit stopped it.
//!
//! **Delegatee.** It answers the Delegation Protocol and the subtree allocation protocol as
//! above.
//!
//! Deviations and what is still centralized (said plainly): the thesis's `cfp` carries the
//! unallocated sub-TST and its `propose` the allocated one; here the allocation of a subtree
//! is its own request (`allocate-subtree`, answered with the allocation) and the Delegation
//! Protocol's `cfp` then commits the allocation the whole search chose, because a proposal
//! held open for the rest of a search would need a decision deadline as long as the search,
//! and the tightening plan runs many searches whose allocations are never committed. Every
//! allocator's search keeps the temporal network of the whole TST (the nodes outside its
//! part at their least durations) and decides consistency itself; the DisCSP nodes confirm
//! allocations rather than decide them (they can reject one, or move its schedule). The
//! thesis's Search Upwards/Downwards is [`rade_allocate::Backtracking::SearchUpDown`],
//! across allocators by section 5.4.9's protocol; with conflict-directed backjumping (the
//! default) a failure's conflict set picks the subtree to activate.

//! The agent is split by concern: the job state and the agent itself (this file), the
//! delegator's job loop (`delegator.rs`), portfolio, tightening and neighbourhoods
//! (`portfolio.rs`), the DisCSP check (`check.rs`), the Delegation Protocol's two sides
//! (`delegate.rs`, `delegatee.rs`), and the search distributed by who is in charge
//! (`in_charge.rs` asks, `allocator.rs` serves, `backjump.rs` section 5.4.9's protocol). The message contents are in
//! [`rade_ontology::allocation`].

mod allocator;
mod backjump;
mod check;
mod delegate;
mod delegatee;
mod delegator;
mod in_charge;
mod monitor;
pub mod operator;
mod portfolio;
mod repair;
mod stages;
mod view;

use std::collections::HashMap;
use std::sync::Arc;
use std::time::{Duration, Instant};

use rade_acl::{AclMessage, AgentId, Performative, Protocol};
use rade_runtime::{Agent, AgentContext};
use rade_tst::Node;

use rade_allocate::{
    Allocated, AuctionStrategy, Counters, PlatformModel, Search, SearchError, Settings, WindowWalk,
};

use rade_allocate::Entry;
use rade_ontology::allocation::{AllocateRequest, AllocationResult};

use allocator::Allocations;
use delegatee::Delegations;

/// A delegator's knowledge of the team, for its search: what [`TeamKnowledge`] made of
/// the platforms' DF descriptions (see `view.rs`).
pub type Team = dyn PlatformModel;

pub use operator::{Judge, Proposal, Verdict};
pub use rade_tst::{Published, TeamKnowledge};
pub use view::TEAM_WAIT;

/// What follows a DisCSP check.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum AfterCheck {
    /// Delegate the allocation on offer.
    Delegate,
    /// Go on searching (the check came after an allocation step).
    Search,
}

/// Decides whether the delegator accepts an allocation the platforms proposed: `Err(reason)`
/// rejects it, and the search goes on to the next one.
pub type Approval = Box<dyn Fn(&[Entry]) -> Result<(), String> + Send>;

/// Accepts every proposed allocation.
pub fn accept_all() -> Approval {
    Box::new(|_| Ok(()))
}

/// The search of one job, owning what it borrows.
struct Owner {
    model: Arc<Team>,
    tst: Node,
    /// The subtrees the search delegated that their allocators still hold: node →
    /// (platform, the allocator's handle).
    remote: std::cell::RefCell<HashMap<usize, (usize, u64)>>,
}

type SearchOf<'a> = Search<'a, Team>;

self_cell::self_cell!(
    struct SearchCell {
        owner: Owner,
        #[covariant]
        dependent: SearchOf,
    }
);

/// What a bid answers: node, platform, earliest start, when the platform is free, and
/// a hash of its tentative history.
type BidKey = (usize, usize, i64, i64, u64);

/// How many bids a job remembers at most.
const BID_CACHE: usize = 1_000_000;

/// An auction in progress.
struct Auction {
    /// What each asked platform was asked.
    keys: HashMap<usize, BidKey>,
    node: usize,
    asked: Vec<usize>,
    /// Per platform asked: its bid `(cost, start, end)`, or `None` (refused, no answer).
    answers: HashMap<usize, Option<(i64, i64, i64)>>,
}

/// What a job does now.
enum Phase {
    Searching,
    /// Waiting for the DF's answer about a capability.
    LookingUp(String),
    Bidding(Auction),
    /// Each platform with tasks in the allocation is asked for its own constraints on
    /// them, before its DisCSP node can hold them.
    Gathering(check::Gathering),
    /// The platforms' DisCSP nodes check the allocation (the check's conversation, the
    /// problem they run on, and the delegator's own schedule of it).
    Checking(check::Checking),
    /// The allocation is offered to the platforms.
    Delegating,
    /// Waiting for the platform in charge of a subtree to allocate it (or its next
    /// allocation, after an activation).
    Subtree(usize),
    /// A subtree job that answered: its search waits for an activation or a release.
    Idle,
    /// The allocation is accepted: its platforms bring their DF descriptions up to date
    /// (how many are left, and the answer to give then).
    Publishing(usize, Box<AllocationResult>),
    /// The accepted allocation executes; the answer comes when the mission is over.
    Executing,
    /// The mission failed: its platforms are asked to abort, before the repair.
    Aborting(Box<repair::Aborting>),
    /// A staged mission waits for a loop or select node's condition (`stages.rs`).
    Expanding,
    /// Section 5.4.9: waiting for the failure point allocator's answer, or for the
    /// platform in charge of a branch to locate the backjump point in it.
    Backjumping,
    /// Section 5.4.9: a subtree job runs Search Downwards in its part for another
    /// delegator (then back to [`Phase::Idle`]).
    Downwards(Box<backjump::Downwards>),
}

/// An allocation request being served.
struct Job {
    /// The request's conversation and initiator, for the answer.
    cid: String,
    initiator: String,
    request: AllocateRequest,
    tst: Node,
    /// The search running (or, once final, the one whose allocation is on offer).
    search: Option<SearchCell>,
    /// Strategies of the portfolio still to run after the current search.
    strategies: Vec<AuctionStrategy>,
    /// The search that found the best allocation so far, and its makespan.
    best: Option<(i64, SearchCell)>,
    /// The tightening phase runs (after the portfolio).
    tightening: bool,
    /// The search was resumed for the next allocation after a failed delegation: its next
    /// answer is final.
    resumed: bool,
    proven: Option<bool>,
    counters: Counters,
    lookups: u64,
    delegations: u64,
    discsp_checks: u64,
    awcs_invocations: u64,
    /// Allocations the DisCSP check said no to.
    check_rejections: u64,
    /// The makespan of the platforms' schedule, when their own constraints moved the
    /// offered allocation later than the search planned (`offered` holds their times).
    rescheduled: Option<i64>,
    capabilities: HashMap<String, Vec<usize>>,
    /// Bids received in this job, by what was asked: a platform is not asked the same
    /// question twice (its answer depends only on the question and its bookings, which
    /// only this job's delegation changes, after the search).
    bids: HashMap<BidKey, (i64, i64, i64)>,
    cached_bids: u64,
    phase: Phase,
    started: Instant,
    /// The allocation on offer.
    offered: Vec<Entry>,
    /// When the anytime improvement stops.
    improve_until: Option<Instant>,
    /// The search step last checked by the DisCSP (tries, undos, node), with `each-step`.
    checked: Option<(u64, u64, usize)>,
    /// The tightening plan's state, once it runs.
    tighten: Option<Tighten>,
    /// Set when the job allocates a subtree for another delegator.
    sub: Option<SubJob>,
    /// The mission id its delegation gives the allocation (set at the first `cfp`).
    mission: Option<String>,
    /// The failure point allocator (platform, its job) that reported the failure point
    /// this job's search goes on locating (section 5.4.9).
    failure_allocator: Option<(String, u64)>,
    /// The anytime improvement's walk over neighbourhoods, once it runs, and whether the
    /// current search is one of them.
    walk: Option<WindowWalk>,
    window_search: bool,
    /// With `:tightest`: when the neighbourhoods give way to the probes, and whether they
    /// have.
    windows_until: Option<Instant>,
    windows_done: bool,
    /// Set when the job re-allocates what a failed mission left undone.
    repair: Option<Box<repair::Carry>>,
    /// The operator aborted the job's mission (why).
    aborted: Option<String>,
    /// The accepted allocation's result while its mission executes.
    running: Option<AllocationResult>,
}

type Bids = HashMap<BidKey, (i64, i64, i64)>;
type Capabilities = HashMap<String, Vec<usize>>;

/// Bids and capability lookups a platform's subtree searches learnt, by delegation job (see
/// [`SubtreeRequest::job`]), kept between them until `expires`.
struct Memory {
    bids: Bids,
    /// The DF's answers: the platforms with each capability.
    capabilities: Capabilities,
    expires: Instant,
}

/// A job that allocates the subtree of `root` for the delegator that allocated `root` to
/// this platform (see [`rade_ontology::subtree`]).
struct SubJob {
    root: usize,
    /// The delegation job it is part of.
    job: String,
    /// How long the search is kept after an answer, and until when it is now.
    keep: Duration,
    expires: Instant,
}

/// Timer tags with this bit set are subtree jobs' leases (the rest advance a job).
const LEASE: u64 = 1 << 62;

impl Job {
    /// The job's answer: an allocation (`nodes`, with its makespan) or none, with the work
    /// counted so far. Offers not taken are the ones before the accepted one, or all of
    /// them when nothing was allocated.
    fn result(&self, complete: bool, makespan: Option<i64>, nodes: Vec<Entry>) -> AllocationResult {
        let allocated = !nodes.is_empty();
        AllocationResult {
            allocated,
            complete,
            makespan,
            // A schedule the platforms moved later was not the one the proof was about.
            tightest_proven: self
                .request
                .tightest
                .then(|| self.proven.unwrap_or(false) && self.rescheduled.is_none()),
            nodes,
            counters: self.counters,
            lookups: self.lookups,
            delegations: self.delegations,
            refused: self.delegations - u64::from(allocated && self.delegations > 0),
            capped: false,
            discsp_checks: self.discsp_checks,
            check_rejections: self.check_rejections,
            rescheduled: self.rescheduled.is_some() && allocated,
            awcs_invocations: self.awcs_invocations,
            cached_bids: self.cached_bids,
            mission: None,
        }
    }

    fn new(opening: &AclMessage, request: AllocateRequest, tst: Node, search: SearchCell) -> Job {
        Job::answering(
            opening.conversation_id.clone().unwrap_or_default(),
            opening.sender_name().to_string(),
            request,
            tst,
            Some(search),
        )
    }

    /// A job with no search yet (a staged mission's, before its first stage).
    fn new_waiting(opening: &AclMessage, request: AllocateRequest, tst: Node) -> Job {
        let mut job = Job::new_parts(opening, request, tst);
        job.phase = Phase::Expanding;
        job
    }

    fn new_parts(opening: &AclMessage, request: AllocateRequest, tst: Node) -> Job {
        Job::answering(
            opening.conversation_id.clone().unwrap_or_default(),
            opening.sender_name().to_string(),
            request,
            tst,
            None,
        )
    }

    /// A job answering conversation `cid` of `initiator` (a repair's job answers the
    /// request of the mission it repairs).
    fn answering(
        cid: String,
        initiator: String,
        request: AllocateRequest,
        tst: Node,
        search: Option<SearchCell>,
    ) -> Job {
        Job {
            cid,
            initiator,
            request,
            tst,
            search,
            strategies: Vec::new(),
            best: None,
            tightening: false,
            resumed: false,
            proven: None,
            counters: Counters::default(),
            lookups: 0,
            delegations: 0,
            discsp_checks: 0,
            awcs_invocations: 0,
            check_rejections: 0,
            rescheduled: None,
            capabilities: HashMap::new(),
            bids: HashMap::new(),
            cached_bids: 0,
            phase: Phase::Searching,
            started: Instant::now(),
            offered: Vec::new(),
            improve_until: None,
            checked: None,
            tighten: None,
            sub: None,
            failure_allocator: None,
            mission: None,
            walk: None,
            window_search: false,
            windows_until: None,
            windows_done: false,
            repair: None,
            aborted: None,
            running: None,
        }
    }
}

/// What the tightening plan knows (see [`rade_allocate::TighteningPlan`]).
struct Tighten {
    /// Every bound up to it is proven to admit no allocation.
    floor: i64,
    /// The highest bound a probe timed out at.
    stuck: i64,
    step: i64,
    current: Option<Probe>,
}

/// One probe of the tightening plan: a bound, tried with discrepancy limits 0..3 and then
/// completely, until `until`; `last`: a complete search with the time left (see
/// [`rade_allocate::next_bound`]).
#[derive(Clone, Copy)]
struct Probe {
    bound: i64,
    last: bool,
    k: usize,
    until: Instant,
}

/// A sub-TST this platform was asked to take (delegatee side).
struct Delegated {
    cid: String,
    initiator: String,
    /// The mission, and the sub-TST this platform took on in it.
    mission: String,
    tst: Node,
    /// Every entry of the sub-TST, in depth-first order.
    entries: Vec<Entry>,
    /// The work in depth-first order: book an own node, or delegate a child's sub-TST.
    items: Vec<Item>,
    next: usize,
    /// The answers gathered: own entries and the children's proposed sub-allocations.
    proposed: Vec<Entry>,
    /// Booked own nodes (to undo on failure).
    booked: Vec<String>,
    /// Open child conversations (cid), accepted or not yet decided.
    children: Vec<String>,
    /// After acceptance: answers still expected (children and execution hand-overs).
    outstanding: usize,
    failed: Option<String>,
    accepted: bool,
    /// The cfp's action (what the final answer is about).
    action: rade_acl::Expr,
    /// The sub-TST will be executed (`:execute true`): the final answer reports it.
    execute: bool,
    /// After acceptance, with `execute`: how long the execution is awaited.
    within: std::time::Duration,
    /// The execution of the sub-TST's root, as this platform's execution agent reported it.
    outcome: Option<(rade_allocate::NodeOutcome, Vec<rade_allocate::Executed>)>,
    /// A child's delegation that failed after acceptance.
    child_failed: Option<String>,
}

enum Item {
    /// Book one of this platform's nodes (the entry, and the node as the resource agent is
    /// told it: name and task, no children).
    Book(Entry, Box<Node>),
    Delegate {
        root: String,
        tst: String,
    },
}

/// A platform's delegation agent (or the operator's).
pub struct DelegationAgent {
    /// The team model made of the view (replaced as the view changes; every job keeps the
    /// one it started with).
    team: Arc<Team>,
    view: view::TeamView,
    /// This platform's name (`None`: the operator, who only delegates).
    platform: Option<String>,
    judge: Judge,
    jobs: HashMap<u64, Job>,
    delegated: HashMap<u64, Delegated>,
    memories: HashMap<String, Memory>,
    next_id: u64,
    /// Platforms found lost (their lease ran out): no longer asked to bid or given a task,
    /// whatever was remembered of their bids.
    lost: std::collections::HashSet<String>,
    /// The monitors of the missions this agent started, by mission id, with their job.
    monitors: HashMap<String, (u64, rade_allocate::monitor::Monitor)>,
}

impl std::fmt::Debug for DelegationAgent {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DelegationAgent")
            .field("platform", &self.platform)
            .field("jobs", &self.jobs.len())
            .field("delegated", &self.delegated.len())
            .finish()
    }
}

impl DelegationAgent {
    /// The delegation agent of `platform` (`None` for an operator station). It knows the
    /// other platforms only from their DF descriptions, which `knowledge` turns into the
    /// model its searches use.
    ///
    /// Its DisCSP checks run on the platforms' DisCSP hosts (`rade_agents::discsp`), which
    /// it knows only by their names and messages ([`rade_ontology::discsp::StartNode`]).
    pub fn new(knowledge: Arc<dyn TeamKnowledge>, platform: Option<String>) -> Self {
        DelegationAgent {
            team: knowledge.team(&[]),
            view: view::TeamView::new(knowledge),
            platform,
            judge: operator::approve_everything(),
            jobs: HashMap::new(),
            delegated: HashMap::new(),
            memories: HashMap::new(),
            next_id: 0,
            lost: std::collections::HashSet::new(),
            monitors: HashMap::new(),
        }
    }

    /// With this approval policy for allocations it delegates (a [`Judge`] that
    /// approves or rejects with the reason).
    pub fn with_approval(mut self, approval: Approval) -> Self {
        self.judge = Box::new(move |p: &Proposal<'_>| match approval(p.entries) {
            Ok(()) => Verdict::Approve,
            Err(why) => Verdict::Reject(why),
        });
        self
    }

    fn id(&mut self) -> u64 {
        self.next_id += 1;
        self.next_id
    }

    fn aid(ctx: &AgentContext<Self>, name: &str) -> AgentId {
        AgentId::new(ctx.platform().full_name(name))
    }

    /// The team model a job of `request` searches: the current view, with the platforms
    /// the request leaves out (`:exclude`, the lost ones of a repair) taking nothing. So a
    /// repair plans the same whether or not the DF's word of a lost platform has arrived.
    pub(super) fn team_for(&self, request: &AllocateRequest) -> Arc<Team> {
        team_of(&self.team, &self.view, request)
    }

    fn distribution(&self, request: &AllocateRequest) -> Option<Option<usize>> {
        me_of(&self.team, &self.platform, request)
    }
}

/// The index of the platform named `name` in the team.
fn platform_named<M: PlatformModel + ?Sized>(team: &M, name: &str) -> Option<usize> {
    (0..team.platforms()).find(|&p| team.name(p) == name)
}

/// The nodes of `order` named in `names` (a conflict as the subtree protocol carries it);
/// `None` if one is not in the TST.
fn nodes_named(order: &[&Node], names: &[String]) -> Option<std::collections::BTreeSet<usize>> {
    let at: HashMap<&str, usize> = order
        .iter()
        .enumerate()
        .map(|(k, n)| (n.name.as_str(), k))
        .collect();
    names.iter().map(|n| at.get(n.as_str()).copied()).collect()
}

/// The names of nodes `set` of `order`, as the subtree protocol carries a conflict.
fn names_of(order: &[&Node], set: &std::collections::BTreeSet<usize>) -> Vec<String> {
    set.iter().map(|&k| order[k].name.clone()).collect()
}

/// How a job's searches are distributed (see [`new_search`]): `None` if not at all.
fn me_of(
    team: &Arc<Team>,
    platform: &Option<String>,
    r: &AllocateRequest,
) -> Option<Option<usize>> {
    r.in_charge
        .then(|| platform.as_ref().and_then(|me| platform_named(&**team, me)))
}

fn settings_of(r: &AllocateRequest, strategy: AuctionStrategy, left: Duration) -> Settings {
    Settings {
        strategy,
        backtracking: r.backtracking,
        bound: r.bound,
        time_limit: left,
        lookahead: r.lookahead,
        discrepancies: None,
        steer: r.steer,
        prune: r.prune,
    }
}

/// [`DelegationAgent::team_for`] from its parts (for callers holding a job borrowed).
fn team_of(team: &Arc<Team>, view: &view::TeamView, request: &AllocateRequest) -> Arc<Team> {
    if request.exclude.is_empty() {
        team.clone()
    } else {
        view.without(&request.exclude)
    }
}

/// A search of `tst`; with `in_charge: Some(me)` distributed (see
/// [`Search::in_charge`]), `me` being the platform running it (`None`: an operator).
fn new_search(
    team: &Arc<Team>,
    tst: &Node,
    settings: Settings,
    in_charge: Option<Option<usize>>,
) -> Result<SearchCell, SearchError> {
    SearchCell::try_new(
        Owner {
            model: team.clone(),
            tst: tst.clone(),
            remote: Default::default(),
        },
        |o| {
            let mut s = Search::new(&*o.model, &o.tst, settings)?;
            if let Some(me) = in_charge {
                s.in_charge(me);
            }
            Ok(s)
        },
    )
}

// The delegatee.

impl Agent for DelegationAgent {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        ctx.register_responder(Protocol::Request, Allocations);
        ctx.register_responder(Protocol::ContractNet, Delegations);
        self.subscribe_team(ctx);
    }

    fn handle_message(&mut self, msg: AclMessage, ctx: &mut AgentContext<Self>) {
        if msg.ontology.as_deref() == Some(rade_ontology::discsp::ONTOLOGY)
            && msg.performative == Performative::Inform
        {
            self.checked(&msg, ctx);
            return;
        }
        tracing::warn!(agent = %ctx.aid(), "unsolicited: {}", msg.to_fipa_string());
    }

    fn node_lost(&mut self, node: &str, ctx: &mut AgentContext<Self>) {
        tracing::info!(agent = %ctx.aid(), "{node} was lost: no more bids from it, no more tasks for it");
        self.lost.insert(node.to_string());
    }

    fn handle_timer(&mut self, tag: u64, ctx: &mut AgentContext<Self>) {
        if tag == view::TEAM_TIMER {
            if !self.view.heard {
                self.refuse_waiting(ctx, "the DF has not described the team in time");
            }
        } else if tag & LEASE != 0 {
            self.lease_over(tag & !LEASE, ctx);
        } else if tag & backjump::DOWNWARDS != 0 {
            self.downwards_timer(tag & !backjump::DOWNWARDS, ctx);
        } else {
            self.advance(tag, ctx);
        }
    }
}

// The search distributed by who is in charge ([`rade_ontology::subtree`]): the delegator's side
// asks for subtrees, activates and releases them; the allocator's side serves them.

/// The allocation a search found, with platform indices (for callers that hold the model).
pub fn allocated_of<M: PlatformModel + ?Sized>(team: &M, entries: &[Entry]) -> Vec<Allocated> {
    entries
        .iter()
        .filter_map(|e| {
            let p = platform_named(team, &e.platform)?;
            Some(Allocated {
                node: e.node.clone(),
                platform: p,
                start: e.start,
                end: e.end,
            })
        })
        .collect()
}
