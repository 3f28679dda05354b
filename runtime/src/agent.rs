//! The agent API users write against, and the actor that runs it.
//!
//! # Agent life cycle
//!
//! An agent is a plain struct implementing [`Agent`]. The platform wraps it in an actix
//! actor and registers it with the AMS under `local@platform`.
//!
//! 1. **Initiated.** [`Platform::spawn`] registered it; nothing has run yet.
//! 2. **Setup.** [`Agent::setup`] runs once (and again after each supervised restart). This
//!    is the place to register protocol responders and schedule timers. The agent is then
//!    **Active**.
//! 3. **Running.** Each message is routed, in this order: to the initiator of its
//!    conversation if this agent started one; to the responder session of its conversation
//!    if this agent is answering one; to a new responder session if it opens a protocol
//!    for which [`AgentContext::register_responder`] installed a handler; otherwise to
//!    [`Agent::handle_message`]. Protocol violations, late and stray protocol messages go
//!    to [`Agent::handle_protocol_error`] or the handler's `handle_out_of_sequence`, as
//!    typed errors. Timers fire [`Agent::handle_timer`].
//! 4. **Suspended / Waiting.** The AMS can suspend an agent (its messages wait, in order,
//!    until it resumes); an agent can [`AgentContext::wait`], and the next message wakes it.
//! 5. **Takedown.** [`Agent::takedown`] runs when the agent stops itself
//!    ([`AgentContext::stop`]) or the AMS deletes it; then it is deregistered and messages
//!    to it come back as failures from the AMS.
//!
//! # Callback order and threads
//!
//! * All of one agent's callbacks (its own, and its protocol handlers') run one at a time on
//!   its actor, never concurrently; every agent of a platform runs on the thread of the actix
//!   `System` (or arbiter) that spawned it, so a platform started in `#[actix::main]` is one
//!   thread. Mailboxes hold [`crate::PlatformConfig::mailbox`] messages (2^20 by default);
//!   a message to a full one is not delivered and its sender gets the AMS's `failure`
//!   (`mailbox-full`), which the platform counts.
//! * [`Agent::setup`] may send, initiate conversations and set timers: the agent is
//!   registered (Active) before it runs.
//! * For a conversation this agent initiated, each answer's callback
//!   ([`InitiatorHandler::handle_agree`], `handle_inform`, `handle_refuse`, `handle_propose`,
//!   ...) runs in the order the answers arrive; [`InitiatorHandler::handle_all_responses`]
//!   runs once every responder has answered or timed out, and for a Contract Net
//!   [`InitiatorHandler::decide`] right after it (unless the handler decides later with
//!   [`AgentContext::award`]); [`InitiatorHandler::handle_finished`] runs last, exactly once,
//!   after the callback of the message (or deadline) that ended the conversation: a result's
//!   `handle_inform` comes before `handle_finished`.
//! * Inside `handle_finished` (or any callback) the agent may [`AgentContext::initiate`]
//!   again: the new conversation has its own id.
//! * [`AgentContext::stop`] and [`AgentContext::finish`] take effect when the current
//!   callback returns: [`Agent::takedown`] runs, then the agent's end is signalled to its
//!   [`crate::AgentHandle`] and to [`crate::Platform::shutdown_and_wait`].
//!
//! A handler that panics does not take the platform down: the panic is caught and
//! counted, the agent's open responder sessions are answered with `failure`, and the agent
//! is rebuilt and set up again ([`Platform::spawn_supervised`]) or deregistered.
//!
//! [`Platform::spawn`]: crate::Platform::spawn
//! [`Platform::spawn_supervised`]: crate::Platform::spawn_supervised

use std::collections::{HashMap, VecDeque};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::Duration;

use actix::prelude::*;
use rade_acl::protocol::{
    Decision, Initiator, InitiatorEvent, Performatives, Protocol, ProtocolError, Responder,
    ResponderEvent,
};
use rade_acl::{AclMessage, AgentId, Performative, Timestamp};

