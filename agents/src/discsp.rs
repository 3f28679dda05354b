//! The DisCSP node as a rade agent: the actor adapter of `rade_constraints::discsp`.
//!
//! Every node of a distributed check is an agent. The sans-IO node (with its termination
//! detection) decides what to send; this adapter only carries its messages as ACL `inform`s
//! (ontology [`ONTOLOGY`], language `json`, one conversation id for the whole check), and,
//! once node 0 has detected termination, gathers every node's result and message counts,
//! combines them and re-verifies a claimed solution before reporting. Every wait has a
//! deadline: node 0 reports a timeout if no verdict is reached in time, and every other
//! node stops a little after that deadline whatever happened.
//!
//! Two ways to start a check. [`start_check`] (and [`check`], which waits for it) spawns
//! every node of a whole problem in this process. [`DisCspHost`], one per platform, starts
//! that platform's node in its own process when a delegator asks
//! ([`rade_ontology::discsp::StartNode`]): the node holds only its part of the problem
//! ([`rade_constraints::discsp::Problem::part`]), so the platform's own constraints stay
//! with it and every node message crosses between processes when the platforms do. Node 0
//! then re-verifies a claimed solution against its part, and the delegator against the
//! whole. A node whose platform is lost during a check (or whose messages come back
//! undeliverable) ends the check with an error at once.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Duration;

use rade_acl::{AclMessage, AgentId, Performative};
use rade_constraints::discsp::{
    collect, verify, Counts, DisCspNode, NodeId, NodeResult, Problem, Report, Strategy,
    Terminating, Wrapped,
};
use rade_ontology::discsp::{Envelope, ReportMessage, ONTOLOGY};
use rade_runtime::{Agent, AgentContext, Platform};
use tokio::sync::oneshot;

/// Why a distributed check gave no verdict.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum CheckError {
    #[error("the problem cannot be run: {0}")]
    Problem(String),
    #[error("no verdict within {0:?}")]
    Timeout(Duration),
    #[error("could not start the node agents: {0}")]
    Spawn(String),
    #[error("the nodes' results do not make a verdict: {0}")]
    Results(String),
    #[error("platform {0} was lost during the check")]
    Lost(String),
    #[error("a node could not be reached: {0}")]
    Unreachable(String),
}

/// One node of a distributed check, as an agent.
pub struct DisCspAgent<S: Strategy> {
    node: Terminating<S::Node>,
    id: NodeId,
    peers: Arc<Vec<AgentId>>,
    /// Each node's platform (empty when the check's nodes belong to no platform).
    platforms: Arc<Vec<String>>,
    conversation: String,
    sent: BTreeMap<String, u64>,
    detection: u64,
    /// Node 0's deadline for the verdict; the others stop [`GRACE`] after it.
    deadline: Duration,
    /// A flush of what the node holds back is scheduled ([`DisCspNode::flush`]).
    flushing: bool,
    /// Node 0 only.
    root: Option<Root>,
}

/// Timer tags: node 0's deadline (and the others' stop), node 0's stop after it gave up,
/// and a flush.
const DEADLINE: u64 = 0;
const STOP: u64 = 1;
const FLUSH: u64 = 2;

/// How long after node 0's deadline the other nodes of a check stop by themselves.
pub const GRACE: Duration = Duration::from_secs(2);

/// A node's result, the algorithm messages it sent by kind, and its detection messages.
type Gathered = (NodeResult, BTreeMap<String, u64>, u64);

struct Root {
    problem: Arc<Problem>,
    results: Vec<Option<Gathered>>,
    done: Option<Reporter>,
    gathering: bool,
    /// The check ended without a verdict: what still arrives is dropped until node 0
    /// stops, [`GRACE`] later.
    over: bool,
}

/// Where node 0 sends the verdict.
pub enum Reporter {
    /// To a waiting task ([`check`]).
    Channel(oneshot::Sender<Result<Report, CheckError>>),
    /// To an agent, as an `inform` in ontology [`ONTOLOGY`] and the check's conversation,
    /// whose JSON content [`rade_ontology::discsp::read_report`] reads. Node 0 then stops every node.
    Message(AgentId),
}

