//! The delegation agent of a platform (thesis sections 4.2, 4.5 and 5.3.2): AllocateTST run
//! by agents that talk ACL.
//!
//! Every platform (and the operator station) runs one. It has two roles.
//!
//! **Delegator.** Asked to allocate a TST (a `fipa-request` in ontology [`ONTOLOGY`] with
//! `(allocate :tst "<TST text>" ...)`, see [`AllocateRequest`]), it answers `agree` and runs
//! AllocateTST ([`crate::allocate::Search`]) with every step that involves another platform
//! done as a real conversation:
//!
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
//!   team model's for that node and platform.
//! * **Subtrees in charge** (section 4.5: "a platform is in charge of all nodes below a
//!   node it has been allocated"): with [`AllocateRequest::in_charge`] (the default), a
//!   composite node allocated to another platform is not searched here: the delegator asks
//!   that platform's interface, by a `fipa-request` in ontology
//!   [`crate::subtree::ALLOCATION_ONTOLOGY`] `(allocate-subtree ...)` with the allocation so
//!   far, to allocate the subtree. That platform's delegation agent runs
//!   [`Search::within`] the given allocation, itself in charge (its composite children on
//!   others are asked of them the same way), with its own lookups and auctions, and answers
//!   `allocation-succeeded` (the subtree's nodes, their platforms and stated durations, and
//!   a handle), `allocation-failed` (the given decisions the failure depends on) or
//!   `allocation-stopped`; answers carry the work done, which the delegator adds to its
//!   report. When a later failure depends on decisions inside the subtree, the delegator
//!   sends `(activate :handle H :conflict (...))` (section 5.4.9's backjumping protocol,
//!   based on fipa-request): the allocator resumes its kept search with the conflict
//!   ([`Search::resume`]) and answers with its next allocation of the subtree or a failure.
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
//!   [`DisCspMode::EachStep`] after every allocation step as the thesis does, the delegator
//!   starts one DisCSP node agent per platform (`{platform}-discsp{k}`, each owning the time
//!   points of the nodes allocated to its platform) which check the constraint network by
//!   distributed bounds propagation and report to the delegator; the verdict and the
//!   earliest schedule must agree with the delegator's own temporal network.
//! * **Portfolio, tightening and the anytime improvement**: the job runs the strategies of
//!   the portfolio one search after the other, then with `:tightest` the probes of
//!   [`crate::allocate::TighteningPlan`], or, for `:improve` milliseconds without a bound,
//!   the neighbourhood searches of [`crate::allocate::Windows`]; every auction of every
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
//! allocations rather than decide them. Within one allocator, the thesis's Search
//! Upwards/Downwards is [`crate::allocate::Backtracking::SearchUpDown`]; across allocators
//! a failure's conflict set picks the subtree to activate. Resource agents resolve node
//! names in the mission TST they were given.

use std::collections::HashMap;
use std::sync::Arc;
use std::time::{Duration, Instant};

use rade_acl::protocol::Decision;
use rade_acl::{content, AclMessage, AgentId, Expr, Performative, Protocol};
use rade_df::{client, df_aid, DfAgentDescription, ServiceDescription};
use rade_runtime::{Agent, AgentContext, InitiatorHandler, Reply, ResponderHandler};
use rade_tst::Node;

use crate::allocate::{
    Allocated, AuctionStrategy, Backtracking, Counters, Outcome, PlatformModel, Search,
    SearchError, Settings, Step, WindowWalk, Windows, LOOKAHEAD,
};
use crate::execution::execute_act;
use crate::resource::{book_act, read_bid, request, what_if_bid_act, ONTOLOGY};
use crate::subtree::{
    activate_act, release_act, Control, Extra, NodeAllocation, SubtreeReply, SubtreeRequest,
    ALLOCATION_ONTOLOGY,
};

/// A delegator's knowledge of the team, for its search.
pub type Team = dyn PlatformModel;

/// How the agents of a platform are named: `{platform}-{role}`.
pub mod names {
    /// The roles of a platform's agents.
    pub const ROLES: [&str; 4] = ["interface", "resource", "delegation", "execution"];

    /// The agent of `platform`'s DisCSP node in check number `k`.
    pub fn discsp(platform: &str, k: u64) -> String {
        format!("{platform}-discsp{k}")
    }

    pub fn interface(platform: &str) -> String {
        format!("{platform}-interface")
    }
    pub fn resource(platform: &str) -> String {
        format!("{platform}-resource")
    }
    pub fn delegation(platform: &str) -> String {
        format!("{platform}-delegation")
    }
    pub fn execution(platform: &str) -> String {
        format!("{platform}-execution")
    }

    /// The platform an agent belongs to, from its name (`None` for the agent platform's own
    /// agents, the DF, the AMS and gateways).
    pub fn platform_of(agent: &str) -> Option<&str> {
        let local = agent.split('@').next().unwrap_or(agent);
        let (platform, role) = local.rsplit_once('-')?;
        let discsp = role
            .strip_prefix("discsp")
            .is_some_and(|k| k.bytes().all(|b| b.is_ascii_digit()));
        (ROLES.contains(&role) || discsp).then_some(platform)
    }
}

/// What a delegator is asked to do.
#[derive(Debug, Clone, PartialEq)]
pub struct AllocateRequest {
    /// The TST, in the text syntax.
    pub tst: String,
    /// `None`: the portfolio of every strategy, keeping the best allocation.
    pub strategy: Option<AuctionStrategy>,
    pub backtracking: Backtracking,
    pub bound: Option<i64>,
    /// Tighten the bound below each allocation found until a search proves none is tighter.
    pub tightest: bool,
    pub time_limit: Duration,
    pub lookahead: usize,
    /// How many allocations to try delegating before giving up.
    pub attempts: u32,
    /// When the platforms' DisCSP nodes check the constraint network.
    pub discsp: DisCspMode,
    /// Their algorithm: distributed bounds propagation (`false`, complete for temporal
    /// networks and fast) or AWCS (`true`, the thesis's; enumerates the time points' values,
    /// so only for small networks).
    pub awcs: bool,
    /// Without a bound or `tightest`: after the portfolio, search neighbourhoods of the best
    /// allocation for at most this long ([`crate::allocate::Windows`]) and keep the best
    /// allocation found (zero: none).
    pub improve: Duration,
    /// Distribute the search by who is in charge (`true`, the default; thesis section
    /// 4.5): a composite node allocated to another platform is delegated with its subtree,
    /// which that platform's delegation agent allocates (see [`ALLOCATION_ONTOLOGY`]).
    /// `false`: this delegator searches the whole TST itself, with auctions by ACL.
    pub in_charge: bool,
    /// With a bound, try first the candidate the chain bound's assignment suggests
    /// ([`Settings::steer`]; `:order chains`, the default) or strictly in bid order
    /// (`:order bids`, the thesis's).
    pub steer: bool,
}

impl AllocateRequest {
    /// A request with the defaults: portfolio, backjumping, no bound, 60 s.
    pub fn new(tst: String) -> Self {
        AllocateRequest {
            tst,
            strategy: None,
            backtracking: Backtracking::Backjumping,
            bound: None,
            tightest: false,
            time_limit: Duration::from_secs(60),
            lookahead: LOOKAHEAD,
            attempts: 8,
            discsp: DisCspMode::Final,
            awcs: false,
            improve: Duration::ZERO,
            in_charge: true,
            steer: true,
        }
    }

    /// `(allocate :tst "..." :strategy S :backtracking B [:bound N] :tightest T
    /// :time-limit MS :lookahead K :attempts A)`.
    pub fn to_act(&self) -> Expr {
        let mut v = vec![
            Expr::word("allocate"),
            Expr::word(":tst"),
            Expr::string(self.tst.clone()),
            Expr::word(":strategy"),
            Expr::word(self.strategy.map(|s| s.name()).unwrap_or("portfolio")),
            Expr::word(":backtracking"),
            Expr::word(self.backtracking.name()),
        ];
        if let Some(b) = self.bound {
            v.push(Expr::word(":bound"));
            v.push(Expr::Num(b.to_string()));
        }
        v.extend([
            Expr::word(":tightest"),
            Expr::word(if self.tightest { "true" } else { "false" }),
            Expr::word(":time-limit"),
            Expr::Num(self.time_limit.as_millis().to_string()),
            Expr::word(":lookahead"),
            Expr::Num(self.lookahead.to_string()),
            Expr::word(":attempts"),
            Expr::Num(self.attempts.to_string()),
            Expr::word(":discsp"),
            Expr::word(self.discsp.name()),
            Expr::word(":discsp-strategy"),
            Expr::word(if self.awcs { "awcs" } else { "bounds" }),
            Expr::word(":improve"),
            Expr::Num(self.improve.as_millis().to_string()),
            Expr::word(":search"),
            Expr::word(if self.in_charge {
                "in-charge"
            } else {
                "delegator"
            }),
            Expr::word(":order"),
            Expr::word(if self.steer { "chains" } else { "bids" }),
        ]);
        Expr::List(v)
    }

    /// Reads the act; the error says which slot is wrong.
    pub fn from_act(act: &Expr) -> Result<Self, String> {
        let f = act
            .frame()
            .filter(|f| f.is("allocate"))
            .ok_or("not an (allocate ...) act")?;
        let tst = f
            .slot("tst")
            .and_then(Expr::as_text)
            .ok_or(":tst (the TST text) is missing")?
            .to_string();
        let mut r = AllocateRequest::new(tst);
        if let Some(s) = f.slot("strategy").and_then(Expr::as_text) {
            r.strategy = match s {
                "portfolio" => None,
                other => Some(
                    AuctionStrategy::from_name(other)
                        .ok_or_else(|| format!(":strategy {other:?} is not a strategy"))?,
                ),
            };
        }
        if let Some(b) = f.slot("backtracking").and_then(Expr::as_text) {
            r.backtracking = Backtracking::from_name(b)
                .ok_or_else(|| format!(":backtracking {b:?} is not a mode"))?;
        }
        let num = |slot: &str| -> Result<Option<i64>, String> {
            match f.slot(slot).and_then(Expr::as_text) {
                None => Ok(None),
                Some(t) => t
                    .parse()
                    .map(Some)
                    .map_err(|_| format!(":{slot} {t:?} is not an integer")),
            }
        };
        r.bound = num("bound")?;
        let limit = rade_constraints::limits::MAX_TIME;
        if let Some(b) = r.bound.filter(|b| !(0..=limit).contains(b)) {
            return Err(format!(
                ":bound {b} is not from 0 to {limit} (2^40) time steps"
            ));
        }
        r.tightest = f
            .slot("tightest")
            .and_then(Expr::as_text)
            .is_some_and(|t| t == "true");
        if let Some(ms) = num("time-limit")? {
            r.time_limit = Duration::from_millis(ms.max(0) as u64);
        }
        if let Some(k) = num("lookahead")? {
            r.lookahead = k.max(0) as usize;
        }
        if let Some(a) = num("attempts")? {
            r.attempts = a.clamp(1, 1_000) as u32;
        }
        if let Some(d) = f.slot("discsp").and_then(Expr::as_text) {
            r.discsp = DisCspMode::from_name(d)
                .ok_or_else(|| format!(":discsp {d:?} is not off, final or each-step"))?;
        }
        if let Some(d) = f.slot("discsp-strategy").and_then(Expr::as_text) {
            r.awcs = match d {
                "awcs" => true,
                "bounds" => false,
                other => return Err(format!(":discsp-strategy {other:?} is not awcs or bounds")),
            };
        }
        if let Some(ms) = num("improve")? {
            r.improve = Duration::from_millis(ms.max(0) as u64);
        }
        if let Some(d) = f.slot("search").and_then(Expr::as_text) {
            r.in_charge = match d {
                "in-charge" => true,
                "delegator" => false,
                other => return Err(format!(":search {other:?} is not in-charge or delegator")),
            };
        }
        if let Some(d) = f.slot("order").and_then(Expr::as_text) {
            r.steer = match d {
                "chains" => true,
                "bids" => false,
                other => return Err(format!(":order {other:?} is not chains or bids")),
            };
        }
        Ok(r)
    }
}

