//! The DisCSP check (thesis section 4.4): the allocation's constraint network handed to one
//! DisCSP node agent per platform, each holding its own platform's constraints, and their
//! verdict.
//!
//! The check runs in two steps. **Gathering:** every platform given tasks by the
//! allocation is asked, by a `fipa-request` `(constraints :tasks ...)` to its interface
//! (counted as constraint messages), for its own constraints on them: when it is free
//! (its bookings, other missions' included) and how long each task takes it by its own
//! model after those bookings and the tasks before it. **Checking:** the shared network
//! (the TST's structure and the delegator's allocation, the bound as upper bounds) goes to
//! every node agent, and each platform's own constraints, which involve only the time
//! points it owns, to its node alone; the nodes then run bounds propagation (or AWCS).
//!
//! The verdict can say no: when a platform's own state admits no schedule within the bound
//! (a booking the delegator did not know of, a task slower than the delegator thought), the
//! allocation is rejected and the search goes on to the next one, as after a refused
//! delegation. When the platforms' schedule is consistent but later than the delegator's
//! (no bound, or room under it), the allocation stands with the platforms' schedule:
//! the offered times and the makespan become theirs, and the result says `rescheduled`.
//!
//! Each node runs in its platform's process: the delegator asks every platform's DisCSP
//! host (`{platform}-discsp`) by a `fipa-request` ([`rade_ontology::discsp::StartNode`],
//! counted as constraint messages) to start its node with only its part of the problem
//! (its own points' domains and the constraints touching them, so one platform's own
//! constraints go to its node alone), node 0's host last, once every other node runs. Node 0
//! re-verifies a claimed solution against its part; the delegator, which holds the whole
//! network, re-verifies it against every constraint before it stands.

use std::collections::HashMap;

use rade_acl::{AclMessage, AgentId, Protocol};
use rade_ontology::discsp::{start_content, StartNode};
use rade_ontology::names;
use rade_ontology::resource::{constraints_act, read_constraints, request, OwnConstraints};
use rade_runtime::{AgentContext, InitiatorHandler};
use rade_tst::Node;

use super::{AfterCheck, DelegationAgent, Phase};

/// A check gathering the platforms' own constraints.
pub(super) struct Gathering {
    /// Per point, its owner's platform.
    owner: Vec<usize>,
    net: rade_allocate::Network,
    /// The platforms asked, and their answers so far.
    asked: Vec<usize>,
    answers: HashMap<usize, OwnConstraints>,
    /// Per platform asked, its tasks (node indices) in the order it would do them.
    tasks: HashMap<usize, Vec<usize>>,
    after: AfterCheck,
}

/// A check running on the platforms' DisCSP nodes.
pub(super) struct Checking {
    pub(super) conversation: String,
    /// Nodes whose host has not said yet that they run, node 0's excluded.
    waiting: usize,
    /// Node 0's host and request, sent once every other node runs.
    first: Option<(AgentId, String)>,
    problem: rade_constraints::discsp::Problem,
    net: rade_allocate::Network,
    after: AfterCheck,
    own: Own,
}

/// The platforms' own constraints a check gathered, by node index: no start before a
/// free time, and each leaf's least duration (for [`rade_allocate::Search::explain_own`]).
#[derive(Debug, Default)]
struct Own {
    free: Vec<(usize, i64)>,
    least: Vec<(usize, i64)>,
}

/// The answer of a platform asked for its own constraints.
struct OwnAnswer {
    job: u64,
    platform: usize,
}

impl InitiatorHandler<DelegationAgent> for OwnAnswer {
    fn handle_inform(
        &mut self,
        a: &mut DelegationAgent,
        m: &AclMessage,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        let answer = read_constraints(m.content.as_deref().unwrap_or(""))
            .map_err(|e| format!("an unreadable answer from {}: {e}", m.sender_name()));
        a.own_constraints(self.job, self.platform, answer, ctx);
    }
    fn handle_no_result(
        &mut self,
        a: &mut DelegationAgent,
        why: &str,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        let why = format!("no constraints from platform {}: {why}", self.platform);
        a.own_constraints(self.job, self.platform, Err(why), ctx);
    }
}

