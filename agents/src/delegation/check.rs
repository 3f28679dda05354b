//! The DisCSP check (thesis section 4.4): the allocation's constraint network handed to one
//! DisCSP node agent per platform, and their verdict compared with the delegator's own.

use super::*;

impl DelegationAgent {
    /// Starts a DisCSP check of the current search's network: node `i`'s points belong to
    /// `platform_of[i]`'s DisCSP node (a node not allocated yet to its nearest allocated
    /// ancestor's, the delegator responsible for it). The verdict arrives as a message.
    pub(super) fn start_discsp(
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
    pub(super) fn checked(&mut self, msg: &AclMessage, ctx: &mut AgentContext<Self>) {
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
}

/// Numbers the DisCSP checks of this process, for unique agent names.
pub(super) static CHECKS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// The allocation's constraint network as a distributed CSP: one variable per time point
/// (the origin is fixed at 0, so its edges become domain bounds), owned by the DisCSP node
/// of the platform allocated the point's node, within `[0, horizon]`.
pub(super) fn discsp_problem(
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
