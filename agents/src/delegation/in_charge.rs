//! Distribution by who is in charge, the delegator's side ([`rade_ontology::subtree`]): a composite
//! node allocated to another platform is asked of that platform (`allocate-subtree`),
//! activated for its next allocation, and released.

use std::sync::Arc;
use std::time::Duration;

use rade_acl::{content, AclMessage, AgentId, Expr, Performative, Protocol};
use rade_allocate::Counters;
use rade_ontology::allocation::DisCspMode;
use rade_ontology::names;
use rade_ontology::subtree::{
    activate_act, release_act, Extra, NodeAllocation, SubtreeReply, SubtreeRequest,
    ALLOCATION_ONTOLOGY,
};
use rade_runtime::{AgentContext, InitiatorHandler};

use super::delegatee::Quiet;
use super::{names_of, nodes_named, platform_named, DelegationAgent, Phase, Team};

impl DelegationAgent {
    /// Asks the platform in charge of node `node`'s subtree to allocate it (or, with an
    /// activation's conflict, for its next allocation).
    pub(super) fn ask_subtree(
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
                request.prune = settings.prune;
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
    pub(super) fn subtree_answered(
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
                job.awcs_invocations += extra.awcs_invocations;
                job.check_rejections += extra.check_rejections;
                match reply {
                    SubtreeReply::Succeeded { handle, nodes } => {
                        search.with_dependent(|o, _| {
                            o.remote.borrow_mut().insert(node, (platform, handle))
                        });
                        search.with_dependent(|o, s| {
                            // Platforms the job's own model knows (the allocator's view may
                            // have more): an answer naming another is unusable.
                            let known = o.model.platforms();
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
                                        .filter(|&p| p < known)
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
                    SubtreeReply::FailurePoint {
                        node: failure,
                        disconnected,
                        allocator,
                        allocator_handle,
                        handle,
                    } => {
                        // Kept by the platform until this search releases it.
                        search.with_dependent(|o, _| {
                            o.remote.borrow_mut().insert(node, (platform, handle))
                        });
                        let at = search.with_dependent(|_, s| {
                            let order = s.order();
                            let at = |n: &str| order.iter().position(|x| x.name == n);
                            let gone: Option<Vec<usize>> =
                                disconnected.iter().map(|g| at(g)).collect();
                            Some((at(&failure)?, gone?))
                        });
                        if let Some((f, gone)) = at {
                            job.failure_allocator = Some((allocator, allocator_handle));
                            search.with_dependent_mut(|_, s| s.supply_failure_point(f, gone));
                            job.phase = Phase::Searching;
                            self.advance(id, ctx);
                            return;
                        }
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
}

/// A `fipa-request` of the subtree allocation protocol to `to`, answered within `within`.
pub(super) fn allocation_request(to: &AgentId, act: Expr, within: Option<Duration>) -> AclMessage {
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
pub(super) fn send_release(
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

/// The delegator's request for a subtree (or an activation).
pub(super) struct SubtreeAsk {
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
    fn handle_refuse(
        &mut self,
        a: &mut DelegationAgent,
        m: &AclMessage,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        // No allocation of the subtree fits (with the decisions it depends on), or the
        // request itself was refused (a malformed one: no conflict to learn from).
        match SubtreeReply::read(m.content.as_deref().unwrap_or("")) {
            Ok(r) if r.0.refuses() => {
                a.subtree_answered(self.job, self.node, self.platform, Some(r), ctx)
            }
            _ => {
                let why = format!(
                    "{} refused: {}",
                    m.sender_name(),
                    m.content.as_deref().unwrap_or("")
                );
                self.handle_no_result(a, &why, ctx);
            }
        }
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
