//! Repair (issue 14; thesis section 4.2 steps 4 and 5), driven by the delegator that
//! started the mission: when the mission fails, every platform of its allocation is asked
//! to abort its part (`abort-mission`, [`rade_ontology::execution`]): each stops, releases
//! the bookings of what did not run and answers with its records; one that does not answer
//! by the deadline is lost. What is not done ([`repair::plan`]) is then allocated again by
//! the same job machinery (lookups, auctions, search, DisCSP check, Delegation Protocol)
//! as a new mission among the platforms still able (the lost ones excluded), from the
//! latest time the records know of, and executed from then. The report keeps the first
//! allocation, one record per elementary node (the attempt that counted) and one
//! [`Repair`] per re-allocation. A mission that cannot be repaired fails with a
//! `not-started` record, and the reason, for every node left undone.

use std::collections::HashMap;
use std::time::{Duration, Instant};

use rade_acl::{AclMessage, Protocol};
use rade_allocate::expand::{self, Expansion};
use rade_allocate::repair::{self, Repair};
use rade_allocate::{AuctionStrategy, Entry, Executed};
use rade_ontology::allocation::{AllocationResult, MissionReport};
use rade_ontology::names;
use rade_runtime::{AgentContext, InitiatorHandler};
use rade_tst::Node;

use super::allocator::retire_job;
use super::{new_search, settings_of, DelegationAgent, Job, Phase};

/// At most this many repairs of one mission (each one a new allocation and execution).
pub const MAX_REPAIRS: usize = 3;

/// What carries over from one allocation of a mission to the next: its repair, or its
/// next stage (see `stages.rs`).
pub(super) struct Carry {
    /// The first allocation's result, with every later stage's nodes merged in: the
    /// report's allocation and counters (`None` until the first stage is allocated).
    pub(super) original: Option<AllocationResult>,
    /// The mission's id as the operator knows it (the first allocation's).
    pub(super) mission: String,
    /// The whole TST, as expanded so far.
    pub(super) tst: Node,
    /// Every record so far, merged (one per elementary node).
    records: Vec<Executed>,
    repairs: Vec<Repair>,
    pub(super) expansions: Vec<Expansion>,
    /// The monitors' decisions on late actions, over every allocation so far.
    pub(super) deviations: Vec<rade_allocate::monitor::Deviation>,
    /// Iterations of each loop so far.
    pub(super) iterations: HashMap<String, u32>,
    /// The current allocation starts no earlier than this (0 for the first).
    pub(super) at: i64,
    /// Platforms lost so far: left out from now on.
    lost: Vec<String>,
    /// When the current repair began (the failure's arrival).
    began: Instant,
    /// The current job re-allocates after a failure (its [`Repair`] is the last).
    repairing: bool,
    /// A failure (and the platforms it lost) whose re-allocation is the next job.
    failure: Option<(String, Vec<String>)>,
    /// Stages allocated so far.
    stages: u32,
}

/// Waiting for the platforms' answers to the abort.
pub(super) struct Aborting {
    carry: Box<Carry>,
    failure: String,
    waiting: Vec<String>,
    lost: Vec<String>,
    /// The operator aborted the mission: it fails once every platform answered.
    operator: bool,
}

impl Carry {
    /// A mission of `tst` about to run its first allocation.
    pub(super) fn new(mission: String, tst: Node, original: Option<AllocationResult>) -> Carry {
        Carry {
            original,
            mission,
            tst,
            records: Vec::new(),
            repairs: Vec::new(),
            expansions: Vec::new(),
            deviations: Vec::new(),
            iterations: HashMap::new(),
            at: 0,
            lost: Vec::new(),
            began: Instant::now(),
            repairing: false,
            failure: None,
            stages: 0,
        }
    }

    /// The mission failed (`why`), losing `lost`: the next job re-allocates what is left
    /// without them, from now on.
    fn failed(&mut self, why: String, lost: Vec<String>) {
        for p in &lost {
            if !self.lost.contains(p) {
                self.lost.push(p.clone());
            }
        }
        self.failure = Some((why, lost));
    }

    /// The current job's allocation was accepted: for a repair, how long it took since
    /// the failure arrived.
    pub(super) fn accepted(&mut self) {
        let took = self.began.elapsed().as_millis() as u64;
        if let (true, Some(r)) = (self.repairing, self.repairs.last_mut()) {
            r.took_ms = took;
        }
    }