impl std::fmt::Debug for Reporter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Reporter::Channel(_) => f.write_str("Channel"),
            Reporter::Message(a) => write!(f, "Message({a})"),
        }
    }
}

impl<S: Strategy + 'static> DisCspAgent<S>
where
    S::Node: Unpin + 'static,
{
    fn report(&mut self, ctx: &mut AgentContext<Self>, outcome: Result<Report, CheckError>) {
        let Some(root) = self.root.as_mut() else {
            return;
        };
        match root.done.take() {
            Some(Reporter::Channel(tx)) => {
                let _ = tx.send(outcome);
            }
            Some(Reporter::Message(to)) => {
                let m = match outcome {
                    Ok(r) => ReportMessage {
                        strategy: r.strategy.to_string(),
                        consistent: match r.verdict {
                            rade_constraints::discsp::Verdict::Consistent(a) => Some(a),
                            rade_constraints::discsp::Verdict::Inconsistent => None,
                        },
                        messages: r.messages.algorithm(),
                        detection: r.messages.detection,
                        error: None,
                    },
                    Err(e) => ReportMessage {
                        strategy: S::NAME.to_string(),
                        consistent: None,
                        messages: 0,
                        detection: 0,
                        error: Some(e.to_string()),
                    },
                };
                let content = serde_json::to_string(&m).unwrap_or_default();
                ctx.send(
                    AclMessage::new(Performative::Inform)
                        .with_receiver(to)
                        .with_ontology(ONTOLOGY)
                        .with_language("json")
                        .with_conversation_id(self.conversation.clone())
                        .with_content(content),
                );
                // Nobody else stops the nodes.
                for (i, peer) in self.peers.iter().enumerate() {
                    if i != self.id {
                        let _ = ctx.platform().kill(&peer.name);
                    }
                }
            }
            None => {}
        }
    }
}

impl<S: Strategy> std::fmt::Debug for DisCspAgent<S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DisCspAgent")
            .field("id", &self.id)
            .field("conversation", &self.conversation)
            .finish()
    }
}

impl<S: Strategy + 'static> DisCspAgent<S>
where
    S::Node: Unpin + 'static,
{
    fn post(
        &mut self,
        ctx: &mut AgentContext<Self>,
        out: Vec<(NodeId, Wrapped<<S::Node as DisCspNode>::Msg>)>,
    ) {
        for (to, m) in out {
            match &m {
                Wrapped::Basic(b) => {
                    *self
                        .sent
                        .entry(<S::Node as DisCspNode>::kind(b).to_string())
                        .or_default() += 1
                }
                _ => self.detection += 1,
            }
            self.send(ctx, to, &Envelope::Node(m));
        }
        // What the node holds back goes once the messages already in its mailbox are
        // handled (decided by the queue, not the clock: the same counts on any machine).
        if self.node.pending() && !self.flushing {
            self.flushing = true;
            ctx.wake(FLUSH);
        }
        self.maybe_gather(ctx);
    }

    fn send(
        &self,
        ctx: &mut AgentContext<Self>,
        to: NodeId,
        e: &Envelope<<S::Node as DisCspNode>::Msg>,
    ) {
        let content = match serde_json::to_string(e) {
            Ok(c) => c,
            Err(err) => {
                tracing::error!("DisCSP message not serialisable: {err}");
                return;
            }
        };
        ctx.send(
            AclMessage::new(Performative::Inform)
                .with_receiver(self.peers[to].clone())
                .with_ontology(ONTOLOGY)
                .with_language("json")
                .with_conversation_id(self.conversation.clone())
                .with_content(content),
        );
    }

    /// Node 0 ends the check without a verdict: it says why, asks every other node for
    /// its result (a node stops once it has answered) and drops whatever still arrives
    /// until it stops, [`GRACE`] later.
    fn abandon(&mut self, ctx: &mut AgentContext<Self>, why: CheckError) {
        self.report(ctx, Err(why));
        if let Some(root) = self.root.as_mut() {
            root.over = true;
        }
        for to in 1..self.peers.len() {
            self.send(ctx, to, &Envelope::ResultRequest);
        }
        ctx.schedule(GRACE, STOP);
    }

    fn maybe_gather(&mut self, ctx: &mut AgentContext<Self>) {
        let terminated = self.node.terminated;
        let Some(root) = self.root.as_mut() else {
            return;
        };
        if !terminated || root.gathering {
            return;
        }
        root.gathering = true;
        root.results[0] = Some((self.node.inner.result(), self.sent.clone(), self.detection));
        for to in 1..self.peers.len() {
            self.send(ctx, to, &Envelope::ResultRequest);
        }
        self.maybe_finish(ctx);
    }

    fn maybe_finish(&mut self, ctx: &mut AgentContext<Self>) {
        let Some(root) = self.root.as_mut() else {
            return;
        };
        if root.results.iter().any(Option::is_none) {
            return;
        }
        let mut counts = Counts::default();
        let mut results = Vec::new();
        for (r, sent, det) in root.results.iter().flatten() {
            results.push(r.clone());
            for (k, v) in sent {
                *counts.by_kind.entry(k.clone()).or_default() += v;
            }
            counts.detection += det;
        }
        let outcome = collect(&root.problem, &results)
            .map_err(CheckError::Results)
            .and_then(|verdict| {
                if let rade_constraints::discsp::Verdict::Consistent(a) = &verdict {
                    verify(&root.problem, a).map_err(CheckError::Results)?;
                }
                Ok(Report {
                    strategy: S::NAME,
                    verdict,
                    messages: counts,
                })
            });
        self.report(ctx, outcome);
        ctx.stop();
    }
}