use crate::lifecycle::Transition;

mod actor;

use crate::platform::{GatewayError, Platform};
pub(crate) use actor::{AgentActor, Call};

/// How many ended conversation ids an agent remembers, to tell late messages from strays.
const ENDED_MEMORY: usize = 4096;

/// An agent. Every method has a default: an agent that only runs protocols needs nothing
/// but [`Agent::setup`] to register its handlers. See the module docs for the life cycle.
pub trait Agent: Unpin + Sized + 'static {
    /// Runs once when the agent starts (and after each supervised restart).
    fn setup(&mut self, _ctx: &mut AgentContext<Self>) {}

    /// A message that no protocol session of this agent claimed. The default follows FIPA's
    /// rule: a message that asks for something (a request, query, cfp, proposal,
    /// subscription, ...) is answered `not-understood` with the reason, so that the sender
    /// learns at once instead of waiting for its deadline; an answer or a statement (inform,
    /// agree, refuse, failure, not-understood, ...) is logged and dropped, never answered,
    /// so that two agents cannot bounce not-understood between them.
    fn handle_message(&mut self, msg: AclMessage, ctx: &mut AgentContext<Self>) {
        not_understood_by_default(msg, ctx);
    }

    /// A timer set with [`AgentContext::schedule`] fired.
    fn handle_timer(&mut self, _tag: u64, _ctx: &mut AgentContext<Self>) {}

    /// A protocol message this agent could not accept: out of sequence, late, from a
    /// stranger, or for a conversation that has ended. The default logs it.
    fn handle_protocol_error(
        &mut self,
        msg: AclMessage,
        err: ProtocolError,
        ctx: &mut AgentContext<Self>,
    ) {
        tracing::warn!(agent = %ctx.aid(), from = msg.sender_name(), "{err}");
    }

    /// A node (a robotic platform's or operator station's agents) was found lost: its lease
    /// ran out ([`crate::liveness`]). The agent's open conversations with its agents have
    /// already ended in the AMS's `failure`s. The default does nothing more; the DF drops
    /// the node's registrations.
    fn node_lost(&mut self, _node: &str, _ctx: &mut AgentContext<Self>) {}

    /// Runs when the agent stops or is deleted.
    fn takedown(&mut self, _ctx: &mut AgentContext<Self>) {}
}

/// Does `p` ask its receiver for an answer (so that an agent with no use for it owes the
/// sender a `not-understood`)?
fn asks_for_an_answer(p: Performative) -> bool {
    !matches!(
        p,
        Performative::Inform
            | Performative::InformIf
            | Performative::InformRef
            | Performative::Confirm
            | Performative::Disconfirm
            | Performative::Agree
            | Performative::Refuse
            | Performative::Failure
            | Performative::NotUnderstood
    )
}

/// What [`Agent::handle_message`] does by default.
fn not_understood_by_default<A: Agent>(msg: AclMessage, ctx: &mut AgentContext<A>) {
    if asks_for_an_answer(msg.performative) && msg.sender.is_some() {
        tracing::info!(agent = %ctx.aid(), from = msg.sender_name(), "{} not understood: this agent has no handler for it", msg.performative);
        let mut r = msg.reply(Performative::NotUnderstood);
        r.content = Some(rade_acl::content::reason(
            None,
            "unexpected-act",
            Some(&format!(
                "{} has no handler for a {} in protocol {} and ontology {}",
                ctx.aid().name,
                msg.performative,
                msg.protocol.as_deref().unwrap_or("(none)"),
                msg.ontology.as_deref().unwrap_or("(none)")
            )),
        ));
        ctx.send(r);
    } else {
        tracing::debug!(agent = %ctx.aid(), from = msg.sender_name(), "{} dropped: this agent has no handler for it", msg.performative);
    }
}

/// A protocol message delivered to an agent's mailbox.
#[derive(Debug, Message)]
#[rtype(result = "()")]
pub struct Deliver(pub AclMessage);