/// When a delegator has the platforms' DisCSP nodes check the constraint network.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DisCspMode {
    /// Never: the delegator's own temporal network decides alone.
    Off,
    /// Once per allocation found, before it is delegated.
    Final,
    /// After every allocation step too (before each auction), as the thesis does: the
    /// distributed check must agree with the delegator's temporal network every time.
    EachStep,
}

impl DisCspMode {
    pub fn name(self) -> &'static str {
        match self {
            DisCspMode::Off => "off",
            DisCspMode::Final => "final",
            DisCspMode::EachStep => "each-step",
        }
    }

    pub fn from_name(s: &str) -> Option<DisCspMode> {
        [DisCspMode::Off, DisCspMode::Final, DisCspMode::EachStep]
            .into_iter()
            .find(|m| m.name() == s)
    }
}

/// What follows a DisCSP check.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum AfterCheck {
    /// Delegate the allocation on offer.
    Delegate,
    /// Go on searching (the check came after an allocation step).
    Search,
}

/// One node of an allocation, as the messages carry it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Entry {
    pub node: String,
    pub platform: String,
    pub start: i64,
    pub end: i64,
}

impl Entry {
    fn to_expr(&self) -> Expr {
        Expr::list([
            Expr::word("node"),
            Expr::word(":name"),
            Expr::word(self.node.clone()),
            Expr::word(":platform"),
            Expr::word(self.platform.clone()),
            Expr::word(":start"),
            Expr::Num(self.start.to_string()),
            Expr::word(":end"),
            Expr::Num(self.end.to_string()),
        ])
    }

    fn from_expr(e: &Expr) -> Result<Entry, String> {
        let f = e
            .frame()
            .filter(|f| f.is("node"))
            .ok_or("an allocation entry is not (node ...)")?;
        let text = |s: &str| {
            f.slot(s)
                .and_then(Expr::as_text)
                .map(str::to_string)
                .ok_or_else(|| format!("an allocation entry lacks :{s}"))
        };
        let num = |s: &str| -> Result<i64, String> {
            text(s)?
                .parse()
                .map_err(|_| format!("an allocation entry's :{s} is not an integer"))
        };
        Ok(Entry {
            node: text("name")?,
            platform: text("platform")?,
            start: num("start")?,
            end: num("end")?,
        })
    }
}

fn entries_expr(entries: &[Entry]) -> Expr {
    let mut v = vec![Expr::word("sequence")];
    v.extend(entries.iter().map(Entry::to_expr));
    Expr::List(v)
}

fn read_entries(e: &Expr) -> Result<Vec<Entry>, String> {
    let l = e
        .as_list()
        .filter(|l| l.first().is_some_and(|h| h.is_word("sequence")))
        .ok_or("an allocation is not (sequence ...)")?;
    l.iter().skip(1).map(Entry::from_expr).collect()
}

/// What a delegator reports.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AllocationResult {
    pub allocated: bool,
    /// The search was exhaustive (false: the time limit stopped it).
    pub complete: bool,
    pub makespan: Option<i64>,
    pub tightest_proven: Option<bool>,
    /// Every node, in depth-first order.
    pub nodes: Vec<Entry>,
    pub counters: Counters,
    /// Capability lookups (DF searches) made.
    pub lookups: u64,
    /// Allocations offered to the platforms (more than one when a delegation was refused
    /// or not approved).
    pub delegations: u64,
    /// Distributed consistency checks (DisCSP) of allocations and steps.
    pub discsp_checks: u64,
    /// How many of them ran AWCS.
    pub awcs_invocations: u64,
    /// Bids taken from the job's memory of earlier answers instead of asked again.
    pub cached_bids: u64,
}

impl AllocationResult {
    fn to_expr(&self) -> Expr {
        let c = &self.counters;
        let mut v = vec![
            Expr::word("allocation"),
            Expr::word(":allocated"),
            Expr::word(self.allocated.to_string()),
            Expr::word(":complete"),
            Expr::word(self.complete.to_string()),
        ];
        if let Some(m) = self.makespan {
            v.extend([Expr::word(":makespan"), Expr::Num(m.to_string())]);
        }
        if let Some(p) = self.tightest_proven {
            v.extend([Expr::word(":tightest-proven"), Expr::word(p.to_string())]);
        }
        for (k, n) in [
            ("auctions", c.auctions),
            ("tries", c.tries),
            ("checks", c.checks),
            ("undos", c.undos),
            ("backjumps", c.backjumps),
            ("energy-cuts", c.energy_cuts),
            ("dominance-cuts", c.dominance_cuts),
            ("subtree-delegations", c.subtree_delegations),
            ("activations", c.activations),
            ("lookups", self.lookups),
            ("delegations", self.delegations),
            ("discsp-checks", self.discsp_checks),
            ("awcs-invocations", self.awcs_invocations),
            ("cached-bids", self.cached_bids),
        ] {
            v.extend([Expr::word(format!(":{k}")), Expr::Num(n.to_string())]);
        }
        v.extend([Expr::word(":nodes"), entries_expr(&self.nodes)]);
        Expr::List(v)
    }

    /// Reads a delegator's `inform` content.
    pub fn read(content_text: &str) -> Result<AllocationResult, String> {
        let terms = content::terms(content_text).map_err(|e| e.to_string())?;
        let items = terms
            .first()
            .and_then(Expr::as_list)
            .ok_or("no (result ...) term")?;
        let f = items
            .last()
            .and_then(Expr::frame)
            .filter(|f| f.is("allocation"))
            .ok_or("no (allocation ...) in the result")?;
        let flag = |s: &str| f.slot(s).and_then(Expr::as_text).map(|t| t == "true");
        let num = |s: &str| {
            f.slot(s)
                .and_then(Expr::as_text)
                .and_then(|t| t.parse::<i64>().ok())
        };
        let count = |s: &str| num(s).unwrap_or(0).max(0) as u64;
        Ok(AllocationResult {
            allocated: flag("allocated").ok_or(":allocated is missing")?,
            complete: flag("complete").unwrap_or(false),
            makespan: num("makespan"),
            tightest_proven: flag("tightest-proven"),
            nodes: match f.slot("nodes") {
                Some(e) => read_entries(e)?,
                None => Vec::new(),
            },
            counters: Counters {
                auctions: count("auctions"),
                tries: count("tries"),
                checks: count("checks"),
                undos: count("undos"),
                backjumps: count("backjumps"),
                energy_cuts: count("energy-cuts"),
                dominance_cuts: count("dominance-cuts"),
                subtree_delegations: count("subtree-delegations"),
                activations: count("activations"),
            },
            lookups: count("lookups"),
            delegations: count("delegations"),
            discsp_checks: count("discsp-checks"),
            awcs_invocations: count("awcs-invocations"),
            cached_bids: count("cached-bids"),
        })
    }
}

/// Decides whether the delegator accepts an allocation the platforms proposed: `Err(reason)`
/// rejects it, and the search goes on to the next one.
pub type Approval = Box<dyn Fn(&[Entry]) -> Result<(), String>>;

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
    /// The platforms' DisCSP nodes check the allocation (the check's conversation, and the
    /// earliest schedule the search computed, which the check must reproduce).
    Checking {
        conversation: String,
        schedule: Vec<i64>,
        after: AfterCheck,
    },
    /// The allocation is offered to the platforms.
    Delegating,
    /// Waiting for the platform in charge of a subtree to allocate it (or its next
    /// allocation, after an activation).
    Subtree(usize),
    /// A subtree job that answered: its search waits for an activation or a release.
    Idle,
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
    /// The anytime improvement's walk over neighbourhoods, once it runs, and whether the
    /// current search is one of them.
    walk: Option<WindowWalk>,
    window_search: bool,
    /// With `:tightest`: when the neighbourhoods give way to the probes, and whether they
    /// have.
    windows_until: Option<Instant>,
    windows_done: bool,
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
/// this platform (see [`crate::subtree`]).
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
    fn new(opening: &AclMessage, request: AllocateRequest, tst: Node, search: SearchCell) -> Job {
        Job {
            cid: opening.conversation_id.clone().unwrap_or_default(),
            initiator: opening.sender_name().to_string(),
            request,
            tst,
            search: Some(search),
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
            walk: None,
            window_search: false,
            windows_until: None,
            windows_done: false,
        }
    }
}

/// What the tightening plan knows (see [`crate::allocate::TighteningPlan`]).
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
/// [`crate::allocate::next_bound`]).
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
}

enum Item {
    Book(Entry),
    Delegate { root: String, tst: String },
}

/// A platform's delegation agent (or the operator's).
pub struct DelegationAgent {
    team: Arc<Team>,
    /// This platform's name (`None`: the operator, who only delegates).
    platform: Option<String>,
    approval: Approval,
    jobs: HashMap<u64, Job>,
    delegated: HashMap<u64, Delegated>,
    memories: HashMap<String, Memory>,
    next_id: u64,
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
    /// The delegation agent of `platform` (`None` for an operator station), whose searches
    /// use `team` as their model of the platforms.
    pub fn new(team: Arc<Team>, platform: Option<String>) -> Self {
        DelegationAgent {
            team,
            platform,
            approval: accept_all(),
            jobs: HashMap::new(),
            delegated: HashMap::new(),
            memories: HashMap::new(),
            next_id: 0,
        }
    }

    /// With this approval policy for allocations it delegates.
    pub fn with_approval(mut self, approval: Approval) -> Self {
        self.approval = approval;
        self
    }

    fn id(&mut self) -> u64 {
        self.next_id += 1;
        self.next_id
    }

