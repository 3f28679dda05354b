//! Repair (issue 14; thesis section 4.2 steps 4 and 5), driven by the delegator that
//! started the mission: when the mission fails, every platform of its allocation is asked
//! to abort its part (`abort-mission`, [`crate::execution::acts`]): each stops, releases
//! the bookings of what did not run and answers with its records; one that does not answer
//! by the deadline is lost. What is not done ([`repair::plan`]) is then allocated again by
//! the same job machinery (lookups, auctions, search, DisCSP check, Delegation Protocol)
//! as a new mission among the platforms still able (the lost ones excluded), from the
//! latest time the records know of, and executed from then. The report keeps the first
//! allocation, one record per elementary node (the attempt that counted) and one
//! [`Repair`] per re-allocation. A mission that cannot be repaired fails with a
//! `not-started` record, and the reason, for every node left undone.

use super::*;
use crate::contents::MissionReport;
use crate::execution::repair::{self, Repair};
use crate::execution::Executed;

/// At most this many repairs of one mission (each one a new allocation and execution).
pub const MAX_REPAIRS: usize = 3;

/// What carries over from one allocation of a mission to its repair.
pub(super) struct Carry {
    /// The first allocation's result: the report's allocation and counters.
    original: AllocationResult,
    /// The mission's id as the operator knows it (the first allocation's).
    mission: String,
    /// The whole TST.
    tst: Node,
    /// Every record so far, merged (one per elementary node).
    records: Vec<Executed>,
    repairs: Vec<Repair>,
    /// The current allocation starts no earlier than this (0 for the first).
    pub(super) at: i64,
    /// Platforms lost so far: left out of every later allocation.
    lost: Vec<String>,
    /// When the current repair began (the failure's arrival).
    began: Instant,
}

/// Waiting for the platforms' answers to the abort.
pub(super) struct Aborting {
    carry: Box<Carry>,
    failure: String,
    waiting: Vec<String>,
    lost: Vec<String>,
}

impl Carry {
    /// The current repair's allocation was accepted: how long it took since the failure
    /// arrived.
    pub(super) fn accepted(&mut self) {
        let took = self.began.elapsed().as_millis() as u64;
        if let Some(r) = self.repairs.last_mut() {
            r.took_ms = took;
        }
    }
}

impl DelegationAgent {
    /// The mission of job `id` is over (`outcome`, with the records its root reported):
    /// answered, or repaired.
    pub(super) fn mission_over(
        &mut self,
        id: u64,
        mut result: AllocationResult,
        outcome: Result<(i64, i64), String>,
        executed: Vec<Executed>,
        ctx: &mut AgentContext<Self>,
    ) {
        let Some(job) = self.jobs.get_mut(&id) else {
            return;
        };
        let mission = job.mission.clone().unwrap_or_default();
        let mut carry = job.repair.take();
        if let Some(c) = carry.as_mut() {
            if let Some(r) = c.repairs.last_mut() {
                r.allocation = job.offered.clone();
                r.outcome = if outcome.is_ok() {
                    "completed"
                } else {
                    "failed"
                }
                .into();
            }
        }
        let why = match outcome {
            Ok((_, end)) => {
                let (mut original, records, repairs, id_) = match carry {
                    Some(c) => {
                        let records = repair::merge(c.records.into_iter().chain(executed));
                        (c.original, records, c.repairs, c.mission)
                    }
                    None => (result, executed, Vec::new(), mission),
                };
                original.mission = Some(MissionReport {
                    id: id_,
                    completed: true,
                    end: Some(end),
                    reason: None,
                    executed: records,
                    repairs,
                });
                self.finish_job(id, ctx, original);
                return;
            }
            Err(why) => why,
        };
        let repaired = carry.as_ref().map_or(0, |c| c.repairs.len());
        let carry = match carry {
            Some(mut c) => {
                c.records = repair::merge(c.records.drain(..).chain(executed));
                c.began = Instant::now();
                c
            }
            None => {
                result.mission = None;
                Box::new(Carry {
                    original: result,
                    mission: mission.clone(),
                    tst: job.tst.clone(),
                    records: repair::merge(executed),
                    repairs: Vec::new(),
                    at: 0,
                    lost: Vec::new(),
                    began: Instant::now(),
                })
            }
        };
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
        job.phase = Phase::Aborting(Box::new(Aborting {
            carry,
            failure: why,
            waiting: platforms.clone(),
            lost: Vec::new(),
        }));
        for p in platforms {
            let to = Self::aid(ctx, &names::interface(&p));
            let act = crate::execution::acts::abort_act(&mission);
            let msg = crate::execution::abort_request(&to, act, ABORT_WAIT);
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
            self.reallocate(id, *a, ctx);
        }
    }