/// Life-cycle commands from the AMS.
#[derive(Debug, Message)]
#[rtype(result = "()")]
pub(crate) enum Control {
    Suspend,
    Resume,
    Kill,
    /// A node was found lost (its name, why): its open conversations end in `failure`s.
    NodeLost(std::sync::Arc<str>, std::sync::Arc<str>),
    /// [`AgentContext::wake`]: `handle_timer(tag)` once what was queued before is handled.
    Wake(u64),
}

/// What happens to an agent whose handler panics.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RestartPolicy {
    /// Deregister it.
    Deregister,
    /// Rebuild it from its factory, at most this many times, then deregister it.
    Restart {
        /// How many rebuilds at most.
        max_restarts: u32,
    },
}

/// A responder's answer. `Later` sends nothing now: answer later with
/// [`AgentContext::respond`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Reply {
    /// `agree`: the result follows ([`ResponderHandler::prepare_result`]).
    Agree,
    /// `refuse`, with the reason as content.
    Refuse(String),
    /// `not-understood`, with the reason as content.
    NotUnderstood(String),
    /// `failure`, with the reason as content.
    Failure(String),
    /// `inform`: the result (or a notification), as content.
    Inform(String),
    /// `propose` (Contract Net), with the proposal as content.
    Propose(String),
    /// `accept-proposal` (fipa-propose's responder), with content.
    AcceptProposal(String),
    /// `reject-proposal` (fipa-propose's responder), with content.
    RejectProposal(String),
    /// Nothing now: answer later with [`AgentContext::respond`].
    Later,
}

impl Reply {
    fn parts(self) -> Option<(Performative, Option<String>)> {
        Some(match self {
            Reply::Agree => (Performative::Agree, None),
            Reply::Refuse(c) => (Performative::Refuse, Some(c)),
            Reply::NotUnderstood(c) => (Performative::NotUnderstood, Some(c)),
            Reply::Failure(c) => (Performative::Failure, Some(c)),
            Reply::Inform(c) => (Performative::Inform, Some(c)),
            Reply::Propose(c) => (Performative::Propose, Some(c)),
            Reply::AcceptProposal(c) => (Performative::AcceptProposal, Some(c)),
            Reply::RejectProposal(c) => (Performative::RejectProposal, Some(c)),
            Reply::Later => return None,
        })
    }
}

fn content_of(msg: &AclMessage) -> &str {
    msg.content.as_deref().unwrap_or("")
}

