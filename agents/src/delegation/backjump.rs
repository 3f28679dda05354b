//! Section 5.4.9's backjumping protocol by ACL ([`rade_ontology::backjumping`]): a delegator asks
//! the failure point allocator whether the failure point fits with parts of the network
//! disconnected (`activate-failure-point`) and asks the platform in charge of a branch to
//! search downwards in it (`search-downwards`); the allocator answers from its paused
//! search, and the asked platform runs Search Downwards over its own part, asking the
//! allocator itself. The search's side is `rade_allocate::FailurePoint`.

use std::time::{Duration, Instant};

use rade_acl::{content, AclMessage, Protocol};
use rade_allocate::{Counters, UpDown, UpDownStep};
use rade_ontology::backjumping::{
    backjump_point_answer, fits_answer, read_backjump_point, read_fits_answer, DownwardsRequest,
    FitsQuestion,
};
use rade_ontology::names;
use rade_ontology::subtree::Extra;
use rade_runtime::{AgentContext, InitiatorHandler, Reply};

use super::in_charge::allocation_request;
use super::{DelegationAgent, Phase, LEASE};

/// A Search Downwards this platform runs for another's delegator.
pub(super) struct Downwards {
    m: UpDown,
    request: DownwardsRequest,
    /// The request's conversation and initiator, for the answer.
    cid: String,
    initiator: String,
    /// The step to take when the job's timer fires (the answer cannot go out before the
    /// request's `agree`).
    next: Option<UpDownStep>,
}

/// Whose question a `activate-failure-point` or `search-downwards` was.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum For {
    /// The job's search ([`Search::supply_fits`], [`Search::supply_downwards`]).
    Search,
    /// The job's Search Downwards for another delegator.
    Downwards,
}

impl DelegationAgent {
    /// This station's name as other platforms address it (`{name}-interface`).
    fn station(&self, ctx: &AgentContext<Self>) -> String {
        self.platform.clone().unwrap_or_else(|| {
            names::platform_of(&ctx.aid().name)
                .unwrap_or(&ctx.aid().name)
                .to_string()
        })
    }

    /// How long a question of this protocol may take to be answered.
    fn question_time(ctx: &AgentContext<Self>) -> Duration {
        ctx.platform().timeouts().response + Duration::from_secs(5)
    }

    /// [`Step::NeedFits`]: the question goes to the failure point allocator that reported
    /// the failure point to this job.
    pub(super) fn ask_fits(
        &mut self,
        id: u64,
        failure: usize,
        disconnected: &[usize],
        then: For,
        ctx: &mut AgentContext<Self>,
    ) {
        let Some(job) = self.jobs.get_mut(&id) else {
            return;
        };
        let target = match then {
            For::Search => job.failure_allocator.clone(),
            For::Downwards => match &job.phase {
                Phase::Downwards(d) => {
                    Some((d.request.allocator.clone(), d.request.allocator_handle))
                }
                _ => None,
            },
        };
        let Some(search) = job.search.as_ref() else {
            return;
        };
        let (name, gone) = search.with_dependent(|_, s| {
            let order = s.order();
            (
                order[failure].name.clone(),
                disconnected
                    .iter()
                    .map(|&d| order[d].name.clone())
                    .collect::<Vec<_>>(),
            )
        });
        let Some((allocator, handle)) = target else {
            self.fits_answered(id, then, None, ctx);
            return;
        };
        if then == For::Search {
            job.phase = Phase::Backjumping;
        }
        let q = FitsQuestion {
            handle,
            failure: name.clone(),
            disconnected: gone,
        };
        let to = Self::aid(ctx, &names::interface(&allocator));
        let msg = allocation_request(&to, q.to_act(), Some(Self::question_time(ctx)));
        let handler = FitsAsk {
            job: id,
            failure: name,
            then,
        };
        if let Err(e) = ctx.initiate(Protocol::Request, msg, handler) {
            tracing::warn!(agent = %ctx.aid(), "activate-failure-point: {e}");
            self.fits_answered(id, then, None, ctx);
        }
    }