impl DelegationAgent {
    /// Starts a DisCSP check of the current search's network: node `i`'s points belong to
    /// `platform_of[i]`'s DisCSP node (a node not allocated yet to its nearest allocated
    /// ancestor's, the delegator responsible for it). First every platform with tasks is
    /// asked for its own constraints on them; the verdict arrives later as a message.
    pub(super) fn start_discsp(
        &mut self,
        id: u64,
        platform_of: &[Option<usize>],
        after: AfterCheck,
        ctx: &mut AgentContext<Self>,
    ) {
        let team = self.team.clone();
        let me = self.platform.clone();
        let Some(job) = self.jobs.get_mut(&id) else {
            return;
        };
        let Some(search) = job.search.as_ref() else {
            return;
        };
        let (net, parents, leaves) = search.with_dependent(|_, s| {
            let leaves: Vec<bool> = s.order().iter().map(|n| n.is_leaf()).collect();
            (s.network(), s.parents(), leaves)
        });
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
        // Each platform's leaves, in the order the delegator's schedule has it do them.
        let mut tasks: HashMap<usize, Vec<usize>> = HashMap::new();
        for (j, p) in platform_of.iter().enumerate() {
            if let (Some(p), true) = (p, leaves.get(j).copied().unwrap_or(false)) {
                tasks.entry(*p).or_default().push(j);
            }
        }
        for list in tasks.values_mut() {
            list.sort_by_key(|&j| (net.schedule[net.starts[j]], j));
        }
        let mut asked: Vec<usize> = tasks.keys().copied().collect();
        asked.sort_unstable();
        let mut out = Vec::new();
        search.with_dependent(|_, s| {
            let order = s.order();
            for &p in &asked {
                let name = team.name(p);
                let to = if me.as_deref() == Some(name) {
                    Self::aid(ctx, &names::resource(name))
                } else {
                    Self::aid(ctx, &names::interface(name))
                };
                let nodes: Vec<&Node> = tasks[&p].iter().map(|&j| order[j]).collect();
                out.push((p, request(&to, constraints_act(&nodes))));
            }
        });
        job.phase = Phase::Gathering(Gathering {
            owner,
            net,
            asked,
            answers: HashMap::new(),
            tasks,
            after,
        });
        if out.is_empty() {
            self.run_check(id, ctx);
            return;
        }
        for (p, msg) in out {
            if let Err(e) = ctx.initiate(
                Protocol::Request,
                msg,
                OwnAnswer {
                    job: id,
                    platform: p,
                },
            ) {
                self.own_constraints(id, p, Err(format!("cannot ask: {e}")), ctx);
            }
        }
    }

    /// A platform answered with its own constraints (or could not).
    fn own_constraints(
        &mut self,
        id: u64,
        p: usize,
        answer: Result<OwnConstraints, String>,
        ctx: &mut AgentContext<Self>,
    ) {
        let Some(job) = self.jobs.get_mut(&id) else {
            return;
        };
        let Phase::Gathering(g) = &mut job.phase else {
            // A late answer for a check that is over.
            return;
        };
        match answer {
            Ok(own) => {
                g.answers.insert(p, own);
                if g.answers.len() == g.asked.len() {
                    self.run_check(id, ctx);
                }
            }
            Err(why) => {
                // A platform that does not state its constraints cannot vouch for its part.
                let after = g.after;
                tracing::info!(agent = %ctx.aid(), "DisCSP check of job {id}: {why}");
                self.check_said_no(id, after, &why, None, ctx);
            }
        }
    }

