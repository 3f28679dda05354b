//! Mixed initiative (issue 14; thesis section 4.2 step 3 and section 6.3.2): what an
//! operator says to each allocation its delegator is about to have executed. The
//! delegator's [`Judge`] sees the [`Proposal`] (the platforms' completed allocation) and
//! answers a [`Verdict`]: approve it; reject it, and the search goes on to the next
//! consistent allocation; or reject it *and* add a constraint, a deadline on the mission,
//! after which the delegator allocates again under it (its search with the bound, with
//! backjumping as configured), as section 6.3.2's operator does with 30 minutes. The
//! rejection travels to the platforms as `reject-proposal` with the reason.
//!
//! Pre-assigned platforms and other constraints are written in the TST (`N.P = P1`,
//! `where` clauses); aborting a running mission is `abort-mission` to the delegator
//! (see [`rade_ontology::delegation::operator_abort_act`]).

use std::time::Duration;

use rade_allocate::{AuctionStrategy, Entry};
use rade_runtime::AgentContext;

use super::allocator::retire_job;
use super::{new_search, settings_of, DelegationAgent, Job};

/// An allocation the platforms proposed, as the operator sees it.
#[derive(Debug, Clone, Copy)]
pub struct Proposal<'a> {
    /// Every node with its platform and times (and the parameters the platforms chose).
    pub entries: &'a [Entry],
    /// When it would end.
    pub makespan: i64,
    /// How many allocations were offered in this job, this one included.
    pub offered: u64,
    /// The deadline in force (the request's bound, or the last one added).
    pub bound: Option<i64>,
}

/// What the operator says to a proposal.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Verdict {
    Approve,
    /// Reject with a reason: the next consistent allocation is offered.
    Reject(String),
    /// Reject with a reason and add the deadline `root.TE <= deadline`: the delegator
    /// allocates again under it.
    Deadline {
        deadline: i64,
        reason: String,
    },
}

/// The operator's judgement of proposals (it may keep state: a script, a person's
/// answers).
pub type Judge = Box<dyn FnMut(&Proposal<'_>) -> Verdict + Send>;

/// A judge that approves everything.
pub fn approve_everything() -> Judge {
    Box::new(|_| Verdict::Approve)
}

/// A scripted operator: the verdicts in order, one per proposal, then approval.
pub fn scripted(verdicts: impl IntoIterator<Item = Verdict>) -> Judge {
    let mut v: std::collections::VecDeque<Verdict> = verdicts.into_iter().collect();
    Box::new(move |_| v.pop_front().unwrap_or(Verdict::Approve))
}

impl DelegationAgent {
    /// With this operator's judgement of proposals (replaces the approval policy).
    pub fn with_judge(mut self, judge: Judge) -> Self {
        self.judge = judge;
        self
    }

    /// The operator rejected job `id`'s proposal and added deadline `deadline`: the job
    /// allocates again under it (its counts carry over).
    pub(super) fn constrained(&mut self, id: u64, deadline: i64, ctx: &mut AgentContext<Self>) {
        let Some(old) = self.jobs.remove(&id) else {
            return;
        };
        retire_job(ctx, &self.team, &old);
        tracing::info!(agent = %ctx.aid(), "job {id}: the operator added the deadline {deadline}; allocating again");
        let mut request = old.request.clone();
        request.bound = Some(request.bound.map_or(deadline, |b| b.min(deadline)));
        request.tightest = false;
        let strategy = request.strategy.unwrap_or(AuctionStrategy::ALL[0]);
        let settings = settings_of(&request, strategy, request.time_limit);
        let dist = self.distribution(&request);
        let (search, refuted) = match new_search(&self.team_for(&request), &old.tst, settings, dist)
        {
            Ok(s) => (Some(s), None),
            Err(e) => (None, Some(e)),
        };
        let mut job = Job::answering(
            old.cid.clone(),
            old.initiator.clone(),
            request,
            old.tst.clone(),
            search,
        );
        job.counters = old.counters;
        job.lookups = old.lookups;
        job.delegations = old.delegations;
        job.check_rejections = old.check_rejections;
        job.discsp_checks = old.discsp_checks;
        job.mission = old.mission.clone();
        job.repair = old.repair;
        if old.request.strategy.is_none() {
            job.strategies = AuctionStrategy::ALL[1..].to_vec();
        }
        let id = self.id();
        match refuted {
            None => {
                self.jobs.insert(id, job);
                ctx.schedule(Duration::ZERO, id);
            }
            Some(e) => {
                let result = job.result(true, None, Vec::new());
                self.jobs.insert(id, job);
                tracing::info!(agent = %ctx.aid(), "no allocation meets the deadline {deadline}: {e}");
                self.finish_job(id, ctx, result);
            }
        }
    }
}