    fn aid(ctx: &AgentContext<Self>, name: &str) -> AgentId {
        AgentId::new(ctx.platform().full_name(name))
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

// ---------------------------------------------------------------------------------------
// The delegator.

impl DelegationAgent {
    fn start_job(
        &mut self,
        ctx: &mut AgentContext<Self>,
        opening: &AclMessage,
        request: AllocateRequest,
    ) -> Reply {
        let tst = match rade_tst::parse(&request.tst) {
            Ok(t) => t,
            Err(e) => {
                return Reply::Refuse(content::reason(
                    None,
                    "unrecognised-value",
                    Some(&format!("the TST: {e}")),
                ))
            }
        };
        let mut strategies: Vec<AuctionStrategy> = match request.strategy {
            Some(s) => vec![s],
            None => AuctionStrategy::ALL.to_vec(),
        };
        let first = strategies.remove(0);
        let settings = settings_of(&request, first, request.time_limit);
        let dist = self.distribution(&request);
        let search = match new_search(&self.team, &tst, settings, dist) {
            Ok(s) => s,
            Err(SearchError::Structure(why)) => {
                // Refuted before any search: nothing can be allocated.
                let result = AllocationResult {
                    allocated: false,
                    complete: true,
                    makespan: None,
                    tightest_proven: request.tightest.then_some(true),
                    nodes: Vec::new(),
                    counters: Counters::default(),
                    lookups: 0,
                    delegations: 0,
                    discsp_checks: 0,
                    awcs_invocations: 0,
                    cached_bids: 0,
                };
                tracing::info!(agent = %ctx.aid(), "the TST is refuted by its structure: {why}");
                return Reply::Inform(content::result(
                    &content::action(ctx.aid(), request.to_act()),
                    result.to_expr(),
                ));
            }
            Err(e) => {
                return Reply::Refuse(content::reason(
                    None,
                    "unrecognised-value",
                    Some(&e.to_string()),
                ))
            }
        };
        let id = self.id();
        let mut job = Job::new(opening, request, tst, search);
        job.strategies = strategies;
        self.jobs.insert(id, job);
        ctx.schedule(Duration::ZERO, id);
        Reply::Agree
    }

    /// Runs job `id` until it waits for a message or is over.
    fn advance(&mut self, id: u64, ctx: &mut AgentContext<Self>) {
        loop {
            let Some(job) = self.jobs.get_mut(&id) else {
                return;
            };
            if !matches!(job.phase, Phase::Searching) {
                return;
            }
            let Some(search) = job.search.as_mut() else {
                return;
            };
            let step = search.with_dependent_mut(|_, s| s.step());
            let released = search.with_dependent_mut(|_, s| s.take_released());
            if !released.is_empty() {
                let handles: Vec<(usize, u64)> = search.with_dependent(|o, _| {
                    let mut remote = o.remote.borrow_mut();
                    released
                        .iter()
                        .filter_map(|(j, _)| remote.remove(j))
                        .collect()
                });
                for (p, h) in handles {
                    send_release(ctx, &self.team, p, h);
                }
            }
            match step {
                Step::NeedAuction { node, candidates } => {
                    if job.request.discsp == DisCspMode::EachStep && node > 0 {
                        let version = search
                            .with_dependent(|_, s| (s.counters.tries, s.counters.undos, node));
                        if job.checked != Some(version) {
                            job.checked = Some(version);
                            let platform_of = search.with_dependent(|_, s| s.allocated());
                            self.start_discsp(id, &platform_of, AfterCheck::Search, ctx);
                            return;
                        }
                    }
                    let (kind, name) = search.with_dependent(|o, s| {
                        (
                            o.model.capability(s.order()[node]),
                            s.order()[node].name.clone(),
                        )
                    });
                    let Some(capable) = job.capabilities.get(&kind).cloned() else {
                        job.phase = Phase::LookingUp(kind.clone());
                        job.lookups += 1;
                        let df = df_aid(ctx.platform());
                        let template = DfAgentDescription {
                            services: vec![ServiceDescription {
                                service_type: Some(kind.clone()),
                                ..Default::default()
                            }],
                            ..Default::default()
                        };
                        if let Err(e) = ctx.initiate(
                            Protocol::Request,
                            client::search(&df, &template, None),
                            Lookup { job: id, kind },
                        ) {
                            self.fail_job(id, ctx, &format!("capability lookup: {e}"));
                        }
                        return;
                    };
                    let asked: Vec<usize> = candidates
                        .into_iter()
                        .filter(|p| capable.contains(p))
                        .collect();
                    if asked.is_empty() {
                        search.with_dependent_mut(|_, s| s.supply_auction(Vec::new()));
                        continue;
                    }
                    let mut out = Vec::new();
                    let mut keys = HashMap::new();
                    let mut known = HashMap::new();
                    search.with_dependent(|o, s| {
                        for &p in &asked {
                            let b = s.bid_context(p, node);
                            let key = (node, p, b.earliest, b.free, history_hash(&b.history));
                            keys.insert(p, key);
                            if let Some(bid) = job.bids.get(&key) {
                                known.insert(p, Some(*bid));
                                continue;
                            }
                            // Messages between platforms pass the other's interface; a
                            // platform asks its own resource agent directly.
                            let bidder = o.model.name(p);
                            let to = if self.platform.as_deref() == Some(bidder) {
                                Self::aid(ctx, &names::resource(bidder))
                            } else {
                                Self::aid(ctx, &names::interface(bidder))
                            };
                            out.push((
                                p,
                                request(
                                    &to,
                                    what_if_bid_act(&name, b.earliest, b.free, &b.history),
                                ),
                            ));
                        }
                    });
                    job.cached_bids += known.len() as u64;
                    if out.is_empty() {
                        // Every bidder answered this before: no conversation needed.
                        rank_and_supply(search, node, &asked, &known);
                        continue;
                    }
                    job.phase = Phase::Bidding(Auction {
                        keys,
                        node,
                        asked: asked.clone(),
                        answers: known,
                    });
                    for (p, msg) in out {
                        if let Err(e) = ctx.initiate(
                            Protocol::Request,
                            msg,
                            Bid {
                                job: id,
                                platform: p,
                            },
                        ) {
                            tracing::warn!(agent = %ctx.aid(), "bid request: {e}");
                            self.bid_answered(id, p, None, ctx);
                        }
                    }
                    return;
                }
                Step::NeedSubtree {
                    node,
                    platform,
                    activation,
                } => {
                    self.ask_subtree(id, node, platform, activation, ctx);
                    return;
                }
                Step::Done(outcome) => {
                    self.search_done(id, outcome, ctx);
                    if !self
                        .jobs
                        .get(&id)
                        .is_some_and(|j| matches!(j.phase, Phase::Searching))
                    {
                        return;
                    }
                }
            }
        }
    }

    fn capabilities_found(
        &mut self,
        id: u64,
        kind: &str,
        found: Result<Vec<String>, String>,
        ctx: &mut AgentContext<Self>,
    ) {
        let Some(job) = self.jobs.get_mut(&id) else {
            return;
        };
        if !matches!(&job.phase, Phase::LookingUp(k) if k == kind) {
            return;
        }
        match found {
            Err(why) => self.fail_job(id, ctx, &format!("capability lookup of {kind}: {why}")),
            Ok(platforms) => {
                let team = &self.team;
                let idx: Vec<usize> = (0..team.platforms())
                    .filter(|&p| platforms.iter().any(|n| n == team.name(p)))
                    .collect();
                job.capabilities.insert(kind.to_string(), idx);
                job.phase = Phase::Searching;
                // The search still waits for this auction: step() names it again.
                self.advance(id, ctx);
            }
        }
    }

    fn bid_answered(
        &mut self,
        id: u64,
        platform: usize,
        bid: Option<(i64, i64, i64)>,
        ctx: &mut AgentContext<Self>,
    ) {
        let Some(job) = self.jobs.get_mut(&id) else {
            return;
        };
        let Phase::Bidding(a) = &mut job.phase else {
            return;
        };
        if !a.asked.contains(&platform) || a.answers.contains_key(&platform) {
            return;
        }
        a.answers.insert(platform, bid);
        if let (Some(b), Some(key)) = (bid, a.keys.get(&platform)) {
            if job.bids.len() < BID_CACHE {
                job.bids.insert(*key, b);
            }
        }
        if a.answers.len() < a.asked.len() {
            return;
        }
        let (node, asked, answers) = (a.node, a.asked.clone(), std::mem::take(&mut a.answers));
        let Some(search) = job.search.as_mut() else {
            return;
        };
        rank_and_supply(search, node, &asked, &answers);
        job.phase = Phase::Searching;
        self.advance(id, ctx);
    }

    /// A search of job `id` ended: go on with the portfolio, tighten, or delegate.
    fn search_done(&mut self, id: u64, outcome: Outcome, ctx: &mut AgentContext<Self>) {
        let team = self.team.clone();
        let Some(job) = self.jobs.get_mut(&id) else {
            return;
        };
        if job.sub.is_some() {
            self.subjob_done(id, outcome, ctx);
            return;
        }
        let Some(mut current) = job.search.take() else {
            return;
        };
        let c = current.with_dependent(|_, s| s.counters);
        job.counters.add(&c);
        // A neighbourhood's search, resumed after a refused delegation, runs out of its
        // neighbourhood, not of allocations: its failure proves nothing.
        let narrowed = job.resumed && current.with_dependent(|_, s| !s.fixed().is_empty());
        // Counted once: a resumed search counts anew.
        current.with_dependent_mut(|_, s| s.counters = Counters::default());
        let retired = match &outcome {
            Outcome::Allocated { makespan, .. }
                if job.best.as_ref().is_none_or(|(m, _)| makespan < m) =>
            {
                job.best.replace((*makespan, current)).map(|(_, old)| old)
            }
            _ => Some(current),
        };
        if let Some(old) = retired {
            retire(ctx, &team, &old);
        }
        let left = job.request.time_limit.saturating_sub(job.started.elapsed());
        let dist = me_of(&team, &self.platform, &job.request);
        let fresh = |job: &Job, strategy: AuctionStrategy, bound: Option<i64>| {
            let mut st = settings_of(&job.request, strategy, left);
            st.bound = bound;
            new_search(&team, &job.tst, st, dist)
        };
        if !job.resumed {
            // The portfolio: without a bound every strategy runs and the best allocation
            // wins; with one, the first complete answer decides (every strategy's search is
            // complete; they differ only in the order they try candidates).
            let decided = job.request.bound.is_some() && !matches!(outcome, Outcome::Stopped);
            if !job.tightening && !decided && !job.strategies.is_empty() {
                let s = job.strategies.remove(0);
                match fresh(job, s, job.request.bound) {
                    Ok(next) => {
                        job.search = Some(next);
                        return;
                    }
                    Err(e) => tracing::error!(agent = %ctx.aid(), "search: {e}"),
                }
            }
            // The anytime improvement searches neighbourhoods within its own budget.
            let improving = !job.request.tightest
                && job.request.bound.is_none()
                && !job.request.improve.is_zero();
            if (job.request.tightest || improving) && job.best.is_some() {
                let deadline = if improving {
                    *job.improve_until
                        .get_or_insert_with(|| Instant::now() + job.request.improve)
                } else {
                    job.started + job.request.time_limit
                };
                // With `:tightest`, neighbourhoods first (a tighter start for the probes),
                // as `TighteningPlan::windows` alone.
                let windows = if improving {
                    Some(deadline)
                } else if job.windows_done {
                    None
                } else {
                    let budget = crate::allocate::TighteningPlan::default()
                        .windows
                        .min(job.request.time_limit / 4);
                    Some(
                        (*job
                            .windows_until
                            .get_or_insert_with(|| Instant::now() + budget))
                        .min(deadline),
                    )
                };
                let next = match windows {
                    Some(until) if self.next_window(id, &outcome, until, ctx) => true,
                    _ if improving => false,
                    _ => {
                        if let Some(job) = self.jobs.get_mut(&id) {
                            job.windows_done = true;
                        }
                        self.next_probe(id, &outcome, deadline, ctx)
                    }
                };
                if next {
                    return;
                }
            }
        }
        let Some(job) = self.jobs.get_mut(&id) else {
            return;
        };
        if job.request.tightest && job.proven.is_none() {
            job.proven = Some(matches!(outcome, Outcome::Infeasible) && job.best.is_none());
        }
        match job.best.take() {
            Some((_, best)) => {
                job.search = Some(best);
                self.delegate_current(id, ctx);
            }
            None => {
                let result = AllocationResult {
                    allocated: false,
                    complete: !matches!(outcome, Outcome::Stopped) && !narrowed,
                    makespan: None,
                    tightest_proven: job.request.tightest.then(|| job.proven.unwrap_or(false)),
                    nodes: Vec::new(),
                    counters: job.counters,
                    lookups: job.lookups,
                    delegations: job.delegations,
                    discsp_checks: job.discsp_checks,
                    awcs_invocations: job.awcs_invocations,
                    cached_bids: job.cached_bids,
                };
                self.finish_job(id, ctx, result);
            }
        }
    }

    /// The tightening plan of [`crate::allocate::TighteningPlan`], by agents: learns from the
    /// search that just ended (if it was a probe) and starts the next probe. False when the
    /// plan is over (proven, out of time, or the last search gave up).
    fn next_probe(
        &mut self,
        id: u64,
        outcome: &Outcome,
        deadline: Instant,
        ctx: &mut AgentContext<Self>,
    ) -> bool {
        const KS: [Option<u32>; 5] = [Some(0), Some(1), Some(2), Some(3), None];
        let team = self.team.clone();
        let mut plan = crate::allocate::TighteningPlan::default();
        // Every auction here is a conversation, several times the cost of one computed
        // alone: give each probe correspondingly longer.
        plan.slice *= 4;
        let Some(job) = self.jobs.get_mut(&id) else {
            return false;
        };
        let Some(hi) = job.best.as_ref().map(|(m, _)| *m) else {
            return false;
        };
        if job.tighten.is_none() {
            let floor = new_search(
                &team,
                &job.tst,
                Settings {
                    bound: None,
                    ..settings_of(&job.request, AuctionStrategy::Makespan, Duration::ZERO)
                },
                None,
            )
            .map(|s| s.with_dependent(|_, s| s.lower_bound()) - 1)
            .unwrap_or(i64::MIN);
            job.tightening = true;
            job.tighten = Some(Tighten {
                floor,
                stuck: i64::MIN,
                step: 0,
                current: None,
            });
        }
        let Some(t) = job.tighten.as_mut() else {
            return false;
        };
        let mut retry = None;
        if let Some(p) = t.current.take() {
            match (outcome, p.last) {
                (Outcome::Allocated { .. }, _) => {}
                (Outcome::Infeasible, _) => {
                    t.floor = t.floor.max(p.bound);
                    t.step = ((hi - 1 - t.floor) / 2).max(1);
                }
                (Outcome::Stopped, true) => return false,
                (Outcome::Stopped, false) => {
                    if p.k + 1 < KS.len() && Instant::now() < p.until {
                        retry = Some(Probe { k: p.k + 1, ..p });
                    } else {
                        t.stuck = t.stuck.max(p.bound);
                        t.step = (t.step / 2).max(1);
                    }
                }
            }
        }
        loop {
            if t.floor >= hi - 1 {
                job.proven = Some(true);
                return false;
            }
            let now = Instant::now();
            if now >= deadline {
                return false;
            }
            let probe = match retry.take() {
                Some(p) => p,
                None => {
                    if t.step == 0 {
                        t.step = (hi / 16).max(1);
                    }
                    let (bound, last) = crate::allocate::next_bound(hi, t.floor, t.stuck, t.step);
                    Probe {
                        bound,
                        last,
                        k: if last { KS.len() - 1 } else { 0 },
                        until: if last {
                            deadline
                        } else {
                            (now + plan.slice).min(deadline)
                        },
                    }
                }
            };
            let settings = Settings {
                bound: Some(probe.bound),
                discrepancies: KS[probe.k],
                ..settings_of(
                    &job.request,
                    if probe.last { plan.proof } else { plan.probe },
                    probe.until.saturating_duration_since(now),
                )
            };
            let dist = me_of(&team, &self.platform, &job.request);
            match new_search(&team, &job.tst, settings, dist) {
                Ok(next) => {
                    job.search = Some(next);
                    t.current = Some(probe);
                    return true;
                }
                // The structure alone refutes the bound.
                Err(SearchError::Structure(_)) => {
                    t.floor = t.floor.max(probe.bound);
                    t.step = ((hi - 1 - t.floor) / 2).max(1);
                }
                Err(e) => {
                    tracing::error!(agent = %ctx.aid(), "search: {e}");
                    return false;
                }
            }
        }
    }

    /// The anytime improvement by agents ([`Windows`]): learns from the neighbourhood search
    /// that just ended, if it was one, and starts the next. False when the budget is spent.
    fn next_window(
        &mut self,
        id: u64,
        outcome: &Outcome,
        deadline: Instant,
        ctx: &mut AgentContext<Self>,
    ) -> bool {
        let team = self.team.clone();
        let plan = Windows::default();
        let Some(job) = self.jobs.get_mut(&id) else {
            return false;
        };
        let dist = me_of(&team, &self.platform, &job.request);
        if job.window_search {
            if let Some(w) = job.walk.as_mut() {
                w.found(outcome);
            }
        }
        job.window_search = false;
        let now = Instant::now();
        if now >= deadline {
            return false;
        }
        let Some((hi, nodes)) = job.best.as_ref().and_then(|(m, c)| {
            c.with_dependent(|_, s| match s.outcome() {
                Some(Outcome::Allocated { nodes, .. }) => Some((*m, nodes.clone())),
                _ => None,
            })
        }) else {
            return false;
        };
        let walk = job
            .walk
            .get_or_insert_with(|| WindowWalk::new(&job.tst, plan.width));
        let Some(fixed) = walk.next(&nodes) else {
            return false;
        };
        // The same slice as alone: measured, longer slices by agents did worse (C4-P4: 235
        // with 50 ms, 244 with 100 ms, 265 with 200 ms in a 1 s budget), since most
        // neighbourhoods that yield anything yield fast.
        let settings = Settings {
            bound: Some(hi - 1),
            discrepancies: None,
            ..settings_of(&job.request, plan.strategy, plan.slice.min(deadline - now))
        };
        match new_search(&team, &job.tst, settings, dist) {
            Ok(mut cell) => {
                cell.with_dependent_mut(|_, s| s.fix(fixed));
                job.search = Some(cell);
                job.window_search = true;
                true
            }
            Err(SearchError::Structure(_)) => false,
            Err(e) => {
                tracing::error!(agent = %ctx.aid(), "search: {e}");
                false
            }
        }
    }

    /// Offers the current search's allocation to the platform allocated the root.
    fn delegate_current(&mut self, id: u64, ctx: &mut AgentContext<Self>) {
        let team = self.team.clone();
        let Some(job) = self.jobs.get_mut(&id) else {
            return;
        };
        let nodes = job.search.as_ref().and_then(|c| {
            c.with_dependent(|_, s| match s.outcome() {
                Some(Outcome::Allocated { nodes, .. }) => Some(nodes.clone()),
                _ => None,
            })
        });
        let Some(nodes) = nodes else {
            self.fail_job(id, ctx, "no allocation to delegate");
            return;
        };
        let entries: Vec<Entry> = nodes
            .iter()
            .map(|a| Entry {
                node: a.node.clone(),
                platform: team.name(a.platform).to_string(),
                start: a.start,
                end: a.end,
            })
            .collect();
        if entries.is_empty() {
            self.fail_job(id, ctx, "an empty allocation");
            return;
        }
        job.offered = entries;
        if job.request.discsp != DisCspMode::Off {
            let platform_of: Vec<Option<usize>> = nodes.iter().map(|a| Some(a.platform)).collect();
            self.start_discsp(id, &platform_of, AfterCheck::Delegate, ctx);
            return;
        }
        self.send_cfp(id, ctx);
    }

    /// Starts a DisCSP check of the current search's network: node `i`'s points belong to
    /// `platform_of[i]`'s DisCSP node (a node not allocated yet to its nearest allocated
    /// ancestor's, the delegator responsible for it). The verdict arrives as a message.
    fn start_discsp(
        &mut self,
        id: u64,
        platform_of: &[Option<usize>],
        after: AfterCheck,
        ctx: &mut AgentContext<Self>,
    ) {
        let team = self.team.clone();
        let Some(job) = self.jobs.get_mut(&id) else {
            return;
        };
        let Some(search) = job.search.as_ref() else {
            return;
        };
        let (net, parents) = search.with_dependent(|_, s| (s.network(), s.parents()));
        let owner: Vec<usize> = (0..platform_of.len())
            .map(|mut j| loop {
                if let Some(p) = platform_of[j] {
                    break p;
                }
                match parents[j] {
                    Some(a) => j = a,
                    None => break 0,
                }
            })
            .collect();
        let horizon = net.schedule.iter().copied().max().unwrap_or(0);
        let problem = discsp_problem(&net, &owner, horizon);
        let k = CHECKS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let agent_names: Vec<String> = (0..team.platforms())
            .map(|p| names::discsp(team.name(p), k))
            .collect();
        let report = crate::discsp::Reporter::Message(ctx.aid().clone());
        let deadline = ctx.platform().timeouts().result;
        let started = if job.request.awcs {
            crate::discsp::start_check::<rade_constraints::discsp::Awcs>(
                ctx.platform(),
                problem,
                &agent_names,
                deadline,
                report,
            )
        } else {
            crate::discsp::start_check::<rade_constraints::discsp::Bounds>(
                ctx.platform(),
                problem,
                &agent_names,
                deadline,
                report,
            )
        };
        match started {
            Ok(conversation) => {
                job.discsp_checks += 1;
                if job.request.awcs {
                    job.awcs_invocations += 1;
                }
                job.phase = Phase::Checking {
                    conversation,
                    schedule: net.schedule[1..].to_vec(),
                    after,
                };
            }
            Err(e) => self.fail_job(id, ctx, &format!("the DisCSP check: {e}")),
        }
    }

    /// The DisCSP check's verdict arrived.
    fn checked(&mut self, msg: &AclMessage, ctx: &mut AgentContext<Self>) {
        let cid = msg.conversation_id.as_deref().unwrap_or("");
        let Some((&id, job)) = self.jobs.iter_mut().find(
            |(_, j)| matches!(&j.phase, Phase::Checking { conversation, .. } if conversation == cid),
        ) else {
            tracing::warn!(agent = %ctx.aid(), "a DisCSP report for no check of ours: {cid}");
            return;
        };
        let Phase::Checking {
            schedule, after, ..
        } = std::mem::replace(&mut job.phase, Phase::Delegating)
        else {
            return;
        };
        let verdict = crate::discsp::read_report(msg.content.as_deref().unwrap_or(""));
        let problem = match verdict {
            Err(e) => Some(e),
            Ok(r) => match (r.error, r.consistent) {
                (Some(e), _) => Some(format!("no verdict: {e}")),
                (None, None) => Some("the platforms' constraints are inconsistent".to_string()),
                // Bounds propagation gives the earliest schedule, which must be the
                // delegator's; AWCS gives some solution (verified by node 0).
                (None, Some(s)) if r.strategy == "bounds" && s != schedule => Some(
                    "the platforms' earliest schedule differs from the delegator's".to_string(),
                ),
                (None, Some(_)) => None,
            },
        };
        match (problem, after) {
            (None, AfterCheck::Delegate) => self.send_cfp(id, ctx),
            (None, AfterCheck::Search) => {
                job.phase = Phase::Searching;
                self.advance(id, ctx);
            }
            (Some(why), AfterCheck::Delegate) => {
                tracing::error!(agent = %ctx.aid(), "DisCSP check of job {id}: {why}");
                self.delegation_failed(id, &format!("DisCSP check: {why}"), ctx);
            }
            (Some(why), AfterCheck::Search) => {
                // The delegator's network and the platforms' disagree: a bug, not a choice.
                let why = format!("the DisCSP check after an allocation step disagrees: {why}");
                self.fail_job(id, ctx, &why);
            }
        }
    }

    /// Sends the offered allocation's `cfp` to the platform allocated the root.
    fn send_cfp(&mut self, id: u64, ctx: &mut AgentContext<Self>) {
        let Some(job) = self.jobs.get_mut(&id) else {
            return;
        };
        let Some(root) = job.offered.first().cloned() else {
            self.fail_job(id, ctx, "an empty allocation");
            return;
        };
        let entries = job.offered.clone();
        job.delegations += 1;
        job.phase = Phase::Delegating;
        let to = Self::aid(ctx, &names::interface(&root.platform));
        let act = delegate_act(&job.tst, &entries);
        let cfp = AclMessage::new(Performative::Cfp)
            .with_receiver(to.clone())
            .with_protocol("fipa-contract-net")
            .with_language(content::SL0)
            .with_ontology(ONTOLOGY)
            .with_content(content::content_of([content::action(&to, act)]));
        if let Err(e) = ctx.initiate(Protocol::ContractNet, cfp, TopDelegation { job: id }) {
            self.fail_job(id, ctx, &format!("delegation: {e}"));
        }
    }

    /// The offered allocation was refused, not approved or failed: the next one.
    fn delegation_failed(&mut self, id: u64, why: &str, ctx: &mut AgentContext<Self>) {
        let Some(job) = self.jobs.get_mut(&id) else {
            return;
        };
        if !matches!(job.phase, Phase::Delegating) {
            return;
        }
        tracing::info!(agent = %ctx.aid(), "delegation {} of job {id} failed: {why}", job.delegations);
        if job.delegations >= job.request.attempts as u64 {
            let why = format!(
                "{} allocations were offered and none was taken; the last: {why}",
                job.delegations
            );
            self.fail_job(id, ctx, &why);
            return;
        }
        if let Some(s) = job.search.as_mut() {
            s.with_dependent_mut(|_, s| s.next());
        }
        job.phase = Phase::Searching;
        job.resumed = true;
        if job.request.tightest {
            // The next allocation is not known to be the tightest.
            job.proven = Some(false);
        }
        self.advance(id, ctx);
    }

    fn delegation_done(&mut self, id: u64, ctx: &mut AgentContext<Self>) {
        let Some(job) = self.jobs.get(&id) else {
            return;
        };
        let makespan = job.search.as_ref().and_then(|c| {
            c.with_dependent(|_, s| match s.outcome() {
                Some(Outcome::Allocated { makespan, .. }) => Some(*makespan),
                _ => None,
            })
        });
        let result = AllocationResult {
            allocated: true,
            complete: true,
            makespan,
            tightest_proven: if job.request.tightest {
                Some(job.proven.unwrap_or(false))
            } else {
                None
            },
            nodes: job.offered.clone(),
            counters: job.counters,
            lookups: job.lookups,
            delegations: job.delegations,
            discsp_checks: job.discsp_checks,
            awcs_invocations: job.awcs_invocations,
            cached_bids: job.cached_bids,
        };
        self.finish_job(id, ctx, result);
    }

    fn finish_job(&mut self, id: u64, ctx: &mut AgentContext<Self>, result: AllocationResult) {
        let Some(job) = self.jobs.remove(&id) else {
            return;
        };
        retire_job(ctx, &self.team, &job);
        let action = content::action(ctx.aid(), job.request.to_act());
        let reply = Reply::Inform(content::result(&action, result.to_expr()));
        if let Err(e) = ctx.respond(&job.cid, &job.initiator, reply) {
            tracing::warn!(agent = %ctx.aid(), "cannot answer the allocation request: {e}");
        }
    }

    fn fail_job(&mut self, id: u64, ctx: &mut AgentContext<Self>, why: &str) {
        let Some(job) = self.jobs.remove(&id) else {
            return;
        };
        retire_job(ctx, &self.team, &job);
        let reply = Reply::Failure(content::reason(None, "internal-error", Some(why)));
        if let Err(e) = ctx.respond(&job.cid, &job.initiator, reply) {
            tracing::warn!(agent = %ctx.aid(), "cannot answer the allocation request: {e}");
        }
    }
}

/// Orders the bidders of `node` by the search's strategy and hands the auction's result to
/// the search: marginal cost and earliest finish rank by the bids, the team-aware
/// strategies with the delegator's team model; each bidder's stated duration goes along.
fn rank_and_supply(
    search: &mut SearchCell,
    node: usize,
    asked: &[usize],
    answers: &HashMap<usize, Option<(i64, i64, i64)>>,
) {
    let bids: Vec<(usize, (i64, i64, i64))> = asked
        .iter()
        .filter_map(|p| answers.get(p).copied().flatten().map(|b| (*p, b)))
        .collect();
    let strategy = search.with_dependent(|_, s| s.settings().strategy);
    let ordered: Vec<usize> = match strategy {
        AuctionStrategy::MarginalCost => {
            let mut v: Vec<_> = bids
                .iter()
                .map(|(p, (c, _, e))| ((*c, *e, *p), *p))
                .collect();
            v.sort();
            v.into_iter().map(|(_, p)| p).collect()
        }
        AuctionStrategy::EarliestFinish => {
            let mut v: Vec<_> = bids.iter().map(|(p, (_, _, e))| ((*e, *p), *p)).collect();
            v.sort();
            v.into_iter().map(|(_, p)| p).collect()
        }
        _ => {
            let bidders: Vec<usize> = bids.iter().map(|(p, _)| *p).collect();
            search.with_dependent_mut(|_, s| s.own_bids(node, &bidders))
        }
    };
    let with_durations: Vec<(usize, Option<i64>)> = ordered
        .into_iter()
        .map(|p| {
            let d = bids
                .iter()
                .find(|(q, _)| *q == p)
                .map(|(_, (_, s, e))| e - s);
            (p, d)
        })
        .collect();
    search.with_dependent_mut(|_, s| s.supply_auction(with_durations));
}

fn history_hash(history: &[String]) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    history.hash(&mut h);
    h.finish()
}

/// Numbers the DisCSP checks of this process, for unique agent names.
static CHECKS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// The allocation's constraint network as a distributed CSP: one variable per time point
/// (the origin is fixed at 0, so its edges become domain bounds), owned by the DisCSP node
/// of the platform allocated the point's node, within `[0, horizon]`.
fn discsp_problem(
    net: &crate::allocate::Network,
    platform_of: &[usize],
    horizon: i64,
) -> rade_constraints::discsp::Problem {
    use rade_constraints::{Constraint, Var};
    let mut p = rade_constraints::discsp::Problem::default();
    let mut lo = vec![0i64; net.node_of.len()];
    let mut hi = vec![horizon; net.node_of.len()];
    for e in &net.edges {
        let (f, t) = (e.from.0 as usize, e.to.0 as usize);
        if f == 0 && t != 0 {
            lo[t] = lo[t].max(e.gap);
        } else if t == 0 && f != 0 {
            hi[f] = hi[f].min(-e.gap);
        }
    }
    for k in 1..net.node_of.len() {
        let owner = net.node_of[k]
            .and_then(|j| platform_of.get(j))
            .copied()
            .unwrap_or(0);
        p.var(format!("t{k}"), owner, lo[k], hi[k]);
    }
    for e in &net.edges {
        let (f, t) = (e.from.0 as usize, e.to.0 as usize);
        if f != 0 && t != 0 {
            // t[to] >= t[from] + gap  <=>  t[from] - t[to] <= -gap
            p.constrain(Constraint::difference(
                Var(f as u32 - 1),
                Var(t as u32 - 1),
                -e.gap,
            ));
        }
    }
    p
}

/// `(delegate :tst "<sub-TST>" :allocation (sequence ...))`.
fn delegate_act(tst: &Node, entries: &[Entry]) -> Expr {
    Expr::list([
        Expr::word("delegate"),
        Expr::word(":tst"),
        Expr::string(rade_tst::print(tst)),
        Expr::word(":allocation"),
        entries_expr(entries),
    ])
}

struct Lookup {
    job: u64,
    kind: String,
}

impl InitiatorHandler<DelegationAgent> for Lookup {
    fn handle_inform(
        &mut self,
        a: &mut DelegationAgent,
        m: &AclMessage,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        let found = client::read_descriptions(m.content.as_deref().unwrap_or(""))
            .map_err(|e| e.to_string())
            .map(|ds| {
                ds.iter()
                    .flat_map(|d| d.services.iter())
                    .filter(|s| s.service_type.as_deref() == Some(self.kind.as_str()))
                    .flat_map(|s| s.properties.iter())
                    .filter(|(k, _)| k == "platform")
                    .map(|(_, v)| v.clone())
                    .collect()
            });
        a.capabilities_found(self.job, &self.kind, found, ctx);
    }
    fn handle_no_result(
        &mut self,
        a: &mut DelegationAgent,
        why: &str,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        a.capabilities_found(self.job, &self.kind, Err(why.to_string()), ctx);
    }
}

struct Bid {
    job: u64,
    platform: usize,
}

impl InitiatorHandler<DelegationAgent> for Bid {
    fn handle_inform(
        &mut self,
        a: &mut DelegationAgent,
        m: &AclMessage,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        let bid = read_bid(m.content.as_deref().unwrap_or(""));
        if bid.is_none() {
            tracing::warn!(agent = %ctx.aid(), "an unreadable bid from {}", m.sender_name());
        }
        a.bid_answered(self.job, self.platform, bid, ctx);
    }
    fn handle_no_result(
        &mut self,
        a: &mut DelegationAgent,
        _: &str,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        a.bid_answered(self.job, self.platform, None, ctx);
    }
}

/// The delegator's Contract Net with the platform allocated the root.
struct TopDelegation {
    job: u64,
}

impl InitiatorHandler<DelegationAgent> for TopDelegation {
    fn decide(
        &mut self,
        a: &mut DelegationAgent,
        proposals: &[AclMessage],
        ctx: &mut AgentContext<DelegationAgent>,
    ) -> Vec<Decision> {
        let Some(p) = proposals.first() else {
            return Vec::new();
        };
        let proposed = read_proposal(p.content.as_deref().unwrap_or(""));
        let verdict = match (&proposed, a.jobs.get(&self.job)) {
            (Err(e), _) => Err(format!("an unreadable proposal: {e}")),
            (_, None) => Err("the job is over".to_string()),
            (Ok(entries), Some(job)) => {
                if !same_allocation(entries, &job.offered) {
                    Err("the proposal is not the allocation offered".to_string())
                } else {
                    (a.approval)(entries)
                }
            }
        };
        match verdict {
            Ok(()) => vec![Decision::Accept(None)],
            Err(why) => {
                a.delegation_failed(self.job, &format!("not approved: {why}"), ctx);
                vec![Decision::Reject(Some(content::reason(
                    None,
                    "not-approved",
                    Some(&why),
                )))]
            }
        }
    }
    fn handle_inform(
        &mut self,
        a: &mut DelegationAgent,
        _: &AclMessage,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        a.delegation_done(self.job, ctx);
    }
    fn handle_no_result(
        &mut self,
        a: &mut DelegationAgent,
        why: &str,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        a.delegation_failed(self.job, why, ctx);
    }
}

fn same_allocation(a: &[Entry], b: &[Entry]) -> bool {
    let mut a: Vec<&Entry> = a.iter().collect();
    let mut b: Vec<&Entry> = b.iter().collect();
    a.sort_by(|x, y| x.node.cmp(&y.node));
    b.sort_by(|x, y| x.node.cmp(&y.node));
    a == b
}

/// `((allocated (sequence (node ...) ...)))`.
fn proposal_content(entries: &[Entry]) -> String {
    content::content_of([Expr::list([Expr::word("allocated"), entries_expr(entries)])])
}

fn read_proposal(text: &str) -> Result<Vec<Entry>, String> {
    let terms = content::terms(text).map_err(|e| e.to_string())?;
    let l = terms
        .first()
        .and_then(Expr::as_list)
        .filter(|l| l.first().is_some_and(|h| h.is_word("allocated")))
        .ok_or("not (allocated ...)")?;
    read_entries(l.get(1).ok_or("(allocated) without entries")?)
}

// ---------------------------------------------------------------------------------------
// The delegatee.

impl DelegationAgent {
    /// A `cfp` `(delegate ...)`: plan the bookings and sub-delegations of the sub-TST.
    fn take_cfp(&mut self, ctx: &mut AgentContext<Self>, cfp: &AclMessage) -> Reply {
        let Some(me) = self.platform.clone() else {
            return Reply::Refuse(content::reason(
                None,
                "unsupported-function",
                Some("an operator station takes no tasks"),
            ));
        };
        let (action, act) = match content::read_request(cfp.content.as_deref().unwrap_or("")) {
            Ok(x) => x,
            Err(why) => return Reply::NotUnderstood(why),
        };
        let parsed = (|| -> Result<(Node, Vec<Entry>), String> {
            let f = act
                .frame()
                .filter(|f| f.is("delegate"))
                .ok_or("not a (delegate ...) act")?;
            let text = f
                .slot("tst")
                .and_then(Expr::as_text)
                .ok_or(":tst is missing")?;
            let tst = rade_tst::parse(text).map_err(|e| format!("the sub-TST: {e}"))?;
            let entries = read_entries(f.slot("allocation").ok_or(":allocation is missing")?)?;
            Ok((tst, entries))
        })();
        let (tst, entries) = match parsed {
            Ok(x) => x,
            Err(why) => {
                return Reply::Refuse(content::reason(
                    Some(&action),
                    "unrecognised-value",
                    Some(&why),
                ))
            }
        };
        let by_name: HashMap<&str, &Entry> = entries.iter().map(|e| (e.node.as_str(), e)).collect();
        // Walk the sub-TST depth-first: own nodes are booked, a child on another platform is
        // delegated with its whole sub-TST.
        let mut items = Vec::new();
        let mut stack: Vec<&Node> = vec![&tst];
        while let Some(n) = stack.pop() {
            let Some(e) = by_name.get(n.name.as_str()) else {
                return Reply::Refuse(content::reason(
                    Some(&action),
                    "unrecognised-value",
                    Some(&format!("the allocation has no entry for {}", n.name)),
                ));
            };
            if e.platform != me {
                if n.name == tst.name {
                    return Reply::Refuse(content::reason(
                        Some(&action),
                        "unrecognised-value",
                        Some(&format!(
                            "{} is allocated to {}, not to {me}",
                            n.name, e.platform
                        )),
                    ));
                }
                items.push(Item::Delegate {
                    root: n.name.clone(),
                    tst: rade_tst::print(n),
                });
                continue;
            }
            items.push(Item::Book((*e).clone()));
            for c in n.children().into_iter().rev() {
                stack.push(c);
            }
        }
        let id = self.id();
        self.delegated.insert(
            id,
            Delegated {
                cid: cfp.conversation_id.clone().unwrap_or_default(),
                initiator: cfp.sender_name().to_string(),
                entries,
                items,
                next: 0,
                proposed: Vec::new(),
                booked: Vec::new(),
                children: Vec::new(),
                outstanding: 0,
                failed: None,
                accepted: false,
            },
        );
        self.work(id, ctx);
        Reply::Later
    }