    /// The current job's allocation (`result`, `offered`) went `ok` or not.
    fn job_over(&mut self, result: AllocationResult, offered: &[Entry], ok: bool) {
        if self.repairing {
            if let Some(r) = self.repairs.last_mut() {
                r.allocation = offered.to_vec();
                r.outcome = if ok { "completed" } else { "failed" }.into();
            }
            self.repairing = false;
            return;
        }
        match self.original.as_mut() {
            None => self.original = Some(result),
            // A later stage: its nodes join the report's allocation (a composite node
            // allocated again, the root say, with its latest plan).
            Some(o) => {
                for e in &result.nodes {
                    match o.nodes.iter_mut().find(|x| x.node == e.node) {
                        Some(x) => *x = e.clone(),
                        None => o.nodes.push(e.clone()),
                    }
                }
                o.makespan = o.nodes.iter().map(|e| e.end).max();
                o.delegations += result.delegations;
            }
        }
    }

    /// The report of the mission as it ended.
    fn report(self, completed: bool, reason: Option<String>) -> AllocationResult {
        let Carry {
            original,
            mission,
            records,
            repairs,
            expansions,
            deviations,
            ..
        } = self;
        let mut original = original.unwrap_or_else(AllocationResult::nothing);
        original.mission = Some(MissionReport {
            id: mission,
            completed,
            end: completed
                .then(|| records.iter().filter_map(|r| r.actual_end).max())
                .flatten(),
            reason,
            executed: records,
            repairs,
            expansions,
            deviations,
        });
        original
    }
}

impl DelegationAgent {
    /// The mission of job `id` is over (`outcome`, with the records its root reported):
    /// answered, repaired, or on to its next stage.
    pub(super) fn mission_over(
        &mut self,
        id: u64,
        mut result: AllocationResult,
        outcome: Result<(i64, i64), String>,
        executed: Vec<Executed>,
        silent: Vec<String>,
        ctx: &mut AgentContext<Self>,
    ) {
        let Some(job) = self.jobs.get_mut(&id) else {
            return;
        };
        if let Phase::Aborting(a) = &mut job.phase {
            // The operator's abort stopped the root: its records join the others'.
            let c = &mut a.carry;
            c.records = repair::merge(c.records.drain(..).chain(executed));
            return;
        }
        let mission = job.mission.clone().unwrap_or_default();
        let deviations = self.monitor_over(id);
        let Some(job) = self.jobs.get_mut(&id) else {
            return;
        };
        let carry = match (job.repair.take(), &outcome) {
            (None, Ok((_, end))) => {
                // One allocation, executed: the plain answer.
                result.mission = Some(MissionReport {
                    id: mission,
                    completed: true,
                    end: Some(*end),
                    reason: None,
                    executed,
                    repairs: Vec::new(),
                    expansions: Vec::new(),
                    deviations,
                });
                self.finish_job(id, ctx, result);
                return;
            }
            (Some(mut c), _) => {
                c.deviations.extend(deviations);
                c.records = repair::merge(c.records.drain(..).chain(executed));
                c.job_over(result, &job.offered, outcome.is_ok());
                c
            }
            (None, Err(_)) => {
                result.mission = None;
                let mut c = Carry::new(mission.clone(), job.tst.clone(), Some(result));
                c.deviations = deviations;
                c.records = repair::merge(executed);
                c.stages = 1;
                Box::new(c)
            }
        };
        let why = match outcome {
            Ok((_, end)) => {
                let mut carry = carry;
                carry.at = carry.at.max(end);
                job.repair = Some(carry);
                self.next_stage(id, ctx);
                return;
            }
            Err(why) => why,
        };
        let mut carry = carry;
        let repaired = carry.repairs.len();
        carry.began = Instant::now();
        if !job.request.repair || repaired >= MAX_REPAIRS {
            let why = if job.request.repair {
                format!("{why} (after {repaired} repairs, the most one mission gets)")
            } else {
                why
            };
            self.mission_failed(id, carry, why, ctx);
            return;
        }
        // Abort: every platform of the allocation, the lost one's silence included.
        let mut platforms: Vec<String> = job.offered.iter().map(|e| e.platform.clone()).collect();
        platforms.sort();
        platforms.dedup();
        tracing::info!(agent = %ctx.aid(), "mission {mission} failed ({why}): aborting it on {platforms:?} to repair it");
        // A platform the failure found silent is lost already: not waited for again.
        let (lost, asked): (Vec<String>, Vec<String>) =
            platforms.into_iter().partition(|p| silent.contains(p));
        if asked.is_empty() {
            carry.failed(why, lost);
            job.repair = Some(carry);
            self.next_stage(id, ctx);
            return;
        }
        job.phase = Phase::Aborting(Box::new(Aborting {
            carry,
            failure: why,
            waiting: asked.clone(),
            lost,
            operator: false,
        }));
        self.send_aborts(id, &mission, asked, ctx);
    }