    /// Every platform's constraints are in: the node agents run.
    fn run_check(&mut self, id: u64, ctx: &mut AgentContext<Self>) {
        let team = self.team.clone();
        let Some(job) = self.jobs.get_mut(&id) else {
            return;
        };
        let Phase::Gathering(g) = std::mem::replace(&mut job.phase, Phase::Delegating) else {
            return;
        };
        let names_of: Vec<String> = job
            .search
            .as_ref()
            .map(|c| c.with_dependent(|_, s| s.order().iter().map(|n| n.name.clone()).collect()))
            .unwrap_or_default();
        let problem = match discsp_problem(&g, &names_of) {
            Ok(p) => p,
            Err(why) => {
                let after = g.after;
                self.check_said_no(id, after, &why, None, ctx);
                return;
            }
        };
        let mut own = Own::default();
        for (&platform, answer) in &g.answers {
            let tasks = g.tasks.get(&platform).map(Vec::as_slice).unwrap_or(&[]);
            own.free.extend(tasks.iter().map(|&j| (j, answer.free)));
            for (node, d) in &answer.least {
                if let Some(&j) = tasks.iter().find(|&&j| names_of.get(j) == Some(node)) {
                    own.least.push((j, *d));
                }
            }
        }
        // Node agents are named by a number no other check of any process takes: a hash
        // of the check's conversation id, which is unique across processes.
        let conversation = ctx.platform().new_conversation_id(&ctx.aid().name);
        let k = fnv(&conversation) >> 11;
        // One node per platform that owns a point: a platform with none (one lost, for
        // a repair) takes no part.
        let mut problem = problem;
        let mut owners: Vec<usize> = problem.vars.iter().map(|v| v.owner).collect();
        owners.sort_unstable();
        owners.dedup();
        for v in &mut problem.vars {
            v.owner = owners.binary_search(&v.owner).unwrap_or(0);
        }
        let n = problem.nodes();
        let platforms: Vec<String> = (0..n)
            .map(|i| team.name(owners.get(i).copied().unwrap_or(0)).to_string())
            .collect();
        let peers: Vec<String> = platforms
            .iter()
            .map(|p| ctx.platform().full_name(&names::discsp(p, k)))
            .collect();
        let deadline = ctx.platform().timeouts().result;
        let mut requests = Vec::with_capacity(n);
        for (node, p) in platforms.iter().enumerate() {
            let start = StartNode {
                conversation: conversation.clone(),
                node,
                peers: peers.clone(),
                platforms: platforms.clone(),
                awcs: job.request.awcs,
                // A check is not a mission: `--realtime` stretches the result timeout by
                // a whole day, which no node needs (and the hosts refuse past an hour).
                deadline_ms: deadline
                    .as_millis()
                    .clamp(1, u128::from(rade_ontology::discsp::MAX_DEADLINE_MS))
                    as u64,
                report_to: ctx.aid().name.clone(),
                part: problem.part(node),
            };
            let host = Self::aid(ctx, &names::discsp_host(p));
            requests.push((host, start_content(&start)));
        }
        job.discsp_checks += 1;
        if job.request.awcs {
            job.awcs_invocations += 1;
        }
        let mut requests = requests.into_iter();
        let first = requests.next();
        let rest: Vec<(AgentId, String)> = requests.collect();
        job.phase = Phase::Checking(Checking {
            conversation,
            waiting: rest.len(),
            first,
            problem,
            net: g.net,
            after: g.after,
            own,
        });
        tracing::debug!(agent = %ctx.aid(), "job {id}: a DisCSP check on {n} nodes starts");
        if rest.is_empty() {
            self.start_first_node(id, ctx);
        }
        for (node, (host, content)) in rest.into_iter().enumerate() {
            self.ask_host(id, node + 1, host, content, ctx);
        }
    }

    /// Asks a DisCSP host to start node `node` of job `id`'s check.
    fn ask_host(
        &mut self,
        id: u64,
        node: usize,
        host: AgentId,
        content: String,
        ctx: &mut AgentContext<Self>,
    ) {
        let msg = AclMessage::new(rade_acl::Performative::Request)
            .with_receiver(host)
            .with_ontology(rade_ontology::discsp::ONTOLOGY)
            .with_language("json")
            .with_content(content);
        if let Err(e) = ctx.initiate(Protocol::Request, msg, HostAnswer { job: id, node }) {
            self.node_not_started(id, node, &format!("cannot ask: {e}"), ctx);
        }
    }

    /// Node 0 starts the check once every other node runs.
    fn start_first_node(&mut self, id: u64, ctx: &mut AgentContext<Self>) {
        let Some(Phase::Checking(c)) = self.jobs.get_mut(&id).map(|j| &mut j.phase) else {
            return;
        };
        if let Some((host, content)) = c.first.take() {
            self.ask_host(id, 0, host, content, ctx);
        }
    }

    /// A host says its node runs.
    fn node_started(&mut self, id: u64, node: usize, ctx: &mut AgentContext<Self>) {
        let Some(Phase::Checking(c)) = self.jobs.get_mut(&id).map(|j| &mut j.phase) else {
            return;
        };
        if node == 0 {
            return;
        }
        c.waiting = c.waiting.saturating_sub(1);
        if c.waiting == 0 {
            self.start_first_node(id, ctx);
        }
    }

