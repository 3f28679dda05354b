//! The delegator's job: starting a job from an `allocate` request, the loop that drives its
//! search ([`Search::step`]) through capability lookups in the DF and auctions by ACL, and
//! finishing it with its answer.

use std::collections::HashMap;
use std::time::Duration;

use rade_acl::{content, AclMessage, Protocol};
use rade_allocate::{AuctionStrategy, SearchError, Step};
use rade_df::{client, df_aid, DfAgentDescription, ServiceDescription};
use rade_ontology::allocation::{AllocateRequest, AllocationResult, DisCspMode};
use rade_ontology::names;
use rade_ontology::resource::{compound_bid_act, read_bid, request, what_if_bid_act};
use rade_runtime::{AgentContext, InitiatorHandler, Reply};
use rade_tst::Node;

use super::allocator::retire_job;
use super::in_charge::send_release;
use super::{
    backjump, new_search, settings_of, AfterCheck, Auction, DelegationAgent, Job, Phase,
    SearchCell, BID_CACHE,
};

impl DelegationAgent {
    pub(super) fn start_job(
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
        if rade_allocate::expand::first_unexpanded(&tst).is_some() {
            return self.start_staged(opening, request, tst, ctx);
        }
        let mut strategies: Vec<AuctionStrategy> = match request.strategy {
            Some(s) => vec![s],
            None => AuctionStrategy::ALL.to_vec(),
        };
        let first = strategies.remove(0);
        let settings = settings_of(&request, first, request.time_limit);
        let dist = self.distribution(&request);
        let search = match new_search(&self.team_for(&request), &tst, settings, dist) {
            Ok(s) => s,
            Err(SearchError::Structure(why)) => {
                // Refuted before any search: nothing can be allocated.
                let result = AllocationResult {
                    complete: true,
                    tightest_proven: request.tightest.then_some(true),
                    ..AllocationResult::nothing()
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
    pub(super) fn advance(&mut self, id: u64, ctx: &mut AgentContext<Self>) {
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
                    let kind = search.with_dependent(|o, s| o.model.capability(s.order()[node]));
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
                    // A platform found lost takes no more tasks (AllocateTST goes on with
                    // the next candidate, as for one that does not bid).
                    let lost: Vec<usize> = if self.lost.is_empty() {
                        Vec::new()
                    } else {
                        search.with_dependent(|o, _| {
                            (0..o.model.platforms())
                                .filter(|&p| self.lost.contains(o.model.name(p)))
                                .collect()
                        })
                    };
                    let asked: Vec<usize> = candidates
                        .into_iter()
                        .filter(|p| capable.contains(p) && !lost.contains(p))
                        .collect();
                    if asked.is_empty() {
                        search.with_dependent_mut(|_, s| s.supply_auction(Vec::new()));
                        continue;
                    }
                    let exact = |p: usize| search.with_dependent(|o, _| o.model.exact(p));
                    if let [only] = asked[..] {
                        if exact(only) {
                            // Section 7.1: a node with a single candidate is not auctioned
                            // out but delegated to it directly; the search takes its model
                            // of the platform's duration (exact: the platform published its
                            // specification), and the delegation (or the subtree request)
                            // is where the platform answers for it. A platform modelled by
                            // lower bounds is asked for a bid instead.
                            search.with_dependent_mut(|_, s| s.supply_auction(vec![(only, None)]));
                            continue;
                        }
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
                            // As much of the history as the bidder said its durations
                            // depend on.
                            let order = s.order();
                            let keep = o.model.history_depth(p).unwrap_or(usize::MAX);
                            let skip = b.tasks.len().saturating_sub(keep);
                            let after: Vec<&Node> =
                                b.tasks[skip..].iter().map(|&t| order[t]).collect();
                            // A compound task's head is priced by the compound's work.
                            let work = order[node].compound_leaves();
                            let act = if work.is_empty() {
                                what_if_bid_act(order[node], b.earliest, b.free, &after)
                            } else {
                                compound_bid_act(order[node], b.earliest, b.free, &after, &work)
                            };
                            out.push((p, request(&to, act)));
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
                Step::NeedFits {
                    failure,
                    disconnected,
                    ..
                } => {
                    self.ask_fits(id, failure, &disconnected, backjump::For::Search, ctx);
                    return;
                }
                Step::NeedDownwards {
                    branch,
                    platform,
                    failure,
                    via,
                    disconnected,
                } => {
                    self.ask_downwards(
                        id,
                        branch,
                        platform,
                        failure,
                        via.is_none(),
                        &disconnected,
                        backjump::For::Search,
                        ctx,
                    );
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

    pub(super) fn capabilities_found(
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
                // The job's own model: a platform that joined the view since is no
                // candidate of this job.
                let team = match job.search.as_ref() {
                    Some(c) => c.borrow_owner().model.clone(),
                    None => self.team.clone(),
                };
                // A platform the request leaves out (lost, say) is no candidate either.
                let exclude = &job.request.exclude;
                let idx: Vec<usize> = (0..team.platforms())
                    .filter(|&p| platforms.iter().any(|n| n == team.name(p)))
                    .filter(|&p| !exclude.iter().any(|n| n == team.name(p)))
                    .collect();
                job.capabilities.insert(kind.to_string(), idx);
                job.phase = Phase::Searching;
                // The search still waits for this auction: step() names it again.
                self.advance(id, ctx);
            }
        }
    }

    pub(super) fn bid_answered(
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
        tracing::debug!(agent = %ctx.aid(), "job {id}: node {} bid from platform {platform}: {bid:?}", a.node);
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

    pub(super) fn finish_job(
        &mut self,
        id: u64,
        ctx: &mut AgentContext<Self>,
        result: AllocationResult,
    ) {
        if result.mission.is_none() {
            if let Some(carry) = self.jobs.get_mut(&id).and_then(|j| j.repair.take()) {
                // A repair's or a stage's job that ends without executing: no allocation.
                let why = if result.capped {
                    "the :attempts cap ran out".to_string()
                } else if result.allocated {
                    "its allocation was not executed".to_string()
                } else {
                    "no allocation of what is left exists among the platforms still able"
                        .to_string()
                };
                self.part_unallocated(id, carry, Some(result), why, ctx);
                return;
            }
        }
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

    pub(super) fn fail_job(&mut self, id: u64, ctx: &mut AgentContext<Self>, why: &str) {
        if let Some(carry) = self.jobs.get_mut(&id).and_then(|j| j.repair.take()) {
            self.part_unallocated(id, carry, None, why.to_string(), ctx);
            return;
        }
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
pub(super) fn rank_and_supply(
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

pub(super) fn history_hash(history: &[String]) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    history.hash(&mut h);
    h.finish()
}

pub(super) struct Lookup {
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

pub(super) struct Bid {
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