    /// `abort-mission` for `mission` to each of `platforms`; their answers come to
    /// [`Self::abort_answered`].
    fn send_aborts(
        &mut self,
        id: u64,
        mission: &str,
        platforms: Vec<String>,
        ctx: &mut AgentContext<Self>,
    ) {
        for p in platforms {
            let to = Self::aid(ctx, &names::interface(&p));
            let act = rade_ontology::execution::abort_act(mission);
            let msg = rade_ontology::execution::abort_request(&to, act, ABORT_WAIT);
            let handler = AbortAnswer {
                job: id,
                platform: p.clone(),
            };
            if let Err(e) = ctx.initiate(Protocol::Request, msg, handler) {
                tracing::warn!(agent = %ctx.aid(), "abort to {p}: {e}");
                self.abort_answered(id, &p, None, ctx);
            }
        }
    }

    /// Platform `platform` answered the abort with its records (`None`: it did not).
    fn abort_answered(
        &mut self,
        id: u64,
        platform: &str,
        records: Option<Vec<Executed>>,
        ctx: &mut AgentContext<Self>,
    ) {
        let Some(job) = self.jobs.get_mut(&id) else {
            return;
        };
        let Phase::Aborting(a) = &mut job.phase else {
            return;
        };
        let Some(k) = a.waiting.iter().position(|p| p == platform) else {
            return;
        };
        a.waiting.remove(k);
        match records {
            Some(r) => {
                let c = &mut a.carry;
                c.records = repair::merge(c.records.drain(..).chain(r));
            }
            None => a.lost.push(platform.to_string()),
        }
        if a.waiting.is_empty() {
            let Phase::Aborting(a) = std::mem::replace(&mut job.phase, Phase::Delegating) else {
                return;
            };
            let Aborting {
                mut carry,
                failure,
                lost,
                operator,
                ..
            } = *a;
            if operator {
                self.mission_failed(id, carry, failure, ctx);
                return;
            }
            carry.failed(failure, lost);
            job.repair = Some(carry);
            self.next_stage(id, ctx);
        }
    }

    /// The operator's `abort-mission`: the job executing `mission` (or any of its
    /// continuations) stops it on every platform of its allocation and fails with
    /// `reason` once they answered; one not executing yet is stopped before it starts.
    pub(super) fn operator_abort(&mut self, mission: &str, reason: &str) -> Result<(), String> {
        let id = self
            .jobs
            .iter()
            .find(|(_, j)| {
                j.sub.is_none()
                    && (j.mission.as_deref() == Some(mission)
                        || j.repair.as_ref().is_some_and(|c| c.mission == mission))
            })
            .map(|(id, _)| *id)
            .ok_or_else(|| format!("no mission {mission} is running here"))?;
        let why = format!("aborted by the operator: {reason}");
        let Some(job) = self.jobs.get_mut(&id) else {
            return Err("the job is over".into());
        };
        job.aborted = Some(why);
        Ok(())
    }

    /// Job `id` was asked to abort while executing: its platforms are told now.
    pub(super) fn abort_running(&mut self, id: u64, ctx: &mut AgentContext<Self>) {
        let Some(job) = self.jobs.get_mut(&id) else {
            return;
        };
        let (Phase::Executing, Some(why)) = (&job.phase, job.aborted.clone()) else {
            return;
        };
        let mission = job.mission.clone().unwrap_or_default();
        let carry = job.repair.take().unwrap_or_else(|| {
            let mut c = Carry::new(mission.clone(), job.tst.clone(), job.running.clone());
            c.stages = 1;
            Box::new(c)
        });
        let mut platforms: Vec<String> = job.offered.iter().map(|e| e.platform.clone()).collect();
        platforms.sort();
        platforms.dedup();
        tracing::info!(agent = %ctx.aid(), "mission {mission}: {why}");
        job.phase = Phase::Aborting(Box::new(Aborting {
            carry,
            failure: why,
            waiting: platforms.clone(),
            lost: Vec::new(),
            operator: true,
        }));
        self.send_aborts(id, &mission, platforms, ctx);
    }