    /// The failure point allocator answered (`None`: it did not, or not usably).
    fn fits_answered(
        &mut self,
        id: u64,
        then: For,
        fits: Option<bool>,
        ctx: &mut AgentContext<Self>,
    ) {
        let Some(job) = self.jobs.get_mut(&id) else {
            return;
        };
        match then {
            For::Search => {
                if !matches!(job.phase, Phase::Backjumping) {
                    return;
                }
                if let Some(search) = job.search.as_mut() {
                    search.with_dependent_mut(|_, s| s.supply_fits(fits));
                }
                job.phase = Phase::Searching;
                self.advance(id, ctx);
            }
            For::Downwards => {
                let Phase::Downwards(d) = &mut job.phase else {
                    return;
                };
                let Some(fits) = fits else {
                    self.downwards_done(id, None, ctx);
                    return;
                };
                let Some(search) = job.search.as_ref() else {
                    return;
                };
                let step = search.with_dependent(|_, s| d.m.answer(s, fits));
                self.drive_downwards(id, step, ctx);
            }
        }
    }

    /// [`Step::NeedDownwards`]: ask the platform in charge of `branch` to search downwards
    /// in it (`mine`: this job's search is the failure point allocator).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn ask_downwards(
        &mut self,
        id: u64,
        branch: usize,
        platform: usize,
        failure: usize,
        mine: bool,
        disconnected: &[usize],
        then: For,
        ctx: &mut AgentContext<Self>,
    ) {
        let station = self.station(ctx);
        let team = self.team.clone();
        let Some(job) = self.jobs.get_mut(&id) else {
            return;
        };
        let allocator = match (then, &job.phase) {
            (For::Downwards, Phase::Downwards(d)) => {
                Some((d.request.allocator.clone(), d.request.allocator_handle))
            }
            (For::Downwards, _) => None,
            (For::Search, _) if mine => Some((station, id)),
            (For::Search, _) => job.failure_allocator.clone(),
        };
        let Some(search) = job.search.as_ref() else {
            return;
        };
        let held = search.with_dependent(|o, _| o.remote.borrow().get(&branch).copied());
        let (names, left) = search.with_dependent(|_, s| {
            let order = s.order();
            (
                (
                    order[branch].name.clone(),
                    order[failure].name.clone(),
                    disconnected
                        .iter()
                        .map(|&d| order[d].name.clone())
                        .collect::<Vec<_>>(),
                ),
                s.time_left(),
            )
        });
        let (Some((allocator, allocator_handle)), Some((p, handle))) = (allocator, held) else {
            self.downwards_answered(id, then, None, ctx);
            return;
        };
        if p != platform {
            self.downwards_answered(id, then, None, ctx);
            return;
        }
        if then == For::Search {
            job.phase = Phase::Backjumping;
        }
        let (branch_name, failure_name, gone) = names;
        let r = DownwardsRequest {
            handle,
            branch: branch_name,
            failure: failure_name,
            allocator,
            allocator_handle,
            disconnected: gone,
        };
        let to = Self::aid(ctx, &names::interface(team.name(platform)));
        let within = left + Self::question_time(ctx);
        let msg = allocation_request(&to, r.to_act(), Some(within));
        if let Err(e) = ctx.initiate(Protocol::Request, msg, DownAsk { job: id, then }) {
            tracing::warn!(agent = %ctx.aid(), "search-downwards: {e}");
            self.downwards_answered(id, then, None, ctx);
        }
    }

    /// The platform in charge of the branch answered with the backjump point (`None`: not
    /// usably).
    fn downwards_answered(
        &mut self,
        id: u64,
        then: For,
        answer: Option<(Option<String>, Counters, Extra)>,
        ctx: &mut AgentContext<Self>,
    ) {
        let Some(job) = self.jobs.get_mut(&id) else {
            return;
        };
        let point_name = match answer {
            Some((point, work, extra)) => {
                job.counters.add(&work);
                job.lookups += extra.lookups;
                job.cached_bids += extra.cached_bids;
                job.discsp_checks += extra.discsp_checks;
                job.awcs_invocations += extra.awcs_invocations;
                job.check_rejections += extra.check_rejections;
                point
            }
            None => None,
        };
        let Some(search) = job.search.as_mut() else {
            return;
        };
        let point = point_name.as_ref().and_then(|n| {
            search.with_dependent(|_, s| s.order().iter().position(|x| &x.name == n))
        });
        match then {
            For::Search => {
                if !matches!(job.phase, Phase::Backjumping) {
                    return;
                }
                search.with_dependent_mut(|_, s| s.supply_downwards(point));
                job.phase = Phase::Searching;
                self.advance(id, ctx);
            }
            For::Downwards => {
                if matches!(job.phase, Phase::Downwards(_)) {
                    self.downwards_done(id, point, ctx);
                }
            }
        }
    }

    /// `(activate-failure-point ...)`: answered from the job's search if it is paused at
    /// that failure point.
    pub(super) fn serve_fits(&mut self, ctx: &AgentContext<Self>, q: FitsQuestion) -> Reply {
        let refuse =
            |why: String| Reply::Refuse(content::reason(None, "unrecognised-value", Some(&why)));
        let Some(search) = self.jobs.get_mut(&q.handle).and_then(|j| j.search.as_mut()) else {
            return refuse(format!("no allocation job {} is kept here", q.handle));
        };
        let fits = search.with_dependent_mut(|_, s| {
            let order = s.order();
            let failure = order.iter().position(|n| n.name == q.failure)?;
            let gone: Vec<usize> = q
                .disconnected
                .iter()
                .map(|g| order.iter().position(|n| &n.name == g))
                .collect::<Option<_>>()?;
            s.fits_for(failure, &gone)
        });
        match fits {
            Some(fits) => {
                let action = content::action(ctx.aid(), q.to_act());
                Reply::Inform(content::result(&action, fits_answer(&q.failure, fits)))
            }
            None => refuse(format!(
                "allocation job {} is not paused at failure point {} (or the question names a node the TST does not have)",
                q.handle, q.failure
            )),
        }
    }

    /// `(search-downwards ...)`: Search Downwards in a branch of a subtree this platform
    /// allocated for the asking delegator.
    pub(super) fn serve_downwards(
        &mut self,
        ctx: &mut AgentContext<Self>,
        opening: &AclMessage,
        r: DownwardsRequest,
    ) -> Reply {
        let refuse =
            |why: String| Reply::Refuse(content::reason(None, "unrecognised-value", Some(&why)));
        let Some(job) = self.jobs.get_mut(&r.handle) else {
            return refuse(format!("no subtree search {} is kept here", r.handle));
        };
        if job.sub.is_none()
            || job.initiator != opening.sender_name()
            || !matches!(job.phase, Phase::Idle)
        {
            return refuse(format!(
                "subtree search {} is not yours, or not waiting for an activation",
                r.handle
            ));
        }
        let Some(search) = job.search.as_ref() else {
            return Reply::Failure(content::reason(None, "internal-error", None));
        };
        let started = search.with_dependent(|_, s| {
            let order = s.order();
            let at = |n: &str| order.iter().position(|x| x.name == n);
            let gone: Option<Vec<usize>> = r.disconnected.iter().map(|g| at(g)).collect();
            s.downwards(at(&r.failure)?, at(&r.branch)?, gone?)
        });
        let id = r.handle;
        let Some((m, step)) = started else {
            return refuse(format!(
                "{} is not a composite node of the subtree allocated here (or a name is unknown)",
                r.branch
            ));
        };
        job.phase = Phase::Downwards(Box::new(Downwards {
            m,
            request: r,
            cid: opening.conversation_id.clone().unwrap_or_default(),
            initiator: opening.sender_name().to_string(),
            next: Some(step),
        }));
        ctx.schedule(Duration::ZERO, DOWNWARDS | id);
        Reply::Later
    }

    /// The timer of a Search Downwards served here: take its next step.
    pub(super) fn downwards_timer(&mut self, id: u64, ctx: &mut AgentContext<Self>) {
        let step = match self.jobs.get_mut(&id).map(|j| &mut j.phase) {
            Some(Phase::Downwards(d)) => d.next.take(),
            _ => None,
        };
        if let Some(step) = step {
            self.drive_downwards(id, step, ctx);
        }
    }

    /// Runs a Search Downwards served here until it asks another platform or is done.
    fn drive_downwards(&mut self, id: u64, step: UpDownStep, ctx: &mut AgentContext<Self>) {
        let Some(job) = self.jobs.get_mut(&id) else {
            return;
        };
        match step {
            UpDownStep::Ask(gone) => {
                job.counters.failure_point_activations += 1;
                let failure = match &job.phase {
                    Phase::Downwards(d) => d.m.failure(),
                    _ => return,
                };
                self.ask_fits(id, failure, &gone, For::Downwards, ctx);
            }
            UpDownStep::Delegated {
                branch,
                platform,
                kept,
            } => {
                job.counters.downward_searches += 1;
                let failure = match &job.phase {
                    Phase::Downwards(d) => d.m.failure(),
                    _ => return,
                };
                self.ask_downwards(
                    id,
                    branch,
                    platform,
                    failure,
                    false,
                    &kept,
                    For::Downwards,
                    ctx,
                );
            }
            UpDownStep::Done(point) => self.downwards_done(id, point, ctx),
            UpDownStep::Above(_) => self.downwards_done(id, None, ctx),
        }
    }

    /// A Search Downwards served here is over: answer with the point found.
    fn downwards_done(&mut self, id: u64, point: Option<usize>, ctx: &mut AgentContext<Self>) {
        let Some(job) = self.jobs.get_mut(&id) else {
            return;
        };
        let Phase::Downwards(d) = std::mem::replace(&mut job.phase, Phase::Idle) else {
            return;
        };
        let name = point.and_then(|p| {
            job.search
                .as_ref()
                .map(|s| s.with_dependent(|_, s| s.order()[p].name.clone()))
        });
        let work = std::mem::take(&mut job.counters);
        let extra = Extra {
            lookups: std::mem::take(&mut job.lookups),
            cached_bids: std::mem::take(&mut job.cached_bids),
            discsp_checks: std::mem::take(&mut job.discsp_checks),
            awcs_invocations: std::mem::take(&mut job.awcs_invocations),
            check_rejections: std::mem::take(&mut job.check_rejections),
        };
        if let Some(sub) = job.sub.as_mut() {
            sub.expires = Instant::now() + sub.keep;
            ctx.schedule(sub.keep, LEASE | id);
        }
        let action = content::action(ctx.aid(), d.request.to_act());
        let text = content::result(
            &action,
            backjump_point_answer(name.as_deref(), &work, &extra),
        );
        if let Err(e) = ctx.respond(&d.cid, &d.initiator, Reply::Inform(text)) {
            tracing::warn!(agent = %ctx.aid(), "cannot answer search-downwards: {e}");
        }
    }
}