impl<S: Strategy + 'static> Agent for DisCspAgent<S>
where
    S::Node: Unpin + 'static,
{
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        if self.root.is_some() {
            ctx.schedule(self.deadline, DEADLINE);
            let out = self.node.start();
            self.post(ctx, out);
        } else {
            ctx.schedule(self.deadline + GRACE, DEADLINE);
        }
    }

    fn node_lost(&mut self, node: &str, ctx: &mut AgentContext<Self>) {
        if self.root.is_some() && self.platforms.iter().any(|p| p == node) {
            self.abandon(ctx, CheckError::Lost(node.to_string()));
        }
    }

    fn handle_message(&mut self, msg: AclMessage, ctx: &mut AgentContext<Self>) {
        if self.root.as_ref().is_some_and(|r| r.over) {
            return;
        }
        if msg.performative == Performative::Failure
            && msg.sender_name() == ctx.platform().ams().name
        {
            // A node message came back: its receiver is gone.
            if self.root.is_some() {
                let why = msg.content.clone().unwrap_or_default();
                self.abandon(ctx, CheckError::Unreachable(why));
            }
            return;
        }
        if msg.ontology.as_deref() != Some(ONTOLOGY)
            || msg.conversation_id.as_deref() != Some(self.conversation.as_str())
        {
            tracing::warn!(agent = %ctx.aid(), "not a message of this DisCSP check: {}", msg.to_fipa_string());
            return;
        }
        let Some(from) = self.peers.iter().position(|p| p.name == msg.sender_name()) else {
            tracing::warn!(agent = %ctx.aid(), "DisCSP message from a stranger: {}", msg.sender_name());
            return;
        };
        let e: Envelope<<S::Node as DisCspNode>::Msg> =
            match serde_json::from_str(msg.content.as_deref().unwrap_or("")) {
                Ok(e) => e,
                Err(err) => {
                    tracing::warn!(agent = %ctx.aid(), "unreadable DisCSP message: {err}");
                    return;
                }
            };
        match e {
            Envelope::Node(w) => {
                let out = self.node.handle(from, w);
                self.post(ctx, out);
            }
            Envelope::ResultRequest => {
                let reply = Envelope::Result {
                    result: self.node.inner.result(),
                    sent: self.sent.clone(),
                    detection: self.detection,
                };
                self.send(ctx, from, &reply);
                ctx.stop();
            }
            Envelope::Result {
                result,
                sent,
                detection,
            } => {
                if let Some(root) = self.root.as_mut() {
                    root.results[from] = Some((result, sent, detection));
                }
                self.maybe_finish(ctx);
            }
        }
    }

    fn handle_timer(&mut self, tag: u64, ctx: &mut AgentContext<Self>) {
        if tag == FLUSH {
            self.flushing = false;
            let out = self.node.flush();
            self.post(ctx, out);
            return;
        }
        if tag == DEADLINE && self.root.as_ref().is_some_and(|r| !r.over) {
            self.abandon(ctx, CheckError::Timeout(self.deadline));
            return;
        }
        ctx.stop();
    }
}