    /// What job `id`'s mission has left to do is allocated next (as a repair if a failure
    /// waits for one): the part before its first loop or select node, once that node's
    /// condition is asked if nothing comes before it. Nothing left: the mission completed.
    pub(super) fn next_stage(&mut self, id: u64, ctx: &mut AgentContext<Self>) {
        let Some(job) = self.jobs.get_mut(&id) else {
            return;
        };
        let Some(mut carry) = job.repair.take() else {
            return;
        };
        if let Some(why) = job.aborted.clone() {
            self.mission_failed(id, carry, why, ctx);
            return;
        }
        let plan = repair::plan(&carry.tst, &carry.records, carry.at);
        let Some(left) = plan.tst else {
            let result = carry.report(true, None);
            self.finish_job(id, ctx, result);
            return;
        };
        carry.at = plan.at;
        let part = match expand::first_unexpanded(&left) {
            None => left,
            Some(u) => match expand::prefix(&left) {
                Some(part) => part,
                None => {
                    // The node runs first: its condition decides.
                    let node = u.clone();
                    job.repair = Some(carry);
                    self.ask_condition(id, &node, ctx);
                    return;
                }
            },
        };
        self.allocate_part(id, carry, part, ctx);
    }

    /// `part` of the mission is allocated by a new job answering the same request: a
    /// repair's (a failure waits), or the next stage's.
    fn allocate_part(
        &mut self,
        id: u64,
        mut carry: Box<Carry>,
        part: Node,
        ctx: &mut AgentContext<Self>,
    ) {
        let Some(old) = self.jobs.remove(&id) else {
            return;
        };
        retire_job(ctx, &self.team, &old);
        let leaves: Vec<String> = part
            .walk()
            .into_iter()
            .filter(|n| n.is_leaf())
            .map(|n| n.name.clone())
            .collect();
        let mission = match carry.failure.take() {
            Some((failure, lost)) => {
                let k = carry.repairs.len() + 1;
                let mission = format!("{}/repair-{k}", carry.mission);
                tracing::info!(agent = %ctx.aid(), "repair {k} of {}: {leaves:?} from {} without {:?}", carry.mission, carry.at, carry.lost);
                carry.repairs.push(Repair {
                    mission: mission.clone(),
                    failure,
                    at: carry.at,
                    lost,
                    reallocated: leaves,
                    allocation: Vec::new(),
                    outcome: "no-allocation".into(),
                    reason: None,
                    took_ms: 0,
                });
                carry.repairing = true;
                mission
            }
            None => {
                carry.stages += 1;
                match carry.stages {
                    1 => carry.mission.clone(),
                    k => format!("{}/stage-{k}", carry.mission),
                }
            }
        };
        // The same request for this part: a bound was the whole mission's target in one
        // allocation, not a constraint of a part (the TST's own constraints stay).
        let mut request = old.request.clone();
        request.tst = rade_tst::print(&part);
        request.exclude.extend(carry.lost.iter().cloned());
        request.exclude.sort();
        request.exclude.dedup();
        if carry.stages > 1 || !carry.repairs.is_empty() {
            request.bound = None;
            request.tightest = false;
        }
        let strategy = request.strategy.unwrap_or(AuctionStrategy::ALL[0]);
        let settings = settings_of(&request, strategy, request.time_limit);
        let dist = self.distribution(&request);
        match new_search(&self.team_for(&request), &part, settings, dist) {
            Ok(search) => {
                let mut job = Job::answering(old.cid, old.initiator, request, part, Some(search));
                if old.request.strategy.is_none() {
                    job.strategies = AuctionStrategy::ALL[1..].to_vec();
                }
                job.mission = Some(mission);
                job.repair = Some(carry);
                job.aborted = old.aborted;
                // A new job number: what platforms learnt for the failed job (bids, the
                // capability lookups, its subtree searches) is not this one's.
                let id = self.id();
                self.jobs.insert(id, job);
                ctx.schedule(Duration::ZERO, id);
            }
            Err(e) => {
                let why = match (&e, carry.repairing) {
                    // The part keeps what the TST says of the nodes done, on their times.
                    (rade_allocate::SearchError::Structure(why), true) => format!(
                        "what is left cannot keep the TST's constraints with what was done \
                         (on its actual times) from {}: {why}",
                        carry.at
                    ),
                    _ => e.to_string(),
                };
                let job = Job::answering(old.cid, old.initiator, old.request, old.tst, None);
                self.jobs.insert(id, job);
                self.part_unallocated(id, carry, None, why, ctx);
            }
        }
    }