/// Callbacks of an initiator role, in JADE's spirit (`AchieveREInitiator`,
/// `ContractNetInitiator`, `SubscriptionInitiator`). All have defaults.
#[allow(unused_variables)]
pub trait InitiatorHandler<A: Agent>: 'static {
    /// A responder agreed; its result follows.
    fn handle_agree(&mut self, agent: &mut A, msg: &AclMessage, ctx: &mut AgentContext<A>) {}
    /// By default: [`InitiatorHandler::handle_no_result`].
    fn handle_refuse(&mut self, agent: &mut A, msg: &AclMessage, ctx: &mut AgentContext<A>) {
        let why = format!("{} refused: {}", msg.sender_name(), content_of(msg));
        self.handle_no_result(agent, &why, ctx);
    }
    /// By default: [`InitiatorHandler::handle_no_result`].
    fn handle_not_understood(
        &mut self,
        agent: &mut A,
        msg: &AclMessage,
        ctx: &mut AgentContext<A>,
    ) {
        let why = format!(
            "{} did not understand: {}",
            msg.sender_name(),
            content_of(msg)
        );
        self.handle_no_result(agent, &why, ctx);
    }
    /// By default: [`InitiatorHandler::handle_no_result`].
    fn handle_failure(&mut self, agent: &mut A, msg: &AclMessage, ctx: &mut AgentContext<A>) {
        let why = format!("{} failed: {}", msg.sender_name(), content_of(msg));
        self.handle_no_result(agent, &why, ctx);
    }
    /// Where the default refuse, not-understood, failure, timeout and undeliverable
    /// callbacks go: the conversation with one responder ended without a result, for the
    /// reason given (who said what, or what did not happen). For handlers that treat all
    /// of these alike.
    fn handle_no_result(&mut self, agent: &mut A, why: &str, ctx: &mut AgentContext<A>) {}
    /// A result (request, query), a notification (subscribe) or a done (contract net).
    fn handle_inform(&mut self, agent: &mut A, msg: &AclMessage, ctx: &mut AgentContext<A>) {}
    /// Contract Net: a proposal arrived (decide them all in [`InitiatorHandler::decide`]).
    fn handle_propose(&mut self, agent: &mut A, msg: &AclMessage, ctx: &mut AgentContext<A>) {}
    /// fipa-propose: the responder accepted or rejected our proposal.
    fn handle_proposal_answer(
        &mut self,
        agent: &mut A,
        msg: &AclMessage,
        ctx: &mut AgentContext<A>,
    ) {
    }
    /// A deadline passed while waiting for `responder`. By default:
    /// [`InitiatorHandler::handle_no_result`].
    fn handle_timeout(
        &mut self,
        agent: &mut A,
        responder: &str,
        expected: &Performatives,
        ctx: &mut AgentContext<A>,
    ) {
        self.handle_no_result(agent, &format!("{responder} did not answer in time"), ctx);
    }
    /// The AMS could not deliver to `responder`. By default:
    /// [`InitiatorHandler::handle_no_result`].
    fn handle_undeliverable(
        &mut self,
        agent: &mut A,
        responder: &str,
        reason: &str,
        ctx: &mut AgentContext<A>,
    ) {
        self.handle_no_result(agent, &format!("{responder} is unreachable: {reason}"), ctx);
    }
    /// The answer to our cancel.
    fn handle_cancel_answered(
        &mut self,
        agent: &mut A,
        responder: &str,
        cancelled: bool,
        ctx: &mut AgentContext<A>,
    ) {
    }
    /// Every responder answered or timed out.
    fn handle_all_responses(&mut self, agent: &mut A, ctx: &mut AgentContext<A>) {}
    /// Contract Net: `true` to decide the proposals later, with [`AgentContext::award`],
    /// instead of in [`InitiatorHandler::decide`] (a delegator that must first hear from its
    /// own delegator). The responders' decision deadline bounds the wait.
    fn decides_later(&self) -> bool {
        false
    }
    /// Contract Net: decide the proposals (in the order given); missing decisions reject.
    fn decide(
        &mut self,
        agent: &mut A,
        proposals: &[AclMessage],
        ctx: &mut AgentContext<A>,
    ) -> Vec<Decision> {
        proposals.iter().map(|_| Decision::Reject(None)).collect()
    }
    /// Every session is over.
    fn handle_finished(&mut self, agent: &mut A, ctx: &mut AgentContext<A>) {}
    /// A message of this conversation that breaks the protocol or is late.
    fn handle_out_of_sequence(
        &mut self,
        agent: &mut A,
        msg: &AclMessage,
        err: &ProtocolError,
        ctx: &mut AgentContext<A>,
    ) {
        tracing::warn!(agent = %ctx.aid(), "{err}");
    }
}

