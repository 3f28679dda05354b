//! The delegator's side of the Delegation Protocol (section 5.3.2, an extension of
//! `fipa-contract-net`): the allocation offered to the root's platform, its proposal
//! approved or rejected, and the next allocation taken after a refusal.

use std::time::Duration;

use rade_acl::protocol::Decision;
use rade_acl::{content, AclMessage, Performative, Protocol};
use rade_allocate::{Entry, Outcome, Settings};
use rade_ontology::allocation::{AllocationResult, DisCspMode};
use rade_ontology::delegation::{delegate_act, read_proposal};
use rade_ontology::names;
use rade_ontology::resource::ONTOLOGY;
use rade_runtime::{AgentContext, InitiatorHandler};

use super::{me_of, AfterCheck, DelegationAgent, Phase, Proposal, Verdict};

impl DelegationAgent {
    /// Offers the current search's allocation to the platform allocated the root.
    pub(super) fn delegate_current(&mut self, id: u64, ctx: &mut AgentContext<Self>) {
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
                parameters: Vec::new(),
            })
            .collect();
        if entries.is_empty() {
            self.fail_job(id, ctx, "an empty allocation");
            return;
        }
        job.offered = entries;
        job.rescheduled = None;
        if job.request.discsp != DisCspMode::Off {
            let platform_of: Vec<Option<usize>> = nodes.iter().map(|a| Some(a.platform)).collect();
            self.start_discsp(id, &platform_of, AfterCheck::Delegate, ctx);
            return;
        }
        self.send_cfp(id, ctx);
    }

    /// Sends the offered allocation's `cfp` to the platform allocated the root.
    pub(super) fn send_cfp(&mut self, id: u64, ctx: &mut AgentContext<Self>) {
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
        let asked = job.request.mission.clone();
        let mission = job
            .mission
            .get_or_insert_with(|| asked.unwrap_or_else(|| uuid::Uuid::new_v4().to_string()))
            .clone();
        let act = delegate_act(&job.tst, &entries, Some(&mission), job.request.execute);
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
    pub(super) fn delegation_failed(&mut self, id: u64, why: &str, ctx: &mut AgentContext<Self>) {
        let Some(job) = self.jobs.get_mut(&id) else {
            return;
        };
        if !matches!(job.phase, Phase::Delegating) {
            return;
        }
        tracing::info!(agent = %ctx.aid(), "delegation {} of job {id} failed: {why}", job.delegations);
        if job
            .request
            .attempts
            .is_some_and(|a| job.delegations + job.check_rejections >= u64::from(a))
        {
            // The request's cap, not the allocations, ran out: say so.
            tracing::info!(
                agent = %ctx.aid(),
                "job {id}: {} allocations were offered and none was taken (the :attempts cap)",
                job.delegations
            );
            let mut result = job.result(false, None, Vec::new());
            result.capped = true;
            self.finish_job(id, ctx, result);
            return;
        }
        // A platform of this allocation was found lost: the search starts again, its
        // auctions without that platform (`DelegationAgent::lost`), rather than take the
        // next allocation of a search whose earlier decisions still count on it.
        let lost = &self.lost;
        let uses_lost = !lost.is_empty()
            && job.search.as_ref().is_some_and(|c| {
                c.with_dependent(|o, s| {
                    s.allocated()
                        .iter()
                        .flatten()
                        .any(|&p| p < o.model.platforms() && lost.contains(o.model.name(p)))
                })
            });
        let restart = if uses_lost {
            job.search.as_ref().map(|c| {
                c.with_dependent(|_, s| Settings {
                    time_limit: s.time_left(),
                    ..*s.settings()
                })
            })
        } else {
            None
        };
        match restart {
            Some(settings) => {
                let dist = me_of(&self.team, &self.platform, &job.request);
                let team = super::team_of(&self.team, &self.view, &job.request);
                match super::new_search(&team, &job.tst, settings, dist) {
                    Ok(fresh) => {
                        tracing::info!(agent = %ctx.aid(), "job {id}: a platform of the allocation was lost; searching again without it");
                        job.bids.clear();
                        job.search = Some(fresh);
                    }
                    Err(e) => {
                        let why = format!("searching again without the lost platforms: {e}");
                        self.fail_job(id, ctx, &why);
                        return;
                    }
                }
            }
            None => {
                if let Some(s) = job.search.as_mut() {
                    s.with_dependent_mut(|_, s| s.next());
                }
            }
        }
        job.phase = Phase::Searching;
        job.resumed = true;
        if job.request.tightest {
            // The next allocation is not known to be the tightest.
            job.proven = Some(false);
        }
        self.advance(id, ctx);
    }

    pub(super) fn delegation_done(&mut self, id: u64, ctx: &mut AgentContext<Self>) {
        let Some(job) = self.jobs.get(&id) else {
            return;
        };
        let planned = job.search.as_ref().and_then(|c| {
            c.with_dependent(|_, s| match s.outcome() {
                Some(Outcome::Allocated { makespan, .. }) => Some(*makespan),
                _ => None,
            })
        });
        // The platforms' own schedule, if their constraints moved it.
        let makespan = job.rescheduled.or(planned);
        let result = job.result(true, makespan, job.offered.clone());
        // Every platform of the allocation brings its DF description up to date with its
        // new bookings (where it will be, when it is free), so that the next mission is
        // allocated around this one; the answer waits for them (at most a response time).
        let mut platforms: Vec<String> = job.offered.iter().map(|e| e.platform.clone()).collect();
        platforms.sort();
        platforms.dedup();
        let Some(job) = self.jobs.get_mut(&id) else {
            return;
        };
        job.phase = Phase::Publishing(platforms.len(), Box::new(result));
        for p in platforms {
            let to = Self::aid(ctx, &names::interface(&p));
            let msg =
                rade_ontology::resource::request(&to, rade_ontology::resource::publish_state_act());
            if let Err(e) = ctx.initiate(Protocol::Request, msg, Republish { job: id }) {
                tracing::warn!(agent = %ctx.aid(), "publish-state to {p}: {e}");
                self.republished(id, ctx);
            }
        }
    }

    /// One platform's DF description is up to date (or could not be): once all are, the
    /// mission executes, or the job answers.
    fn republished(&mut self, id: u64, ctx: &mut AgentContext<Self>) {
        let Some(job) = self.jobs.get_mut(&id) else {
            return;
        };
        let Phase::Publishing(left, _) = &mut job.phase else {
            return;
        };
        *left = left.saturating_sub(1);
        if *left > 0 {
            return;
        }
        let Phase::Publishing(_, result) = std::mem::replace(&mut job.phase, Phase::Delegating)
        else {
            return;
        };
        if job.request.execute {
            self.start_mission(id, *result, ctx);
            return;
        }
        self.finish_job(id, ctx, *result);
    }

    /// How long job `id`'s execution is awaited: a step per level of its TST and two more,
    /// and against the wall clock (`--realtime`) the mission's planned time too.
    pub(super) fn execution_wait(&self, id: u64) -> Duration {
        let Some(job) = self.jobs.get(&id) else {
            return rade_ontology::execution::WAIT_STEP;
        };
        let mut within =
            rade_ontology::execution::WAIT_STEP * rade_ontology::execution::levels(&job.tst);
        let makespan = job.offered.iter().map(|e| e.end).max();
        if let (Some(f), Some(m)) = (job.request.realtime, makespan) {
            within += Duration::from_secs_f64((m.max(0) as f64 / f).min(86_400.0));
        }
        within
    }

    /// The accepted allocation executes: the root's platform is asked to start the root
    /// at virtual time 0; the job answers when the mission is over.
    fn start_mission(&mut self, id: u64, result: AllocationResult, ctx: &mut AgentContext<Self>) {
        let Some(job) = self.jobs.get_mut(&id) else {
            return;
        };
        let (Some(root), Some(mission)) = (job.offered.first().cloned(), job.mission.clone())
        else {
            self.finish_job(id, ctx, result);
            return;
        };
        if let Some(why) = job.aborted.clone() {
            // Aborted by the operator before it started: nothing runs.
            let carry = job.repair.take().unwrap_or_else(|| {
                Box::new(super::repair::Carry::new(
                    mission.clone(),
                    job.tst.clone(),
                    Some(result.clone()),
                ))
            });
            self.mission_failed(id, carry, why, ctx);
            return;
        }
        job.running = Some(result.clone());
        let realtime = job.request.realtime;
        job.phase = Phase::Executing;
        // Each level waits one step less than the one above it.
        let within = self.execution_wait(id);
        let Some(job) = self.jobs.get_mut(&id) else {
            return;
        };
        // A repair starts from the latest time its records know of.
        let at = job.repair.as_ref().map_or(0, |c| c.at);
        if let Some(c) = job.repair.as_mut() {
            c.accepted();
        }
        // The mission's monitor, asked by late actions (a repair's replaces the last one,
        // whose decisions the mission's report keeps).
        let (tst, nodes, bound) = (job.tst.clone(), result.nodes.clone(), job.request.bound);
        let before = self.monitor_mission(id, &mission, &tst, &nodes, at, bound);
        if let Some(c) = self.jobs.get_mut(&id).and_then(|j| j.repair.as_mut()) {
            c.deviations.extend(before);
        }
        let me = ctx
            .aid()
            .name
            .split('@')
            .next()
            .unwrap_or_default()
            .to_string();
        let to = Self::aid(ctx, &names::interface(&root.platform));
        let msg = rade_ontology::execution::start_request(
            &to,
            &mission,
            &root.node,
            at,
            within,
            realtime,
            Some(&me),
        );
        let handler = MissionRun {
            job: id,
            result: Some(result),
            platform: root.platform,
            silent: Vec::new(),
        };
        if let Err(e) = ctx.initiate(Protocol::Request, msg, handler) {
            self.fail_job(id, ctx, &format!("cannot start the mission: {e}"));
        }
    }
}