    /// A part's job found no allocation (or could not delegate one): the mission fails.
    pub(super) fn part_unallocated(
        &mut self,
        id: u64,
        mut carry: Box<Carry>,
        result: Option<AllocationResult>,
        why: String,
        ctx: &mut AgentContext<Self>,
    ) {
        if carry.original.is_none() {
            carry.original = result;
        }
        let why = if carry.repairing {
            let failure = carry
                .repairs
                .last()
                .map(|r| r.failure.clone())
                .unwrap_or_default();
            let took = carry.began.elapsed().as_millis() as u64;
            if let Some(r) = carry.repairs.last_mut() {
                r.reason = Some(why.clone());
                r.took_ms = took;
            }
            let lost = if carry.lost.is_empty() {
                String::new()
            } else {
                format!(" without {}", carry.lost.join(", "))
            };
            format!("{failure}; no repair{lost}: {why}")
        } else {
            format!("stage {} of the mission: {why}", carry.stages)
        };
        self.mission_failed(id, carry, why, ctx);
    }

    /// The mission failed for good: the report says which nodes were not done, and why.
    pub(super) fn mission_failed(
        &mut self,
        id: u64,
        mut carry: Box<Carry>,
        why: String,
        ctx: &mut AgentContext<Self>,
    ) {
        let planned: HashMap<String, Entry> = carry
            .original
            .iter()
            .flat_map(|o| o.nodes.iter())
            .chain(carry.repairs.iter().flat_map(|r| r.allocation.iter()))
            .map(|e| (e.node.clone(), e.clone()))
            .collect();
        let seen: std::collections::HashSet<String> =
            carry.records.iter().map(|r| r.node.clone()).collect();
        let mut left = Vec::new();
        for n in carry.tst.walk().into_iter().filter(|n| n.is_leaf()) {
            if seen.contains(&n.name) {
                continue;
            }
            let e = planned.get(&n.name);
            left.push(Executed {
                node: n.name.clone(),
                action: n.kind().to_string(),
                platform: e.map(|e| e.platform.clone()).unwrap_or_default(),
                planned_start: e.map_or(0, |e| e.start),
                planned_end: e.map_or(0, |e| e.end),
                actual_start: None,
                actual_end: None,
                status: "not-started".into(),
                reason: Some(why.clone()),
                parameters: Vec::new(),
            });
        }
        carry.records.extend(left);
        let result = carry.report(false, Some(why));
        self.finish_job(id, ctx, result);
    }
}

/// How long the delegator waits for a platform's answer to an abort (one hop, and the
/// platform's resource agent and the DF behind it).
const ABORT_WAIT: Duration = rade_ontology::execution::WAIT_STEP;

/// A platform's answer to `abort-mission`.
struct AbortAnswer {
    job: u64,
    platform: String,
}

impl InitiatorHandler<DelegationAgent> for AbortAnswer {
    fn handle_inform(
        &mut self,
        a: &mut DelegationAgent,
        m: &AclMessage,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        match rade_ontology::execution::read_aborted(m.content.as_deref().unwrap_or("")) {
            Ok((_, _, records)) => a.abort_answered(self.job, &self.platform, Some(records), ctx),
            Err(e) => {
                tracing::warn!(agent = %ctx.aid(), "{}'s abort answer: {e}", self.platform);
                a.abort_answered(self.job, &self.platform, Some(Vec::new()), ctx);
            }
        }
    }
    /// Silence: the platform is lost.
    fn handle_timeout(
        &mut self,
        a: &mut DelegationAgent,
        _: &str,
        _: &rade_acl::protocol::Performatives,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        tracing::info!(agent = %ctx.aid(), "{} did not answer the abort: lost", self.platform);
        a.abort_answered(self.job, &self.platform, None, ctx);
    }
    fn handle_undeliverable(
        &mut self,
        a: &mut DelegationAgent,
        _: &str,
        reason: &str,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        tracing::info!(agent = %ctx.aid(), "{} is unreachable ({reason}): lost", self.platform);
        a.abort_answered(self.job, &self.platform, None, ctx);
    }
    /// A refusal or failure (it holds nothing of the mission, say) is an answer without
    /// records: the platform is there.
    fn handle_no_result(
        &mut self,
        a: &mut DelegationAgent,
        why: &str,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        tracing::info!(agent = %ctx.aid(), "abort on {}: {why}", self.platform);
        a.abort_answered(self.job, &self.platform, Some(Vec::new()), ctx);
    }
}