/// Callbacks of a responder role (`AchieveREResponder`, `ContractNetResponder`,
/// `SubscriptionResponder`). One handler serves every conversation of its protocol.
#[allow(unused_variables)]
pub trait ResponderHandler<A: Agent>: 'static {
    /// The answer to the opening message (agree, refuse, not-understood, inform, failure,
    /// propose, ...).
    fn prepare_response(
        &mut self,
        agent: &mut A,
        opening: &AclMessage,
        ctx: &mut AgentContext<A>,
    ) -> Reply;
    /// After an `agree`: the result (inform or failure), or `Later`.
    fn prepare_result(
        &mut self,
        agent: &mut A,
        opening: &AclMessage,
        ctx: &mut AgentContext<A>,
    ) -> Reply {
        Reply::Later
    }
    /// Contract Net: our proposal was accepted; the result.
    fn handle_accept_proposal(
        &mut self,
        agent: &mut A,
        opening: &AclMessage,
        accept: &AclMessage,
        ctx: &mut AgentContext<A>,
    ) -> Reply {
        Reply::Failure("(unimplemented)".into())
    }
    /// Contract Net: our proposal was rejected.
    fn handle_reject_proposal(
        &mut self,
        agent: &mut A,
        opening: &AclMessage,
        reject: &AclMessage,
        ctx: &mut AgentContext<A>,
    ) {
    }
    /// The initiator cancels: inform (cancelled) or failure (could not).
    fn handle_cancel(
        &mut self,
        agent: &mut A,
        opening: &AclMessage,
        cancel: &AclMessage,
        ctx: &mut AgentContext<A>,
    ) -> Reply {
        Reply::Inform(String::new())
    }
    /// The wait for the initiator's decision timed out.
    fn handle_timeout(&mut self, agent: &mut A, opening: &AclMessage, ctx: &mut AgentContext<A>) {}
    /// The initiator did not understand us.
    fn handle_not_understood(
        &mut self,
        agent: &mut A,
        opening: &AclMessage,
        msg: &AclMessage,
        ctx: &mut AgentContext<A>,
    ) {
    }
}

type Key = (String, String);

struct InitiatorSlot<A: Agent> {
    machine: Initiator,
    handler: Option<Box<dyn InitiatorHandler<A>>>,
    timer: Option<SpawnHandle>,
}

struct ResponderSlot {
    machine: Responder,
    timer: Option<SpawnHandle>,
}

/// The platform-side state of an agent (everything but the user's struct).
pub(crate) struct Core<A: Agent> {
    aid: AgentId,
    platform: Platform,
    /// What [`AgentContext::platform`] hands out: the platform without `route`.
    view: crate::platform::AgentPlatform,
    initiators: HashMap<String, InitiatorSlot<A>>,
    responders: HashMap<Key, ResponderSlot>,
    handlers: HashMap<Protocol, Box<dyn ResponderHandler<A>>>,
    suspended: bool,
    waiting: bool,
    buffered: VecDeque<AclMessage>,
    ended: VecDeque<String>,
    next_timer: u64,
    timers: HashMap<u64, SpawnHandle>,
    stop_requested: bool,
    restarts: u32,
    /// Work queued by the context for the actor to do after the callback returns.
    rearm: Vec<Rearm>,
    /// The value the agent finishes with, and the signal that it has ended.
    ending: std::sync::Arc<crate::handle::Ending>,
}

enum Rearm {
    Initiator(String),
    Responder(Key),
}

/// What an agent's callbacks can do: send, start and answer protocols, set timers, stop.
pub struct AgentContext<'a, A: Agent> {
    core: &'a mut Core<A>,
    actx: &'a mut Context<AgentActor<A>>,
}

impl<A: Agent> std::fmt::Debug for AgentContext<'_, A> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AgentContext")
            .field("aid", &self.core.aid)
            .finish()
    }
}

/// A timer set with [`AgentContext::schedule`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct TimerId(u64);

impl<'a, A: Agent> AgentContext<'a, A> {
    /// This agent's identifier.
    pub fn aid(&self) -> &AgentId {
        &self.core.aid
    }

    /// Was `msg` sent by the agent `name` (local, `bidder3`, or qualified, `bidder3@cnet`)?
    /// The transport stamps senders, so the answer can be trusted.
    pub fn is_from(&self, msg: &AclMessage, name: &str) -> bool {
        msg.sender.is_some() && self.core.platform.same_agent(msg.sender_name(), name)
    }