/// A platform's `publish-state` after the delegation.
struct Republish {
    job: u64,
}

impl InitiatorHandler<DelegationAgent> for Republish {
    fn handle_inform(
        &mut self,
        a: &mut DelegationAgent,
        _: &AclMessage,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        a.republished(self.job, ctx);
    }
    fn handle_no_result(
        &mut self,
        a: &mut DelegationAgent,
        why: &str,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        tracing::warn!(agent = %ctx.aid(), "publish-state: {why}");
        a.republished(self.job, ctx);
    }
}

/// The operator's `start-node` of the mission's root.
struct MissionRun {
    job: u64,
    result: Option<AllocationResult>,
    platform: String,
    /// Platforms the failure found silent.
    silent: Vec<String>,
}

impl MissionRun {
    fn over(
        &mut self,
        a: &mut DelegationAgent,
        outcome: Result<(i64, i64), String>,
        executed: Vec<rade_allocate::Executed>,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        let Some(result) = self.result.take() else {
            return;
        };
        let silent = std::mem::take(&mut self.silent);
        a.mission_over(self.job, result, outcome, executed, silent, ctx);
    }
}

impl InitiatorHandler<DelegationAgent> for MissionRun {
    fn handle_inform(
        &mut self,
        a: &mut DelegationAgent,
        m: &AclMessage,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        match rade_ontology::execution::read_outcome(m.content.as_deref().unwrap_or("")) {
            Ok((_, o, ex)) => self.over(a, o, ex, ctx),
            Err(e) => self.over(a, Err(format!("an unreadable end: {e}")), Vec::new(), ctx),
        }
    }
    fn handle_failure(
        &mut self,
        a: &mut DelegationAgent,
        m: &AclMessage,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        let text = m.content.as_deref().unwrap_or("");
        self.silent = rade_ontology::execution::silent_of(text);
        match rade_ontology::execution::read_outcome(text) {
            Ok((_, o, ex)) => self.over(a, o, ex, ctx),
            Err(_) => self.over(
                a,
                Err(format!("{} did not execute: {text}", self.platform)),
                Vec::new(),
                ctx,
            ),
        }
    }
    fn handle_no_result(
        &mut self,
        a: &mut DelegationAgent,
        why: &str,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        let why = format!("{} stopped answering ({why})", self.platform);
        self.silent = vec![self.platform.clone()];
        self.over(a, Err(why), Vec::new(), ctx);
    }
}