    /// A host could not start its node (or could not be reached): the platform cannot
    /// vouch for its part, and the check says no.
    fn node_not_started(&mut self, id: u64, node: usize, why: &str, ctx: &mut AgentContext<Self>) {
        let Some(job) = self.jobs.get_mut(&id) else {
            return;
        };
        let Phase::Checking(c) = std::mem::replace(&mut job.phase, Phase::Delegating) else {
            // A late answer for a check that is over.
            return;
        };
        let why = format!("DisCSP node {node} did not start: {why}");
        tracing::info!(agent = %ctx.aid(), "check of job {id}: {why}");
        self.check_said_no(id, c.after, &why, None, ctx);
    }

    /// The check rejects the allocation (or, after a step, its prefix). `own`: the
    /// platforms' constraints it gathered, which explain the rejection to the search.
    fn check_said_no(
        &mut self,
        id: u64,
        after: AfterCheck,
        why: &str,
        own: Option<&Own>,
        ctx: &mut AgentContext<Self>,
    ) {
        let Some(job) = self.jobs.get_mut(&id) else {
            return;
        };
        match after {
            AfterCheck::Delegate => {
                job.check_rejections += 1;
                // `delegation_failed` takes the next allocation, as after a refusal.
                job.phase = Phase::Delegating;
                tracing::info!(agent = %ctx.aid(), "DisCSP check of job {id} says no: {why}");
                self.delegation_failed(id, &format!("DisCSP check: {why}"), ctx);
            }
            AfterCheck::Search => {
                // The verdict decides (thesis 4.4): the step fails, and the search
                // backtracks to the latest decision the platforms' constraints say it
                // depends on (every decision made, if they do not explain it).
                job.check_rejections += 1;
                let rejected = job.search.as_mut().is_some_and(|search| {
                    search.with_dependent_mut(|_, s| {
                        let made = s.allocated().iter().take_while(|p| p.is_some()).count();
                        let conflict = own
                            .and_then(|o| s.explain_own(&o.free, &o.least))
                            .unwrap_or_else(|| (0..made).collect());
                        s.reject_prefix(conflict)
                    })
                });
                tracing::info!(
                    agent = %ctx.aid(),
                    "DisCSP check after a step of job {id} says no: {why}{}",
                    if rejected { "; the search backtracks" } else { "" }
                );
                job.phase = Phase::Searching;
                self.advance(id, ctx);
            }
        }
    }

    /// The DisCSP check's verdict arrived.
    pub(super) fn checked(&mut self, msg: &AclMessage, ctx: &mut AgentContext<Self>) {
        let cid = msg.conversation_id.as_deref().unwrap_or("");
        let Some((&id, job)) = self
            .jobs
            .iter_mut()
            .find(|(_, j)| matches!(&j.phase, Phase::Checking(c) if c.conversation == cid))
        else {
            tracing::warn!(agent = %ctx.aid(), "a DisCSP report for no check of ours: {cid}");
            return;
        };
        let Phase::Checking(c) = std::mem::replace(&mut job.phase, Phase::Delegating) else {
            return;
        };
        tracing::debug!(agent = %ctx.aid(), "job {id}: the DisCSP check's verdict arrived");
        let verdict = rade_ontology::discsp::read_report(msg.content.as_deref().unwrap_or(""));
        let solution = match verdict {
            Err(e) => Err(e),
            Ok(r) => match (r.error, r.consistent) {
                (Some(e), _) => Err(format!("no verdict: {e}")),
                (None, None) => Err(
                    "the platforms' own constraints admit no schedule of this allocation"
                        .to_string(),
                ),
                (None, Some(s)) => Ok(s),
            },
        };
        // The nodes each verified their part; the whole network is checked here.
        let solution = solution.and_then(|s| {
            rade_constraints::discsp::verify(&c.problem, &s)
                .map(|()| s)
                .map_err(|e| format!("the nodes' schedule breaks the network: {e}"))
        });
        let solution = match solution {
            Ok(s) => s,
            Err(why) => {
                self.check_said_no(id, c.after, &why, Some(&c.own), ctx);
                return;
            }
        };
        // The delegator's own schedule stands if the platforms' constraints admit it;
        // otherwise theirs (the earliest, with bounds propagation) replaces it.
        let planned = &c.net.schedule[1..];
        let keeps = rade_constraints::discsp::verify(&c.problem, planned).is_ok();
        match c.after {
            AfterCheck::Delegate => {
                if !keeps {
                    let at = |point: usize| solution.get(point.wrapping_sub(1)).copied();
                    // The offer lists every node in the search's order, as the network.
                    for (j, e) in job.offered.iter_mut().enumerate() {
                        if let (Some(&s0), Some(&e0)) = (c.net.starts.get(j), c.net.ends.get(j)) {
                            if let (Some(s), Some(t)) = (at(s0), at(e0)) {
                                e.start = s;
                                e.end = t;
                            }
                        }
                    }
                    let makespan = job.offered.first().map(|e| e.end);
                    tracing::info!(
                        agent = %ctx.aid(),
                        "job {id}: the platforms' own constraints move the schedule to makespan {makespan:?}"
                    );
                    job.rescheduled = makespan;
                }
                self.send_cfp(id, ctx);
            }
            AfterCheck::Search => {
                job.phase = Phase::Searching;
                self.advance(id, ctx);
            }
        }
    }
}