    /// Does the next item of delegation `id`, or proposes when all are done.
    fn work(&mut self, id: u64, ctx: &mut AgentContext<Self>) {
        let me = self.platform.clone().unwrap_or_default();
        let Some(d) = self.delegated.get_mut(&id) else {
            return;
        };
        if let Some(why) = d.failed.clone() {
            self.abandon(id, ctx, &why);
            return;
        }
        let Some(item) = d.items.get(d.next) else {
            let reply = Reply::Propose(proposal_content(&d.proposed));
            let (cid, initiator) = (d.cid.clone(), d.initiator.clone());
            if let Err(e) = ctx.respond(&cid, &initiator, reply) {
                tracing::warn!(agent = %ctx.aid(), "cannot propose: {e}");
                self.abandon(id, ctx, "the delegator's conversation is over");
            }
            return;
        };
        d.next += 1;
        match item {
            Item::Book(e) => {
                let to = Self::aid(ctx, &names::resource(&me));
                let msg = request(&to, book_act(&e.node, e.start, e.end));
                let e = e.clone();
                if let Err(err) = ctx.initiate(Protocol::Request, msg, Booked { id, entry: e }) {
                    self.item_failed(id, ctx, &format!("booking: {err}"));
                }
            }
            Item::Delegate { root, tst } => {
                let Some(platform) = d
                    .entries
                    .iter()
                    .find(|e| &e.node == root)
                    .map(|e| e.platform.clone())
                else {
                    return;
                };
                // The child's sub-TST's entries.
                let sub = match rade_tst::parse(tst) {
                    Ok(t) => t,
                    Err(e) => {
                        let why = format!("cannot re-read the sub-TST of {root}: {e}");
                        self.item_failed(id, ctx, &why);
                        return;
                    }
                };
                let names_in: std::collections::HashSet<&str> =
                    sub.walk().into_iter().map(|n| n.name.as_str()).collect();
                let entries: Vec<Entry> = d
                    .entries
                    .iter()
                    .filter(|e| names_in.contains(e.node.as_str()))
                    .cloned()
                    .collect();
                let to = Self::aid(ctx, &names::interface(&platform));
                let cfp = AclMessage::new(Performative::Cfp)
                    .with_receiver(to.clone())
                    .with_protocol("fipa-contract-net")
                    .with_language(content::SL0)
                    .with_ontology(ONTOLOGY)
                    .with_content(content::content_of([content::action(
                        &to,
                        delegate_act(&sub, &entries),
                    )]));
                match ctx.initiate(
                    Protocol::ContractNet,
                    cfp,
                    Child {
                        id,
                        offered: entries,
                    },
                ) {
                    Ok(cid) => d.children.push(cid),
                    Err(err) => self.item_failed(id, ctx, &format!("sub-delegation: {err}")),
                }
            }
        }
    }