    /// The platform, as an agent may use it: names, deadlines, other agents' life cycle,
    /// leases and counters, but no `route` (an agent sends through this context, where
    /// the transport stamps its own name as `:sender`).
    pub fn platform(&self) -> &crate::platform::AgentPlatform {
        &self.core.view
    }

    /// The node (robotic platform or operator station) this agent belongs to, if it was
    /// spawned on one ([`Platform::spawn_on`]).
    pub fn node(&self) -> Option<std::sync::Arc<str>> {
        self.core.platform.node_of(&self.core.aid.name)
    }

    /// Fault injection: this agent's node stops beating, as if its platform were gone. One
    /// lease later it is found lost: every open conversation with its agents ends in the
    /// AMS's `failure` and later messages to them are refused. Nothing if the agent
    /// belongs to no node.
    pub fn silence_node(&self) {
        if let Some(n) = self.node() {
            self.core.platform.liveness().silence(&n);
        }
    }

    /// The current time.
    pub fn now(&self) -> Timestamp {
        Timestamp::now()
    }

    /// Sends a message. The transport stamps the sender: unset, it is this agent; naming
    /// another agent, the message is refused and this agent gets a `failure` from the AMS
    /// (counted in [`crate::Stats::forged`]). A message of an interaction protocol without
    /// a conversation-id gets a fresh one, as FIPA asks of initiators.
    pub fn send(&mut self, mut msg: AclMessage) {
        if msg.protocol.is_some() && msg.conversation_id.is_none() {
            msg.conversation_id = Some(self.new_conversation_id());
        }
        self.core.platform.route_from(&self.core.aid, msg);
    }

    /// Calls [`Agent::handle_timer`] with `tag` after `after`.
    pub fn schedule(&mut self, after: Duration, tag: u64) -> TimerId {
        let id = self.core.next_timer;
        self.core.next_timer += 1;
        let h = self
            .actx
            .run_later(after, move |act, ctx| act.fire_timer(id, tag, ctx));
        self.core.timers.insert(id, h);
        TimerId(id)
    }

    /// Calls [`Agent::handle_timer`] with `tag` once the messages already in this agent's
    /// mailbox are handled: "after what is queued", decided by the queue alone. (A zero
    /// [`AgentContext::schedule`] fires when the clock's next tick comes, so how many
    /// messages go before it depends on the machine's speed.)
    pub fn wake(&mut self, tag: u64) {
        self.actx.address().do_send(Control::Wake(tag));
    }

    /// Cancels a timer (no effect if it already fired).
    pub fn cancel_timer(&mut self, t: TimerId) {
        if let Some(h) = self.core.timers.remove(&t.0) {
            self.actx.cancel_future(h);
        }
    }

    /// Stops this agent once the current callback returns (its takedown runs).
    pub fn stop(&mut self) {
        self.core.stop_requested = true;
    }

    /// Stops this agent, as [`AgentContext::stop`], finishing with `value`: what
    /// [`crate::AgentHandle::join`] returns to whoever awaits the agent's end.
    pub fn finish<T: std::any::Any + Send>(&mut self, value: T) {
        self.core.ending.set_value(Box::new(value));
        self.core.stop_requested = true;
    }

    /// Enters the Waiting state; the next message wakes the agent.
    pub fn wait(&mut self) {
        if self
            .core
            .platform
            .transition(&self.core.aid.name, Transition::Wait)
            .is_ok()
        {
            self.core.waiting = true;
        }
    }

    /// A conversation id unique on this platform.
    pub fn new_conversation_id(&self) -> String {
        self.core.platform.new_conversation_id(&self.core.aid.name)
    }