/// Runs a distributed check of `problem` with one agent per node, named `{prefix}{i}`, on
/// `platform`, and waits for the verdict for at most `deadline`.
pub async fn check<S: Strategy + 'static>(
    platform: &Platform,
    problem: Problem,
    prefix: &str,
    deadline: Duration,
) -> Result<Report, CheckError>
where
    S::Node: Unpin + 'static,
{
    let names: Vec<String> = (0..problem.nodes())
        .map(|i| format!("{prefix}{i}"))
        .collect();
    let (tx, rx) = oneshot::channel();
    start_check::<S>(
        &platform.for_agents(),
        problem,
        &names,
        deadline,
        Reporter::Channel(tx),
    )?;
    let out = match tokio::time::timeout(deadline + Duration::from_millis(200), rx).await {
        Ok(Ok(r)) => r,
        _ => Err(CheckError::Timeout(deadline)),
    };
    for name in &names {
        let _ = platform.kill(name);
    }
    out
}

/// Starts a distributed check of `problem` with one agent per node, node `i` named
/// `names[i]`, on `platform`; node 0 gives the verdict to `report` (within `deadline`).
/// Returns the check's conversation id.
pub fn start_check<S: Strategy + 'static>(
    platform: &rade_runtime::AgentPlatform,
    problem: Problem,
    names: &[String],
    deadline: Duration,
    report: Reporter,
) -> Result<String, CheckError>
where
    S::Node: Unpin + 'static,
{
    let n = problem.nodes();
    if names.len() < n {
        return Err(CheckError::Problem(format!(
            "{n} nodes but {} agent names",
            names.len()
        )));
    }
    let peers: Vec<String> = names[..n]
        .iter()
        .map(|name| platform.full_name(name))
        .collect();
    let conversation = platform.new_conversation_id(&names[0]);
    let problem = Arc::new(problem);
    let mut agents = Vec::with_capacity(n);
    for id in 0..n {
        let inner = S::node(&problem, id).map_err(|e| CheckError::Problem(e.to_string()))?;
        agents.push(DisCspAgent::<S>::new(
            inner,
            id,
            &peers,
            &[],
            &conversation,
            deadline,
        ));
    }
    // Spawn node 0 last: its setup starts the check, and every peer must be registered.
    if agents.is_empty() {
        return Err(CheckError::Problem("no nodes".into()));
    }
    let mut root = agents.remove(0);
    for agent in agents.into_iter().rev() {
        platform
            .spawn(&names[agent.id], agent)
            .map_err(|e| CheckError::Spawn(e.to_string()))?;
    }
    root.root = Some(Root {
        problem,
        results: vec![None; n],
        done: Some(report),
        gathering: false,
        over: false,
    });
    platform
        .spawn(&names[0], root)
        .map_err(|e| CheckError::Spawn(e.to_string()))?;
    Ok(conversation)
}

impl<S: Strategy + 'static> DisCspAgent<S>
where
    S::Node: Unpin + 'static,
{
    fn new(
        inner: S::Node,
        id: NodeId,
        peers: &[String],
        platforms: &[String],
        conversation: &str,
        deadline: Duration,
    ) -> Self {
        DisCspAgent {
            node: Terminating::new(inner, id, peers.len()),
            id,
            peers: Arc::new(peers.iter().map(|p| AgentId::new(p.clone())).collect()),
            platforms: Arc::new(platforms.to_vec()),
            conversation: conversation.to_string(),
            sent: BTreeMap::new(),
            detection: 0,
            deadline,
            flushing: false,
            root: None,
        }
    }
}