    /// Every platform answered the abort (or is lost): what is not done is allocated again,
    /// as a new job answering the same request.
    fn reallocate(&mut self, id: u64, a: Aborting, ctx: &mut AgentContext<Self>) {
        let Aborting {
            mut carry,
            failure,
            lost,
            ..
        } = a;
        for p in &lost {
            if !carry.lost.contains(p) {
                carry.lost.push(p.clone());
            }
        }
        let plan = repair::plan(&carry.tst, &carry.records, carry.at);
        let Some(left) = plan.tst else {
            // Everything ran after all (the failure was of a node that counted elsewhere).
            let end = carry.records.iter().filter_map(|r| r.actual_end).max();
            self.mission_completed_late(id, carry, end, ctx);
            return;
        };
        let Some(old) = self.jobs.remove(&id) else {
            return;
        };
        retire_job(ctx, &self.team, &old);
        let k = carry.repairs.len() + 1;
        let mission = format!("{}/repair-{k}", carry.mission);
        carry.at = plan.at;
        carry.repairs.push(Repair {
            mission: mission.clone(),
            failure: failure.clone(),
            at: plan.at,
            lost: lost.clone(),
            reallocated: plan.reallocated.clone(),
            allocation: Vec::new(),
            outcome: "no-allocation".into(),
            reason: None,
            took_ms: 0,
        });
        tracing::info!(agent = %ctx.aid(), "repair {k} of {}: {:?} from {} without {:?}", carry.mission, plan.reallocated, plan.at, carry.lost);
        // The same request for what is left: the bound was the first allocation's target,
        // not a constraint of the mission (the TST's own constraints stay).
        let mut request = old.request.clone();
        request.tst = rade_tst::print(&left);
        request.exclude.extend(carry.lost.iter().cloned());
        request.exclude.sort();
        request.exclude.dedup();
        request.bound = None;
        request.tightest = false;
        let strategy = request.strategy.unwrap_or(AuctionStrategy::ALL[0]);
        let settings = settings_of(&request, strategy, request.time_limit);
        let dist = self.distribution(&request);
        match new_search(&self.team, &left, settings, dist) {
            Ok(search) => {
                let mut job = Job::answering(old.cid, old.initiator, request, left, Some(search));
                if old.request.strategy.is_none() {
                    job.strategies = AuctionStrategy::ALL[1..].to_vec();
                }
                job.mission = Some(mission);
                job.repair = Some(carry);
                // A new job number: what platforms learnt for the failed job (bids, the
                // capability lookups, its subtree searches) is not this one's.
                let id = self.id();
                self.jobs.insert(id, job);
                ctx.schedule(Duration::ZERO, id);
            }
            Err(e) => {
                let job = Job::answering(old.cid, old.initiator, old.request, old.tst, None);
                self.jobs.insert(id, job);
                let why = format!("no repair: {e}");
                if let Some(r) = carry.repairs.last_mut() {
                    r.reason = Some(why.clone());
                }
                self.mission_failed(id, carry, format!("{failure}; {why}"), ctx);
            }
        }
    }

    /// A repair job found no allocation (or could not delegate one): the mission fails.
    pub(super) fn repair_unallocated(
        &mut self,
        id: u64,
        mut carry: Box<Carry>,
        why: String,
        ctx: &mut AgentContext<Self>,
    ) {
        let failure = carry
            .repairs
            .last()
            .map(|r| r.failure.clone())
            .unwrap_or_default();
        if let Some(r) = carry.repairs.last_mut() {
            r.reason = Some(why.clone());
            r.took_ms = carry.began.elapsed().as_millis() as u64;
        }
        let lost = if carry.lost.is_empty() {
            String::new()
        } else {
            format!(" without {}", carry.lost.join(", "))
        };
        self.mission_failed(id, carry, format!("{failure}; no repair{lost}: {why}"), ctx);
    }

    /// The mission failed for good: the report says which nodes were not done, and why.
    fn mission_failed(
        &mut self,
        id: u64,
        carry: Box<Carry>,
        why: String,
        ctx: &mut AgentContext<Self>,
    ) {
        let Carry {
            mut original,
            mission,
            tst,
            records,
            repairs,
            ..
        } = *carry;
        let planned: HashMap<&str, &Entry> = original
            .nodes
            .iter()
            .chain(repairs.iter().flat_map(|r| r.allocation.iter()))
            .map(|e| (e.node.as_str(), e))
            .collect();
        let seen: std::collections::HashSet<&str> =
            records.iter().map(|r| r.node.as_str()).collect();
        let mut left = Vec::new();
        for n in tst.walk().into_iter().filter(|n| n.is_leaf()) {
            if seen.contains(n.name.as_str()) {
                continue;
            }
            let e = planned.get(n.name.as_str());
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
        let mut executed = records;
        executed.extend(left);
        original.mission = Some(MissionReport {
            id: mission,
            completed: false,
            end: None,
            reason: Some(why),
            executed,
            repairs,
        });
        self.finish_job(id, ctx, original);
    }

    /// Every node turned out done when the abort's records came in.
    fn mission_completed_late(
        &mut self,
        id: u64,
        carry: Box<Carry>,
        end: Option<i64>,
        ctx: &mut AgentContext<Self>,
    ) {
        let Carry {
            mut original,
            mission,
            records,
            repairs,
            ..
        } = *carry;
        original.mission = Some(MissionReport {
            id: mission,
            completed: true,
            end,
            reason: None,
            executed: records,
            repairs,
        });
        self.finish_job(id, ctx, original);
    }
}

/// How long the delegator waits for a platform's answer to an abort (one hop, and the
/// platform's resource agent and the DF behind it).
const ABORT_WAIT: Duration = crate::execution::WAIT_STEP;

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
        match crate::execution::acts::read_aborted(m.content.as_deref().unwrap_or("")) {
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