    /// Starts a protocol as initiator; `handler` receives its events. Returns the
    /// conversation id.
    pub fn initiate(
        &mut self,
        protocol: Protocol,
        mut msg: AclMessage,
        handler: impl InitiatorHandler<A>,
    ) -> Result<String, ProtocolError> {
        msg.sender.get_or_insert_with(|| self.core.aid.clone());
        self.core.platform.qualify(&mut msg);
        if msg.conversation_id.is_none() {
            msg.conversation_id = Some(self.new_conversation_id());
        }
        if let Some(cid) = &msg.conversation_id {
            if self.core.initiators.contains_key(cid) {
                return Err(ProtocolError::NotReady {
                    conversation: cid.clone(),
                    action: "initiate",
                    reason: "this agent already runs a conversation with that id".into(),
                });
            }
        }
        let (machine, out) = Initiator::start(
            protocol,
            msg,
            Timestamp::now(),
            self.core.platform.timeouts(),
        )?;
        let cid = machine.conversation_id().to_string();
        self.core.initiators.insert(
            cid.clone(),
            InitiatorSlot {
                machine,
                handler: Some(Box::new(handler)),
                timer: None,
            },
        );
        for m in out {
            self.core.platform.route_from(&self.core.aid, m);
        }
        self.core.rearm.push(Rearm::Initiator(cid.clone()));
        Ok(cid)
    }

    /// The machine of conversation `conversation_id`, which this agent initiated (`action`
    /// names what was asked of it, for the error).
    fn initiator_slot(
        &mut self,
        conversation_id: &str,
        action: &'static str,
    ) -> Result<&mut InitiatorSlot<A>, ProtocolError> {
        self.core
            .initiators
            .get_mut(conversation_id)
            .ok_or_else(|| ProtocolError::NotReady {
                conversation: conversation_id.to_string(),
                action,
                reason: "this agent runs no such conversation".into(),
            })
    }

    /// Sends `out`, the next messages of conversation `conversation_id` that this agent
    /// initiated, and re-arms its deadline.
    fn send_in(&mut self, conversation_id: &str, out: Vec<AclMessage>) {
        for mut m in out {
            m.sender = Some(self.core.aid.clone());
            self.core.platform.route_from(&self.core.aid, m);
        }
        self.core
            .rearm
            .push(Rearm::Initiator(conversation_id.to_string()));
    }

    /// Cancels (part of) a conversation this agent initiated.
    pub fn cancel(
        &mut self,
        conversation_id: &str,
        responder: Option<&str>,
        content: Option<String>,
    ) -> Result<(), ProtocolError> {
        let slot = self.initiator_slot(conversation_id, "cancel")?;
        let out = slot.machine.cancel(responder, content, Timestamp::now())?;
        self.send_in(conversation_id, out);
        Ok(())
    }

    /// Contract Net: decides the proposals of conversation `conversation_id` now (after
    /// [`InitiatorHandler::decides_later`]); proposals `decide` does not accept are rejected.
    pub fn award(
        &mut self,
        conversation_id: &str,
        mut decide: impl FnMut(&AclMessage) -> rade_acl::protocol::Decision,
    ) -> Result<(), ProtocolError> {
        let slot = self.initiator_slot(conversation_id, "award")?;
        let out = slot.machine.award(Timestamp::now(), &mut decide)?;
        self.send_in(conversation_id, out);
        Ok(())
    }

    /// Contract Net: the result of a proposal this agent accepts in conversation
    /// `conversation_id` (from now on) is awaited for `within` instead of the platform's
    /// result timeout, and the accept-proposal's reply-by says so: for a task whose result
    /// is its execution.
    pub fn set_result_within(
        &mut self,
        conversation_id: &str,
        within: std::time::Duration,
    ) -> Result<(), ProtocolError> {
        let slot = self.initiator_slot(conversation_id, "set_result_within")?;
        slot.machine.set_result_within(within);
        Ok(())
    }

    /// Installs the handler that answers every conversation of `protocol` opened with
    /// this agent.
    pub fn register_responder(&mut self, protocol: Protocol, handler: impl ResponderHandler<A>) {
        self.core.handlers.insert(protocol, Box::new(handler));
    }