    fn item_failed(&mut self, id: u64, ctx: &mut AgentContext<Self>, why: &str) {
        if let Some(d) = self.delegated.get_mut(&id) {
            if d.accepted {
                // After acceptance a failure ends the conversation with failure.
                let (cid, initiator) = (d.cid.clone(), d.initiator.clone());
                self.delegated.remove(&id);
                let reply = Reply::Failure(content::reason(None, "internal-error", Some(why)));
                let _ = ctx.respond(&cid, &initiator, reply);
                return;
            }
            d.failed.get_or_insert_with(|| why.to_string());
        }
        self.work(id, ctx);
    }

    /// Undoes delegation `id` (bookings, sub-delegations) and refuses, if it has not
    /// proposed yet.
    fn abandon(&mut self, id: u64, ctx: &mut AgentContext<Self>, why: &str) {
        let Some(d) = self.delegated.remove(&id) else {
            return;
        };
        self.undo(&d, ctx);
        let reply = Reply::Refuse(content::reason(None, "delegation-failed", Some(why)));
        let _ = ctx.respond(&d.cid, &d.initiator, reply);
    }

    fn undo(&mut self, d: &Delegated, ctx: &mut AgentContext<Self>) {
        let me = self.platform.clone().unwrap_or_default();
        for cid in &d.children {
            let _ = ctx.award(cid, |_| Decision::Reject(None));
        }
        let to = Self::aid(ctx, &names::resource(&me));
        for node in &d.booked {
            let act = Expr::list([
                Expr::word("unbook"),
                Expr::word(":node"),
                Expr::word(node.clone()),
            ]);
            let _ = ctx.initiate(Protocol::Request, request(&to, act), Quiet);
        }
    }

