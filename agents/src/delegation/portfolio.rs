//! What a job does when a search is over: the next strategy of the portfolio, the next probe
//! of the tightening plan ([`rade_allocate::TighteningPlan`]), the next neighbourhood of
//! the anytime improvement ([`rade_allocate::Windows`]), or the allocation's check and
//! delegation.

use std::time::{Duration, Instant};

use rade_allocate::{
    AuctionStrategy, Counters, Outcome, SearchError, Settings, WindowWalk, Windows,
};
use rade_runtime::AgentContext;

use super::allocator::retire;
use super::{me_of, new_search, settings_of, DelegationAgent, Job, Probe, Tighten};

impl DelegationAgent {
    /// The team model job `id`'s next search uses ([`DelegationAgent::team_for`]).
    fn job_team(&self, id: u64) -> std::sync::Arc<super::Team> {
        match self.jobs.get(&id) {
            Some(job) => self.team_for(&job.request),
            None => self.team.clone(),
        }
    }

    /// A search of job `id` ended: go on with the portfolio, tighten, or delegate.
    pub(super) fn search_done(&mut self, id: u64, outcome: Outcome, ctx: &mut AgentContext<Self>) {
        let team = self.job_team(id);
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
                    let budget = rade_allocate::TighteningPlan::default()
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
                let complete = !matches!(outcome, Outcome::Stopped) && !narrowed;
                let result = job.result(complete, None, Vec::new());
                self.finish_job(id, ctx, result);
            }
        }
    }

    /// The tightening plan of [`rade_allocate::TighteningPlan`], by agents: learns from the
    /// search that just ended (if it was a probe) and starts the next probe. False when the
    /// plan is over (proven, out of time, or the last search gave up).
    pub(super) fn next_probe(
        &mut self,
        id: u64,
        outcome: &Outcome,
        deadline: Instant,
        ctx: &mut AgentContext<Self>,
    ) -> bool {
        const KS: [Option<u32>; 5] = [Some(0), Some(1), Some(2), Some(3), None];
        let team = self.job_team(id);
        let mut plan = rade_allocate::TighteningPlan::default();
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
                    let (bound, last) = rade_allocate::next_bound(hi, t.floor, t.stuck, t.step);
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
    pub(super) fn next_window(
        &mut self,
        id: u64,
        outcome: &Outcome,
        deadline: Instant,
        ctx: &mut AgentContext<Self>,
    ) -> bool {
        let team = self.job_team(id);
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
}
