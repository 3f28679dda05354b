//! Distribution by who is in charge, the allocator's side: a subtree allocated with this
//! platform's own [`Search::within`] the given allocation, kept under a lease for
//! activations, resumed, and released.

use std::collections::HashMap;
use std::sync::Arc;
use std::time::{Duration, Instant};

use rade_acl::{content, AclMessage};
use rade_allocate::{AuctionStrategy, Counters, Outcome, Search, SearchError, Settings};
use rade_ontology::allocation::AllocateRequest;
use rade_ontology::delegation::read_operator_abort;
use rade_ontology::subtree::{
    release_act, Control, Extra, NodeAllocation, SubtreeReply, SubtreeRequest,
};
use rade_runtime::{AgentContext, Reply, ResponderHandler};

use super::in_charge::send_release;
use super::{
    names_of, nodes_named, platform_named, Bids, Capabilities, DelegationAgent, Job, Memory, Owner,
    Phase, SearchCell, SubJob, Team, LEASE,
};

impl DelegationAgent {
    /// `(allocate-subtree ...)`: this platform was allocated a composite node and is in
    /// charge of its subtree; the search starts, and the answer follows when it is over.
    pub(super) fn start_subjob(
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
        let team = self.team_for(&r.request);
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
            prune: r.request.prune,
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
    pub(super) fn subjob_done(&mut self, id: u64, outcome: Outcome, ctx: &mut AgentContext<Self>) {
        let team = self.team.clone();
        let station = self.platform.clone().unwrap_or_default();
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
            awcs_invocations: std::mem::take(&mut job.awcs_invocations),
            check_rejections: std::mem::take(&mut job.check_rejections),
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
            Outcome::Infeasible => {
                let allocator = job.failure_allocator.clone();
                search.with_dependent(|_, s| match s.failure_point() {
                    Some(fp) => {
                        let order = s.order();
                        // The allocator is this job, or the one that reported to it.
                        let (allocator, allocator_handle) = match fp.via {
                            None => (station.clone(), id),
                            Some(_) => allocator.unwrap_or((station.clone(), id)),
                        };
                        SubtreeReply::FailurePoint {
                            node: order[fp.node].name.clone(),
                            disconnected: fp
                                .disconnected
                                .iter()
                                .map(|&d| order[d].name.clone())
                                .collect(),
                            allocator,
                            allocator_handle,
                            handle: id,
                        }
                    }
                    None => SubtreeReply::Failed {
                        conflict: s
                            .conflict()
                            .map(|c| names_of(s.order(), c))
                            .unwrap_or_default(),
                    },
                })
            }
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
        let text = reply.to_content(ctx.aid(), &work, &extra);
        // A failure point stays: the delegators above ask its allocator, and release it.
        if matches!(
            reply,
            SubtreeReply::Succeeded { .. } | SubtreeReply::FailurePoint { .. }
        ) {
            job.phase = Phase::Idle;
            if let Some(sub) = job.sub.as_mut() {
                sub.expires = Instant::now() + sub.keep;
                ctx.schedule(sub.keep, LEASE | id);
            }
        } else if let Some(job) = self.jobs.remove(&id) {
            retire_job(ctx, &team, &job);
        }
        let answer = if reply.refuses() {
            Reply::Refuse(text)
        } else {
            Reply::Inform(text)
        };
        if let Err(e) = ctx.respond(&cid, &initiator, answer) {
            tracing::warn!(agent = %ctx.aid(), "cannot answer the subtree request: {e}");
        }
    }

    /// `(activate ...)` or `(release ...)` of a subtree search kept here.
    pub(super) fn control(
        &mut self,
        ctx: &mut AgentContext<Self>,
        opening: &AclMessage,
        c: Control,
    ) -> Reply {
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
    pub(super) fn recall(&mut self, key: &str) -> (Bids, Capabilities) {
        self.memories
            .remove(key)
            .map(|m| (m.bids, m.capabilities))
            .unwrap_or_default()
    }

    pub(super) fn remember(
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
    pub(super) fn lease_over(&mut self, id: u64, ctx: &mut AgentContext<Self>) {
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

/// Releases every subtree a search holds (it is being dropped).
pub(super) fn retire(ctx: &mut AgentContext<DelegationAgent>, team: &Arc<Team>, cell: &SearchCell) {
    let held: Vec<(usize, u64)> =
        cell.with_dependent(|o, _| o.remote.borrow_mut().drain().map(|(_, v)| v).collect());
    for (p, h) in held {
        send_release(ctx, team, p, h);
    }
}

pub(super) fn retire_job(ctx: &mut AgentContext<DelegationAgent>, team: &Arc<Team>, job: &Job) {
    if let Some(c) = &job.search {
        retire(ctx, team, c);
    }
    if let Some((_, c)) = &job.best {
        retire(ctx, team, c);
    }
}

pub(super) struct Allocations;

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
        let control = matches!(
            head.as_deref(),
            Some("activate")
                | Some("release")
                | Some("activate-failure-point")
                | Some("search-downwards")
                | Some("abort-mission")
                | Some("absorb")
        );
        if let (false, false, Some(why)) = (a.view.heard, control, &a.view.failed) {
            return Reply::Refuse(content::reason(None, "unavailable", Some(why)));
        }
        if !a.view.heard && !control {
            // Who the platforms are is not known yet: wait for the DF (at most TEAM_WAIT).
            if a.view.waiting.is_empty() {
                ctx.schedule(super::view::TEAM_WAIT, super::view::TEAM_TIMER);
            }
            a.view.waiting.push(opening.clone());
            return Reply::Later;
        }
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
            Some("activate-failure-point") => {
                match rade_ontology::backjumping::FitsQuestion::from_act(&act) {
                    Ok(q) => a.serve_fits(ctx, q),
                    Err(why) => bad(why),
                }
            }
            Some("search-downwards") => {
                match rade_ontology::backjumping::DownwardsRequest::from_act(&act) {
                    Ok(r) => a.serve_downwards(ctx, opening, r),
                    Err(why) => bad(why),
                }
            }
            Some("absorb") => a.absorb(ctx, &act),
            Some("abort-mission") => {
                let (mission, reason) = match read_operator_abort(&act) {
                    Ok(x) => x,
                    Err(why) => return bad(why),
                };
                match a.operator_abort(&mission, &reason) {
                    Ok(()) => {
                        // A running mission is stopped after this answer.
                        let ids: Vec<u64> = a.jobs.keys().copied().collect();
                        for id in ids {
                            a.abort_running(id, ctx);
                        }
                        Reply::Inform(content::done(&content::action(ctx.aid(), act.clone())))
                    }
                    Err(why) => bad(why),
                }
            }
            _ => match AllocateRequest::from_act(&act) {
                Ok(r) => a.start_job(ctx, opening, r),
                Err(why) => bad(why),
            },
        }
    }
}
