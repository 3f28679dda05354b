//! The DisCSP node as a rade agent: the actor adapter of `rade_constraints::discsp`.
//!
//! Every node of a distributed check is an agent. The sans-IO node (with its termination
//! detection) decides what to send; this adapter only carries its messages as ACL `inform`s
//! (ontology [`ONTOLOGY`], language `json`, one conversation id for the whole check), and,
//! once node 0 has detected termination, gathers every node's result and message counts,
//! combines them and re-verifies a claimed solution before reporting. Every wait has a
//! deadline: node 0 reports a timeout if no verdict is reached in time.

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
}

/// One node of a distributed check, as an agent.
pub struct DisCspAgent<S: Strategy> {
    node: Terminating<S::Node>,
    id: NodeId,
    peers: Arc<Vec<AgentId>>,
    conversation: String,
    sent: BTreeMap<String, u64>,
    detection: u64,
    /// Node 0 only.
    root: Option<Root>,
}

/// A node's result, the algorithm messages it sent by kind, and its detection messages.
type Gathered = (NodeResult, BTreeMap<String, u64>, u64);

struct Root {
    problem: Arc<Problem>,
    results: Vec<Option<Gathered>>,
    done: Option<Reporter>,
    deadline: Duration,
    gathering: bool,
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
        if let Some(root) = &self.root {
            ctx.schedule(root.deadline, 0);
            let out = self.node.start();
            self.post(ctx, out);
        }
    }

    fn handle_message(&mut self, msg: AclMessage, ctx: &mut AgentContext<Self>) {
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

    fn handle_timer(&mut self, _tag: u64, ctx: &mut AgentContext<Self>) {
        if let Some(deadline) = self.root.as_ref().map(|r| r.deadline) {
            self.report(ctx, Err(CheckError::Timeout(deadline)));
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
    let peers: Arc<Vec<AgentId>> = Arc::new(
        names[..n]
            .iter()
            .map(|name| AgentId::new(platform.full_name(name)))
            .collect(),
    );
    let conversation = platform.new_conversation_id(&names[0]);
    let problem = Arc::new(problem);
    let mut nodes = Vec::with_capacity(n);
    for id in 0..n {
        let inner = S::node(&problem, id).map_err(|e| CheckError::Problem(e.to_string()))?;
        nodes.push(Terminating::new(inner, id, n));
    }
    // Spawn node 0 last: its setup starts the check, and every peer must be registered.
    let mut root = None;
    for (id, node) in nodes.into_iter().enumerate().rev() {
        let agent = DisCspAgent::<S> {
            node,
            id,
            peers: peers.clone(),
            conversation: conversation.clone(),
            sent: BTreeMap::new(),
            detection: 0,
            root: None,
        };
        if id == 0 {
            root = Some(agent);
        } else {
            platform
                .spawn(&names[id], agent)
                .map_err(|e| CheckError::Spawn(e.to_string()))?;
        }
    }
    let Some(mut root) = root else {
        return Err(CheckError::Problem("no nodes".into()));
    };
    root.root = Some(Root {
        problem,
        results: vec![None; n],
        done: Some(report),
        deadline,
        gathering: false,
    });
    platform
        .spawn(&names[0], root)
        .map_err(|e| CheckError::Spawn(e.to_string()))?;
    Ok(conversation)
}