    fn accepted(&mut self, id: u64, ctx: &mut AgentContext<Self>) -> Reply {
        let me = self.platform.clone().unwrap_or_default();
        let Some(d) = self.delegated.get_mut(&id) else {
            return Reply::Failure(content::reason(
                None,
                "internal-error",
                Some("unknown delegation"),
            ));
        };
        d.accepted = true;
        let own: Vec<Entry> = d
            .items
            .iter()
            .filter_map(|i| match i {
                Item::Book(e) => Some(e.clone()),
                Item::Delegate { .. } => None,
            })
            .collect();
        d.outstanding = d.children.len() + own.len();
        let children = d.children.clone();
        for cid in &children {
            if let Err(e) = ctx.award(cid, |_| Decision::Accept(None)) {
                tracing::warn!(agent = %ctx.aid(), "accept sub-delegation: {e}");
            }
        }
        let to = Self::aid(ctx, &names::execution(&me));
        for e in own {
            let msg = request(&to, execute_act(&e.node, e.start, e.end));
            if let Err(err) = ctx.initiate(Protocol::Request, msg, Handed { id }) {
                tracing::warn!(agent = %ctx.aid(), "hand-over: {err}");
            }
        }
        if self.delegated.get(&id).map_or(0, |d| d.outstanding) == 0 {
            self.delegated.remove(&id);
            return Reply::Inform(String::new());
        }
        Reply::Later
    }

    /// One accepted part (a child's inform, an execution hand-over) is done.
    fn part_done(&mut self, id: u64, ctx: &mut AgentContext<Self>) {
        let Some(d) = self.delegated.get_mut(&id) else {
            return;
        };
        d.outstanding = d.outstanding.saturating_sub(1);
        if d.outstanding == 0 {
            let (cid, initiator) = (d.cid.clone(), d.initiator.clone());
            self.delegated.remove(&id);
            let done =
                content::content_of([Expr::list([Expr::word("done"), Expr::word("delegate")])]);
            if let Err(e) = ctx.respond(&cid, &initiator, Reply::Inform(done)) {
                tracing::warn!(agent = %ctx.aid(), "cannot inform: {e}");
            }
        }
    }

    fn find_delegated(&self, cid: &str, initiator: &str) -> Option<u64> {
        self.delegated
            .iter()
            .find(|(_, d)| d.cid == cid && d.initiator == initiator)
            .map(|(id, _)| *id)
    }
}

/// A booking of an own node.
struct Booked {
    id: u64,
    entry: Entry,
}

impl InitiatorHandler<DelegationAgent> for Booked {
    fn handle_inform(
        &mut self,
        a: &mut DelegationAgent,
        _: &AclMessage,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        if let Some(d) = a.delegated.get_mut(&self.id) {
            d.booked.push(self.entry.node.clone());
            d.proposed.push(self.entry.clone());
        }
        a.work(self.id, ctx);
    }
    fn handle_no_result(
        &mut self,
        a: &mut DelegationAgent,
        why: &str,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        let why = format!("{} cannot be booked: {why}", self.entry.node);
        a.item_failed(self.id, ctx, &why);
    }
}

/// A sub-delegation to another platform (decided when our own delegator decides).
struct Child {
    id: u64,
    offered: Vec<Entry>,
}

impl InitiatorHandler<DelegationAgent> for Child {
    fn decides_later(&self) -> bool {
        true
    }
    fn handle_propose(
        &mut self,
        a: &mut DelegationAgent,
        m: &AclMessage,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        match read_proposal(m.content.as_deref().unwrap_or("")) {
            Ok(entries) if same_allocation(&entries, &self.offered) => {
                if let Some(d) = a.delegated.get_mut(&self.id) {
                    d.proposed.extend(entries);
                }
                a.work(self.id, ctx);
            }
            Ok(_) => a.item_failed(self.id, ctx, "a sub-delegation proposed another allocation"),
            Err(e) => a.item_failed(self.id, ctx, &format!("an unreadable sub-proposal: {e}")),
        }
    }
    fn handle_inform(
        &mut self,
        a: &mut DelegationAgent,
        _: &AclMessage,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        a.part_done(self.id, ctx);
    }
    fn handle_no_result(
        &mut self,
        a: &mut DelegationAgent,
        why: &str,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        a.item_failed(self.id, ctx, why);
    }
}

/// A task handed to the execution agent.
struct Handed {
    id: u64,
}

impl InitiatorHandler<DelegationAgent> for Handed {
    fn handle_inform(
        &mut self,
        a: &mut DelegationAgent,
        _: &AclMessage,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        a.part_done(self.id, ctx);
    }
    fn handle_no_result(
        &mut self,
        a: &mut DelegationAgent,
        why: &str,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        a.item_failed(self.id, ctx, &format!("hand-over: {why}"));
    }
}

/// A request whose answer only matters in the log (unbooking after a failure).
struct Quiet;

impl InitiatorHandler<DelegationAgent> for Quiet {
    fn handle_failure(
        &mut self,
        _: &mut DelegationAgent,
        m: &AclMessage,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        tracing::warn!(agent = %ctx.aid(), "{}", m.content.as_deref().unwrap_or(""));
    }
}

struct Allocations;

impl ResponderHandler<DelegationAgent> for Allocations {
    fn prepare_response(
        &mut self,
        a: &mut DelegationAgent,
        opening: &AclMessage,
        ctx: &mut AgentContext<DelegationAgent>,
    ) -> Reply {
        let (_, act) = match content::read_request(opening.content.as_deref().unwrap_or("")) {
            Ok(x) => x,
            Err(why) => return Reply::NotUnderstood(why),
        };
        let head = act.frame().map(|f| f.head.to_ascii_lowercase());
        let bad =
            |why: String| Reply::Refuse(content::reason(None, "unrecognised-value", Some(&why)));
        match head.as_deref() {
            Some("allocate-subtree") => match SubtreeRequest::from_act(&act) {
                Ok(r) => a.start_subjob(ctx, opening, r),
                Err(why) => bad(why),
            },
            Some("activate") | Some("release") => match Control::from_act(&act) {
                Ok(c) => a.control(ctx, opening, c),
                Err(why) => bad(why),
            },
            _ => match AllocateRequest::from_act(&act) {
                Ok(r) => a.start_job(ctx, opening, r),
                Err(why) => bad(why),
            },
        }
    }
}

struct Delegations;

impl ResponderHandler<DelegationAgent> for Delegations {
    fn prepare_response(
        &mut self,
        a: &mut DelegationAgent,
        opening: &AclMessage,
        ctx: &mut AgentContext<DelegationAgent>,
    ) -> Reply {
        a.take_cfp(ctx, opening)
    }
    fn handle_accept_proposal(
        &mut self,
        a: &mut DelegationAgent,
        opening: &AclMessage,
        _: &AclMessage,
        ctx: &mut AgentContext<DelegationAgent>,
    ) -> Reply {
        let cid = opening.conversation_id.clone().unwrap_or_default();
        match a.find_delegated(&cid, opening.sender_name()) {
            Some(id) => a.accepted(id, ctx),
            None => Reply::Failure(content::reason(
                None,
                "internal-error",
                Some("unknown delegation"),
            )),
        }
    }
    fn handle_reject_proposal(
        &mut self,
        a: &mut DelegationAgent,
        opening: &AclMessage,
        _: &AclMessage,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        let cid = opening.conversation_id.clone().unwrap_or_default();
        if let Some(id) = a.find_delegated(&cid, opening.sender_name()) {
            if let Some(d) = a.delegated.remove(&id) {
                a.undo(&d, ctx);
            }
        }
    }
    fn handle_timeout(
        &mut self,
        a: &mut DelegationAgent,
        opening: &AclMessage,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        // No decision in time: as a rejection.
        let cid = opening.conversation_id.clone().unwrap_or_default();
        if let Some(id) = a.find_delegated(&cid, opening.sender_name()) {
            if let Some(d) = a.delegated.remove(&id) {
                tracing::warn!(agent = %ctx.aid(), "no decision on delegation {cid}; bookings undone");
                a.undo(&d, ctx);
            }
        }
    }
}

impl Agent for DelegationAgent {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        ctx.register_responder(Protocol::Request, Allocations);
        ctx.register_responder(Protocol::ContractNet, Delegations);
    }