/// The delegator's Contract Net with the platform allocated the root.
pub(super) struct TopDelegation {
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
            (Err(e), _) => Verdict::Reject(format!("an unreadable proposal: {e}")),
            (_, None) => Verdict::Reject("the job is over".to_string()),
            (Ok(entries), Some(job)) => {
                if !same_allocation(entries, &job.offered) {
                    Verdict::Reject("the proposal is not the allocation offered".to_string())
                } else {
                    let proposal = Proposal {
                        entries,
                        makespan: job
                            .rescheduled
                            .unwrap_or_else(|| entries.iter().map(|e| e.end).max().unwrap_or(0)),
                        offered: job.delegations,
                        bound: job.request.bound,
                    };
                    (a.judge)(&proposal)
                }
            }
        };
        let verdict = match verdict {
            Verdict::Approve => Ok(()),
            Verdict::Reject(why) => Err((why, None)),
            Verdict::Deadline { deadline, reason } => Err((reason, Some(deadline))),
        };
        match verdict {
            Ok(()) => {
                // The offer as the platforms completed it: with their parameters' values.
                if let (Ok(entries), Some(job)) = (proposed, a.jobs.get_mut(&self.job)) {
                    for e in job.offered.iter_mut() {
                        if let Some(p) = entries.iter().find(|p| p.node == e.node) {
                            e.parameters = p.parameters.clone();
                        }
                    }
                }
                // With `:execute`, the Delegation Protocol's result is the execution: it is
                // awaited as long as the mission's start is, and the mission starts now
                // (the platforms hand over as the acceptance reaches them; a start that
                // comes first waits for its hand-over).
                let execute = a.jobs.get(&self.job).is_some_and(|j| j.request.execute);
                if execute {
                    let within = a.execution_wait(self.job);
                    let cid = p.conversation_id.clone().unwrap_or_default();
                    if let Err(e) = ctx.set_result_within(&cid, within) {
                        tracing::warn!(agent = %ctx.aid(), "delegation: {e}");
                    }
                    a.delegation_done(self.job, ctx);
                }
                vec![Decision::Accept(None)]
            }
            Err((why, deadline)) => {
                match deadline {
                    None => a.delegation_failed(self.job, &format!("not approved: {why}"), ctx),
                    Some(d) => a.constrained(self.job, d, ctx),
                }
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
        m: &AclMessage,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        if a.jobs.get(&self.job).is_some_and(|j| j.request.execute) {
            // The root's sub-TST executed, as its platform reports it (the mission's own
            // report comes by its start, with the platforms found silent).
            tracing::debug!(agent = %ctx.aid(), "delegation of job {} reported: {}", self.job, m.content.as_deref().unwrap_or(""));
            return;
        }
        a.delegation_done(self.job, ctx);
    }
    fn handle_no_result(
        &mut self,
        a: &mut DelegationAgent,
        why: &str,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        // After the acceptance of an executed allocation the job is past delegating:
        // a failure reports the execution, which the mission's start reports too.
        a.delegation_failed(self.job, why, ctx);
    }
}

/// The same nodes on the same platforms at the same times (the parameters a proposal adds,
/// the values the platforms chose, are not compared).
pub(super) fn same_allocation(a: &[Entry], b: &[Entry]) -> bool {
    let key = |e: &Entry| (e.node.clone(), e.platform.clone(), e.start, e.end);
    let mut a: Vec<_> = a.iter().map(key).collect();
    let mut b: Vec<_> = b.iter().map(key).collect();
    a.sort();
    b.sort();
    a == b
}