    /// Answers, later, a conversation this agent responds to (after `Reply::Later`, or a
    /// subscription notification).
    pub fn respond(
        &mut self,
        conversation_id: &str,
        initiator: &str,
        reply: Reply,
    ) -> Result<(), ProtocolError> {
        let key = (
            conversation_id.to_string(),
            self.core.platform.full_name(initiator),
        );
        let key = if self.core.responders.contains_key(&key) {
            key
        } else {
            (conversation_id.to_string(), initiator.to_string())
        };
        let Some((p, c)) = reply.parts() else {
            return Ok(());
        };
        let slot = self
            .core
            .responders
            .get_mut(&key)
            .ok_or_else(|| ProtocolError::NotReady {
                conversation: conversation_id.to_string(),
                action: "respond",
                reason: format!("this agent answers no conversation with {initiator}"),
            })?;
        let mut m = slot.machine.reply(p, c, Timestamp::now())?;
        m.sender = Some(self.core.aid.clone());
        let done = slot.machine.is_done();
        self.core.platform.route_from(&self.core.aid, m);
        if done {
            self.core.end_responder(&key, self.actx);
        } else {
            self.core.rearm.push(Rearm::Responder(key));
        }
        Ok(())
    }

    /// The open responder sessions of `protocol` (conversation id, initiator name).
    pub fn responder_sessions(&self, protocol: Protocol) -> Vec<(String, String)> {
        self.core
            .responders
            .iter()
            .filter(|(_, s)| s.machine.protocol() == protocol)
            .map(|(k, _)| k.clone())
            .collect()
    }
}

impl<A: Agent> Core<A> {
    fn remember_ended(&mut self, cid: String) {
        if self.ended.len() >= ENDED_MEMORY {
            self.ended.pop_front();
        }
        self.ended.push_back(cid);
    }

    fn end_responder(&mut self, key: &Key, actx: &mut Context<AgentActor<A>>) {
        if let Some(slot) = self.responders.remove(key) {
            if let Some(t) = slot.timer {
                actx.cancel_future(t);
            }
            self.remember_ended(key.0.clone());
        }
    }
}

/// The temporary agent behind [`Platform::request`].
pub(crate) struct Gateway {
    msg: Option<AclMessage>,
    tx: Option<tokio::sync::oneshot::Sender<Result<AclMessage, GatewayError>>>,
    deadline: Duration,
    conversation: String,
}

impl Gateway {
    pub(crate) fn new(
        msg: AclMessage,
        tx: tokio::sync::oneshot::Sender<Result<AclMessage, GatewayError>>,
        deadline: Duration,
    ) -> Self {
        Gateway {
            msg: Some(msg),
            tx: Some(tx),
            deadline,
            conversation: String::new(),
        }
    }
}

impl Agent for Gateway {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        if let Some(mut m) = self.msg.take() {
            let cid = m
                .conversation_id
                .get_or_insert_with(|| ctx.new_conversation_id())
                .clone();
            m.reply_with.get_or_insert_with(|| format!("{cid}.g"));
            if m.reply_by.is_none() {
                m.reply_by = Some(rade_acl::AclDateTime::from_timestamp(
                    Timestamp::now().after(self.deadline),
                ));
            }
            self.conversation = cid;
            ctx.send(m);
        }
        ctx.schedule(self.deadline, 0);
    }

    fn handle_message(&mut self, msg: AclMessage, ctx: &mut AgentContext<Self>) {
        if msg.conversation_id.as_deref() != Some(self.conversation.as_str()) {
            return;
        }
        // An agree promises a result: keep waiting for it.
        if msg.performative == Performative::Agree {
            return;
        }
        if let Some(tx) = self.tx.take() {
            let _ = tx.send(Ok(msg));
        }
        ctx.stop();
    }

    fn handle_timer(&mut self, _tag: u64, ctx: &mut AgentContext<Self>) {
        if let Some(tx) = self.tx.take() {
            let _ = tx.send(Err(GatewayError::Timeout(self.deadline)));
        }
        ctx.stop();
    }
}