/// FNV-1a, 64 bits: the same number for the same text in every process.
fn fnv(text: &str) -> u64 {
    text.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// A DisCSP host's answer to a request to start a node.
struct HostAnswer {
    job: u64,
    node: usize,
}

impl InitiatorHandler<DelegationAgent> for HostAnswer {
    fn handle_inform(
        &mut self,
        a: &mut DelegationAgent,
        _m: &AclMessage,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        a.node_started(self.job, self.node, ctx);
    }
    fn handle_no_result(
        &mut self,
        a: &mut DelegationAgent,
        why: &str,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        a.node_not_started(self.job, self.node, why, ctx);
    }
}

/// The allocation's constraint network as a distributed CSP: one variable per time point
/// (the origin is fixed at 0, so its edges become domain bounds), owned by the DisCSP node
/// of the platform allocated the point's node, and each platform's own constraints on its
/// points: no task before it is free, each leaf at least as long as the platform says.
/// The horizon leaves room for every delay the platforms' constraints can add.
fn discsp_problem(
    g: &Gathering,
    node_names: &[String],
) -> Result<rade_constraints::discsp::Problem, String> {
    use rade_constraints::{Constraint, Var};
    let net = &g.net;
    let mut horizon = net.schedule.iter().copied().max().unwrap_or(0);
    for own in g.answers.values() {
        horizon = horizon.saturating_add(own.free);
        for (_, d) in &own.least {
            horizon = horizon.saturating_add((*d).max(0));
        }
    }
    if horizon > rade_constraints::limits::MAX_TIME {
        return Err(format!(
            "the platforms' constraints reach past time {}",
            rade_constraints::limits::MAX_TIME
        ));
    }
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
    // The platforms' own constraints: unary ones as bounds, durations as differences.
    let mut own_edges = Vec::new();
    for (&platform, own) in &g.answers {
        let tasks = g.tasks.get(&platform).map(Vec::as_slice).unwrap_or(&[]);
        for &j in tasks {
            let s = net.starts[j];
            lo[s] = lo[s].max(own.free);
        }
        for (node, d) in &own.least {
            let Some(&j) = tasks.iter().find(|&&j| node_names.get(j) == Some(node)) else {
                return Err(format!(
                    "platform {platform} states a duration for {node}, which it was not asked about"
                ));
            };
            own_edges.push((net.starts[j], net.ends[j], *d));
        }
    }
    for k in 1..net.node_of.len() {
        let owner = net.node_of[k]
            .and_then(|j| g.owner.get(j))
            .copied()
            .unwrap_or(0);
        p.var(format!("t{k}"), owner, lo[k], hi[k]);
    }
    let edges = net
        .edges
        .iter()
        .map(|e| (e.from.0 as usize, e.to.0 as usize, e.gap))
        .chain(own_edges);
    for (f, t, gap) in edges {
        if f != 0 && t != 0 {
            // t[to] >= t[from] + gap  <=>  t[from] - t[to] <= -gap
            p.constrain(Constraint::difference(
                Var(f as u32 - 1),
                Var(t as u32 - 1),
                -gap,
            ));
        }
    }
    Ok(p)
}