/// A platform's DisCSP host ([`rade_ontology::names::discsp_host`]): starts the
/// platform's node of a check, in this process and on the platform's node, when a
/// delegator asks by a `fipa-request` ([`rade_ontology::discsp::StartNode`]), and answers
/// `inform` once it runs, or `failure` saying why not (an unreadable or malformed
/// request, a node agent named as another platform's, a name already taken).
#[derive(Debug)]
pub struct DisCspHost {
    platform: String,
}

impl DisCspHost {
    /// The host of platform `platform`.
    pub fn new(platform: &str) -> Self {
        DisCspHost {
            platform: platform.to_string(),
        }
    }

    fn start(&self, content: &str, ctx: &mut AgentContext<Self>) -> Result<(), String> {
        let s = rade_ontology::discsp::read_start(content)?;
        let full = s.peers[s.node].clone();
        let local = full.split('@').next().unwrap_or(&full).to_string();
        if rade_ontology::names::platform_of(&local) != Some(self.platform.as_str())
            || s.platforms[s.node] != self.platform
        {
            return Err(format!(
                "node {}'s agent {full} is not platform {}'s",
                s.node, self.platform
            ));
        }
        let deadline = Duration::from_millis(s.deadline_ms);
        let at = ctx.node();
        if s.awcs {
            spawn_node::<rade_constraints::discsp::Awcs>(ctx.platform(), at, &local, s, deadline)
        } else {
            spawn_node::<rade_constraints::discsp::Bounds>(ctx.platform(), at, &local, s, deadline)
        }
    }
}

fn spawn_node<S: Strategy + 'static>(
    platform: &rade_runtime::AgentPlatform,
    at: Option<Arc<str>>,
    local: &str,
    s: rade_ontology::discsp::StartNode,
    deadline: Duration,
) -> Result<(), String>
where
    S::Node: Unpin + Send + 'static,
{
    let inner = S::node(&s.part, s.node).map_err(|e| format!("the node's part: {e}"))?;
    let n = s.peers.len();
    let mut agent = DisCspAgent::<S>::new(
        inner,
        s.node,
        &s.peers,
        &s.platforms,
        &s.conversation,
        deadline,
    );
    if s.node == 0 {
        agent.root = Some(Root {
            problem: Arc::new(s.part),
            results: vec![None; n],
            done: Some(Reporter::Message(AgentId::new(s.report_to))),
            gathering: false,
            over: false,
        });
    }
    match at {
        Some(node) => platform.spawn_on(&node, local, agent),
        None => platform.spawn(local, agent),
    }
    .map(|_| ())
    .map_err(|e| format!("cannot start {local}: {e}"))
}

impl Agent for DisCspHost {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        ctx.register_responder(rade_acl::Protocol::Request, Starts);
    }
}

/// The host's answer to each request.
struct Starts;

impl rade_runtime::ResponderHandler<DisCspHost> for Starts {
    fn prepare_response(
        &mut self,
        host: &mut DisCspHost,
        opening: &AclMessage,
        ctx: &mut AgentContext<DisCspHost>,
    ) -> rade_runtime::Reply {
        if opening.ontology.as_deref() != Some(ONTOLOGY) {
            return rade_runtime::Reply::NotUnderstood(format!(
                "{} starts DisCSP nodes only (ontology {ONTOLOGY})",
                ctx.aid().name
            ));
        }
        match host.start(opening.content.as_deref().unwrap_or(""), ctx) {
            Ok(()) => rade_runtime::Reply::Inform("(started)".into()),
            Err(why) => {
                tracing::warn!(agent = %ctx.aid(), "a DisCSP node not started: {why}");
                rade_runtime::Reply::Failure(why)
            }
        }
    }
}