/// Timer tags with this bit set take a step of a Search Downwards served here.
pub(super) const DOWNWARDS: u64 = 1 << 61;

/// An `activate-failure-point` this job sent.
struct FitsAsk {
    job: u64,
    failure: String,
    then: For,
}

impl InitiatorHandler<DelegationAgent> for FitsAsk {
    fn handle_inform(
        &mut self,
        a: &mut DelegationAgent,
        m: &AclMessage,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        let fits = match read_fits_answer(m.content.as_deref().unwrap_or(""), &self.failure) {
            Ok(f) => Some(f),
            Err(e) => {
                tracing::warn!(agent = %ctx.aid(), "an unreadable failure point answer from {}: {e}", m.sender_name());
                None
            }
        };
        a.fits_answered(self.job, self.then, fits, ctx);
    }
    fn handle_no_result(
        &mut self,
        a: &mut DelegationAgent,
        why: &str,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        tracing::info!(agent = %ctx.aid(), "activate-failure-point: {why}");
        a.fits_answered(self.job, self.then, None, ctx);
    }
}

/// A `search-downwards` this job sent.
struct DownAsk {
    job: u64,
    then: For,
}

impl InitiatorHandler<DelegationAgent> for DownAsk {
    fn handle_inform(
        &mut self,
        a: &mut DelegationAgent,
        m: &AclMessage,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        let answer = match read_backjump_point(m.content.as_deref().unwrap_or("")) {
            Ok(x) => Some(x),
            Err(e) => {
                tracing::warn!(agent = %ctx.aid(), "an unreadable backjump point from {}: {e}", m.sender_name());
                None
            }
        };
        a.downwards_answered(self.job, self.then, answer, ctx);
    }
    fn handle_no_result(
        &mut self,
        a: &mut DelegationAgent,
        why: &str,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        tracing::info!(agent = %ctx.aid(), "search-downwards: {why}");
        a.downwards_answered(self.job, self.then, None, ctx);
    }
}