    fn handle_message(&mut self, msg: AclMessage, ctx: &mut AgentContext<Self>) {
        if msg.ontology.as_deref() == Some(crate::discsp::ONTOLOGY)
            && msg.performative == Performative::Inform
        {
            self.checked(&msg, ctx);
            return;
        }
        tracing::warn!(agent = %ctx.aid(), "unsolicited: {}", msg.to_fipa_string());
    }

    fn handle_timer(&mut self, tag: u64, ctx: &mut AgentContext<Self>) {
        if tag & LEASE != 0 {
            self.lease_over(tag & !LEASE, ctx);
        } else {
            self.advance(tag, ctx);
        }
    }
}

// ---------------------------------------------------------------------------------------
// The search distributed by who is in charge ([`crate::subtree`]): the delegator's side
// asks for subtrees, activates and releases them; the allocator's side serves them.

/// A `fipa-request` of the subtree allocation protocol to `to`, answered within `within`.
fn allocation_request(to: &AgentId, act: Expr, within: Option<Duration>) -> AclMessage {
    let mut m = AclMessage::new(Performative::Request)
        .with_receiver(to.clone())
        .with_protocol("fipa-request")
        .with_language(content::SL0)
        .with_ontology(ALLOCATION_ONTOLOGY)
        .with_content(content::content_of([content::action(to, act)]));
    if let Some(d) = within {
        m.reply_by = Some(rade_acl::AclDateTime::from_timestamp(
            rade_acl::Timestamp::now().after(d),
        ));
    }
    m
}

/// Tells the allocator holding `handle` on `platform` that its subtree search is not needed.
fn send_release(
    ctx: &mut AgentContext<DelegationAgent>,
    team: &Arc<Team>,
    platform: usize,
    handle: u64,
) {
    let to = DelegationAgent::aid(ctx, &names::interface(team.name(platform)));
    let msg = allocation_request(&to, release_act(handle), None);
    if let Err(e) = ctx.initiate(Protocol::Request, msg, Quiet) {
        tracing::warn!(agent = %ctx.aid(), "release of subtree search {handle}: {e}");
    }
}

/// Releases every subtree a search holds (it is being dropped).
fn retire(ctx: &mut AgentContext<DelegationAgent>, team: &Arc<Team>, cell: &SearchCell) {
    let held: Vec<(usize, u64)> =
        cell.with_dependent(|o, _| o.remote.borrow_mut().drain().map(|(_, v)| v).collect());
    for (p, h) in held {
        send_release(ctx, team, p, h);
    }
}

fn retire_job(ctx: &mut AgentContext<DelegationAgent>, team: &Arc<Team>, job: &Job) {
    if let Some(c) = &job.search {
        retire(ctx, team, c);
    }
    if let Some((_, c)) = &job.best {
        retire(ctx, team, c);
    }
}

impl DelegationAgent {
    /// Asks the platform in charge of node `node`'s subtree to allocate it (or, with an
    /// activation's conflict, for its next allocation).
    fn ask_subtree(
        &mut self,
        id: u64,
        node: usize,
        platform: usize,
        activation: Option<std::collections::BTreeSet<usize>>,
        ctx: &mut AgentContext<Self>,
    ) {
        let team = self.team.clone();
        let Some(job) = self.jobs.get_mut(&id) else {
            return;
        };
        let Some(search) = job.search.as_mut() else {
            return;
        };
        let left = search.with_dependent(|_, s| s.time_left());
        // Time to pass the answer on, beyond the search's own limit (the interface keeps
        // its response timeout of it for itself).
        let margin = ctx.platform().timeouts().response + Duration::from_secs(5);
        let act = match activation {
            None => {
                let (given, settings, root) = search.with_dependent(|_, s| {
                    let order = s.order();
                    let given: Vec<NodeAllocation> = s
                        .given(node)
                        .into_iter()
                        .enumerate()
                        .map(|(k, (p, d))| NodeAllocation {
                            node: order[k].name.clone(),
                            platform: team.name(p).to_string(),
                            duration: d,
                        })
                        .collect();
                    (given, *s.settings(), order[node].name.clone())
                });
                let fixed: Vec<(String, String)> = search.with_dependent(|_, s| {
                    let order = s.order();
                    (node + 1..s.end_of(node))
                        .filter_map(|k| {
                            let p = s.fixed().get(k).copied().flatten()?;
                            Some((order[k].name.clone(), team.name(p).to_string()))
                        })
                        .collect()
                });
                let mut request = job.request.clone();
                request.strategy = Some(settings.strategy);
                request.backtracking = settings.backtracking;
                request.bound = settings.bound;
                request.lookahead = settings.lookahead;
                request.steer = settings.steer;
                request.time_limit = left;
                request.tightest = false;
                request.improve = Duration::ZERO;
                if request.discsp != DisCspMode::EachStep {
                    request.discsp = DisCspMode::Off;
                }
                SubtreeRequest {
                    request,
                    root,
                    given,
                    discrepancies: settings.discrepancies,
                    // Kept while this job may still need it.
                    keep: job.request.time_limit + job.request.improve + margin,
                    job: match &job.sub {
                        Some(sub) => sub.job.clone(),
                        None => format!("{}#{id}", ctx.aid().name),
                    },
                    fixed,
                }
                .to_act()
            }
            Some(why) => {
                let held = search.with_dependent(|o, _| o.remote.borrow().get(&node).copied());
                match held {
                    Some((p, h)) if p == platform => {
                        let names = search.with_dependent(|_, s| names_of(s.order(), &why));
                        activate_act(h, &names)
                    }
                    _ => {
                        // Nothing to activate: the search cannot go on soundly.
                        search.with_dependent_mut(|_, s| s.supply_subtree(Err(None)));
                        ctx.schedule(Duration::ZERO, id);
                        return;
                    }
                }
            }
        };
        job.phase = Phase::Subtree(node);
        let to = Self::aid(ctx, &names::interface(team.name(platform)));
        let msg = allocation_request(&to, act, Some(left + margin));
        let handler = SubtreeAsk {
            job: id,
            node,
            platform,
        };
        if let Err(e) = ctx.initiate(Protocol::Request, msg, handler) {
            tracing::warn!(agent = %ctx.aid(), "subtree request: {e}");
            self.subtree_answered(id, node, platform, None, ctx);
        }
    }

    /// The answer of the platform in charge of `node`'s subtree (`None`: no usable answer).
    fn subtree_answered(
        &mut self,
        id: u64,
        node: usize,
        platform: usize,
        reply: Option<(SubtreeReply, Counters, Extra)>,
        ctx: &mut AgentContext<Self>,
    ) {
        let team = self.team.clone();
        let Some(job) = self.jobs.get_mut(&id) else {
            return;
        };
        if !matches!(job.phase, Phase::Subtree(n) if n == node) {
            return;
        }
        let Some(search) = job.search.as_mut() else {
            return;
        };
        let answer = match reply {
            None => Err(None),
            Some((reply, work, extra)) => {
                job.counters.add(&work);
                job.lookups += extra.lookups;
                job.cached_bids += extra.cached_bids;
                job.discsp_checks += extra.discsp_checks;
                match reply {
                    SubtreeReply::Succeeded { handle, nodes } => {
                        search.with_dependent(|o, _| {
                            o.remote.borrow_mut().insert(node, (platform, handle))
                        });
                        search.with_dependent(|_, s| {
                            let end = s.end_of(node);
                            let order = s.order();
                            if nodes.len() + node + 1 != end {
                                return Err(None);
                            }
                            nodes
                                .iter()
                                .zip(node + 1..end)
                                .map(|(n, k)| {
                                    (n.node == order[k].name)
                                        .then(|| platform_named(&*team, &n.platform))
                                        .flatten()
                                        .map(|p| (p, n.duration))
                                })
                                .collect::<Option<Vec<_>>>()
                                .ok_or(None)
                        })
                    }
                    SubtreeReply::Failed { conflict } => {
                        search.with_dependent(|o, _| o.remote.borrow_mut().remove(&node));
                        search.with_dependent(|_, s| Err(nodes_named(s.order(), &conflict)))
                    }
                    SubtreeReply::Stopped => {
                        search.with_dependent(|o, _| o.remote.borrow_mut().remove(&node));
                        Err(None)
                    }
                }
            }
        };
        if matches!(answer, Err(None)) {
            tracing::info!(agent = %ctx.aid(), "no usable answer for the subtree of node {node} from {}", team.name(platform));
        }
        search.with_dependent_mut(|_, s| s.supply_subtree(answer));
        job.phase = Phase::Searching;
        self.advance(id, ctx);
    }

    /// `(allocate-subtree ...)`: this platform was allocated a composite node and is in
    /// charge of its subtree; the search starts, and the answer follows when it is over.
    fn start_subjob(
        &mut self,
        ctx: &mut AgentContext<Self>,
        opening: &AclMessage,
        r: SubtreeRequest,
    ) -> Reply {
        let refuse =
            |why: String| Reply::Refuse(content::reason(None, "unrecognised-value", Some(&why)));
        let Some(me_name) = self.platform.clone() else {
            return Reply::Refuse(content::reason(
                None,
                "unsupported-function",
                Some("an operator station takes no tasks"),
            ));
        };
        let team = self.team.clone();
        let Some(me) = platform_named(&*team, &me_name) else {
            return refuse(format!("{me_name} is not in this delegator's team"));
        };
        let tst = match rade_tst::parse(&r.request.tst) {
            Ok(t) => t,
            Err(e) => return refuse(format!("the TST: {e}")),
        };
        let mut given = Vec::with_capacity(r.given.len());
        let mut fixed = Vec::new();
        let root = {
            let order = tst.walk();
            let Some(root) = order.iter().position(|n| n.name == r.root) else {
                return refuse(format!("the TST has no node {}", r.root));
            };
            if r.given.len() != root + 1 {
                return refuse(format!(
                    ":given has {} nodes; the nodes up to {} are {}",
                    r.given.len(),
                    r.root,
                    root + 1
                ));
            }
            for (k, g) in r.given.iter().enumerate() {
                if g.node != order[k].name {
                    return refuse(format!(
                        ":given names {} where the TST has {}",
                        g.node, order[k].name
                    ));
                }
                let Some(p) = platform_named(&*team, &g.platform) else {
                    return refuse(format!("no platform {} in the team", g.platform));
                };
                given.push((p, g.duration));
            }
            if given[root].0 != me {
                return refuse(format!(
                    "{} is allocated to {}, not to {me_name}",
                    r.root, r.given[root].platform
                ));
            }
            if !r.fixed.is_empty() {
                let at: HashMap<&str, usize> = order
                    .iter()
                    .enumerate()
                    .map(|(k, n)| (n.name.as_str(), k))
                    .collect();
                fixed = vec![None; order.len()];
                for (n, pl) in &r.fixed {
                    match (at.get(n.as_str()), platform_named(&*team, pl)) {
                        (Some(&k), Some(p)) if k > root => fixed[k] = Some(p),
                        _ => {
                            return refuse(format!(":fixed names {n} on {pl}, not in the subtree"))
                        }
                    }
                }
            }
            root
        };
        let settings = Settings {
            strategy: r.request.strategy.unwrap_or(AuctionStrategy::Lookahead),
            backtracking: r.request.backtracking,
            bound: r.request.bound,
            time_limit: r.request.time_limit,
            lookahead: r.request.lookahead,
            discrepancies: r.discrepancies,
            steer: r.request.steer,
        };
        let cell = SearchCell::try_new(
            Owner {
                model: team.clone(),
                tst: tst.clone(),
                remote: Default::default(),
            },
            |o| {
                let mut s = Search::within(&*o.model, &o.tst, settings, &given, root)?;
                s.in_charge(Some(me));
                if !fixed.is_empty() {
                    s.fix(fixed);
                }
                Ok::<_, SearchError>(s)
            },
        );
        let cell = match cell {
            Ok(c) => c,
            Err(e) => return refuse(e.to_string()),
        };
        let id = self.id();
        let mut job = Job::new(opening, r.request, tst, cell);
        (job.bids, job.capabilities) = self.recall(&r.job);
        job.sub = Some(SubJob {
            root,
            job: r.job,
            keep: r.keep,
            expires: Instant::now() + r.keep,
        });
        self.jobs.insert(id, job);
        ctx.schedule(Duration::ZERO, id);
        Reply::Later
    }

    /// A subtree job's search answered: tell the delegator; keep the search for
    /// activations if it allocated.
    fn subjob_done(&mut self, id: u64, outcome: Outcome, ctx: &mut AgentContext<Self>) {
        let team = self.team.clone();
        let Some(job) = self.jobs.get_mut(&id) else {
            return;
        };
        let Some(root) = job.sub.as_ref().map(|s| s.root) else {
            return;
        };
        let Some(search) = job.search.as_mut() else {
            return;
        };
        // The work since the last answer: this search's, and what its own delegations
        // reported.
        let mut work = search.with_dependent(|_, s| s.counters);
        search.with_dependent_mut(|_, s| s.counters = Counters::default());
        work.add(&std::mem::take(&mut job.counters));
        let extra = Extra {
            lookups: std::mem::take(&mut job.lookups),
            cached_bids: std::mem::take(&mut job.cached_bids),
            discsp_checks: std::mem::take(&mut job.discsp_checks),
        };
        let reply = match &outcome {
            Outcome::Allocated { .. } => search.with_dependent(|_, s| {
                let end = s.end_of(root);
                let order = s.order();
                SubtreeReply::Succeeded {
                    handle: id,
                    nodes: s
                        .given(end - 1)
                        .into_iter()
                        .enumerate()
                        .skip(root + 1)
                        .map(|(k, (p, d))| NodeAllocation {
                            node: order[k].name.clone(),
                            platform: team.name(p).to_string(),
                            duration: d,
                        })
                        .collect(),
                }
            }),
            Outcome::Infeasible => search.with_dependent(|_, s| SubtreeReply::Failed {
                conflict: s
                    .conflict()
                    .map(|c| names_of(s.order(), c))
                    .unwrap_or_default(),
            }),
            Outcome::Stopped => SubtreeReply::Stopped,
        };
        let (cid, initiator) = (job.cid.clone(), job.initiator.clone());
        if let Some(sub) = &job.sub {
            let bids = std::mem::take(&mut job.bids);
            let caps = std::mem::take(&mut job.capabilities);
            let key = sub.job.clone();
            let until = Instant::now() + sub.keep;
            Self::remember(&mut self.memories, key, bids, caps, until);
        }
        let Some(job) = self.jobs.get_mut(&id) else {
            return;
        };
        let action = content::action(ctx.aid(), Expr::list([Expr::word("allocate-subtree")]));
        let text = content::result(&action, reply.to_expr(&work, &extra));
        if matches!(reply, SubtreeReply::Succeeded { .. }) {
            job.phase = Phase::Idle;
            if let Some(sub) = job.sub.as_mut() {
                sub.expires = Instant::now() + sub.keep;
                ctx.schedule(sub.keep, LEASE | id);
            }
        } else if let Some(job) = self.jobs.remove(&id) {
            retire_job(ctx, &team, &job);
        }
        if let Err(e) = ctx.respond(&cid, &initiator, Reply::Inform(text)) {
            tracing::warn!(agent = %ctx.aid(), "cannot answer the subtree request: {e}");
        }
    }

    /// `(activate ...)` or `(release ...)` of a subtree search kept here.
    fn control(&mut self, ctx: &mut AgentContext<Self>, opening: &AclMessage, c: Control) -> Reply {
        let handle = match &c {
            Control::Activate { handle, .. } | Control::Release { handle } => *handle,
        };
        let known = self
            .jobs
            .get(&handle)
            .is_some_and(|j| j.sub.is_some() && j.initiator == opening.sender_name());
        if !known {
            return Reply::Refuse(content::reason(
                None,
                "unrecognised-value",
                Some(&format!(
                    "no subtree search {handle} of yours is kept here (released, expired or never started)"
                )),
            ));
        }
        match c {
            Control::Release { handle } => {
                if let Some(job) = self.jobs.remove(&handle) {
                    retire_job(ctx, &self.team, &job);
                }
                Reply::Inform(content::done(&content::action(
                    ctx.aid(),
                    release_act(handle),
                )))
            }
            Control::Activate { handle, conflict } => {
                let Some(job) = self.jobs.get_mut(&handle) else {
                    return Reply::Failure(content::reason(None, "internal-error", None));
                };
                if !matches!(job.phase, Phase::Idle) {
                    return Reply::Refuse(content::reason(
                        None,
                        "unrecognised-value",
                        Some(&format!("subtree search {handle} has not answered yet")),
                    ));
                }
                let Some(search) = job.search.as_mut() else {
                    return Reply::Failure(content::reason(None, "internal-error", None));
                };
                let why = search.with_dependent(|_, s| nodes_named(s.order(), &conflict));
                let Some(why) = why else {
                    return Reply::Refuse(content::reason(
                        None,
                        "unrecognised-value",
                        Some("the conflict names a node the TST does not have"),
                    ));
                };
                search.with_dependent_mut(|_, s| s.resume(why));
                if let Some(key) = job.sub.as_ref().map(|s| s.job.clone()) {
                    if let Some(m) = self.memories.remove(&key) {
                        job.bids = m.bids;
                        job.capabilities = m.capabilities;
                    }
                }
                job.cid = opening.conversation_id.clone().unwrap_or_default();
                job.initiator = opening.sender_name().to_string();
                job.phase = Phase::Searching;
                ctx.schedule(Duration::ZERO, handle);
                Reply::Later
            }
        }
    }

    /// The bids and lookups learnt in delegation job `key` so far (taken: the search that
    /// uses them gives them back with what it learnt when it answers).
    fn recall(&mut self, key: &str) -> (Bids, Capabilities) {
        self.memories
            .remove(key)
            .map(|m| (m.bids, m.capabilities))
            .unwrap_or_default()
    }

    fn remember(
        memories: &mut HashMap<String, Memory>,
        key: String,
        bids: Bids,
        capabilities: Capabilities,
        until: Instant,
    ) {
        let m = memories.entry(key).or_insert_with(|| Memory {
            bids: HashMap::new(),
            capabilities: HashMap::new(),
            expires: until,
        });
        m.expires = m.expires.max(until);
        m.capabilities.extend(capabilities);
        if m.bids.len() < bids.len() {
            let small = std::mem::replace(&mut m.bids, bids);
            m.bids.extend(small);
        } else {
            m.bids.extend(bids);
        }
    }

    /// A kept subtree search's lease ran out without an activation or release.
    fn lease_over(&mut self, id: u64, ctx: &mut AgentContext<Self>) {
        let now = Instant::now();
        self.memories.retain(|_, m| m.expires > now);
        let over = self.jobs.get(&id).is_some_and(|j| {
            matches!(j.phase, Phase::Idle)
                && j.sub.as_ref().is_some_and(|s| Instant::now() >= s.expires)
        });
        if over {
            if let Some(job) = self.jobs.remove(&id) {
                tracing::info!(agent = %ctx.aid(), "subtree search {id} expired unreleased");
                retire_job(ctx, &self.team, &job);
            }
        }
    }
}

/// The delegator's request for a subtree (or an activation).
struct SubtreeAsk {
    job: u64,
    node: usize,
    platform: usize,
}

impl InitiatorHandler<DelegationAgent> for SubtreeAsk {
    fn handle_inform(
        &mut self,
        a: &mut DelegationAgent,
        m: &AclMessage,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        let reply = match SubtreeReply::read(m.content.as_deref().unwrap_or("")) {
            Ok(r) => Some(r),
            Err(e) => {
                tracing::warn!(agent = %ctx.aid(), "an unreadable subtree answer from {}: {e}", m.sender_name());
                None
            }
        };
        a.subtree_answered(self.job, self.node, self.platform, reply, ctx);
    }
    fn handle_no_result(
        &mut self,
        a: &mut DelegationAgent,
        why: &str,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        tracing::info!(agent = %ctx.aid(), "subtree request: {why}");
        a.subtree_answered(self.job, self.node, self.platform, None, ctx);
    }
}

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requests_and_results_read_back_what_was_written() {
        let mut r = AllocateRequest::new("tau0(TS0, TE0) = scan(TS0, TE0, \"Area A\")".into());
        r.strategy = Some(AuctionStrategy::MarginalCost);
        r.backtracking = Backtracking::SearchUpDown;
        r.bound = Some(300);
        r.tightest = true;
        r.time_limit = Duration::from_millis(1500);
        r.discsp = DisCspMode::EachStep;
        r.awcs = true;
        r.improve = Duration::from_millis(250);
        r.steer = false;
        let text = r.to_act().to_string();
        let back = AllocateRequest::from_act(&Expr::parse(&text).expect("parses")).expect("reads");
        assert_eq!(back, r);

        let result = AllocationResult {
            allocated: true,
            complete: true,
            makespan: Some(42),
            tightest_proven: Some(false),
            nodes: vec![Entry {
                node: "tau0".into(),
                platform: "P0".into(),
                start: 0,
                end: 42,
            }],
            counters: Counters {
                auctions: 3,
                tries: 4,
                checks: 5,
                undos: 1,
                backjumps: 0,
                energy_cuts: 2,
                dominance_cuts: 7,
                subtree_delegations: 2,
                activations: 1,
            },
            lookups: 1,
            delegations: 2,
            discsp_checks: 3,
            awcs_invocations: 1,
            cached_bids: 9,
        };
        let aid = AgentId::new("OP-delegation@x");
        let content = content::result(&content::action(&aid, r.to_act()), result.to_expr());
        assert_eq!(AllocationResult::read(&content).expect("reads"), result);
    }

    #[test]
    fn bad_requests_say_which_slot_is_wrong() {
        let read = |t: &str| AllocateRequest::from_act(&Expr::parse(t).expect("parses"));
        assert!(read("(allocate)").err().is_some_and(|e| e.contains(":tst")));
        assert!(read("(allocate :tst \"x\" :bound soon)")
            .err()
            .is_some_and(|e| e.contains(":bound")));
        assert!(read("(allocate :tst \"x\" :backtracking sideways)")
            .err()
            .is_some_and(|e| e.contains(":backtracking")));
        assert!(read("(allocate :tst \"x\" :discsp sometimes)")
            .err()
            .is_some_and(|e| e.contains(":discsp")));
        assert!(read("(allocate :tst \"x\" :order random)")
            .err()
            .is_some_and(|e| e.contains(":order")));
        assert!(read("(dance)").is_err());
        assert!(AllocationResult::read("((done x))").is_err());
    }
}
