//! The initiator role of every protocol, towards one or more responders.

use crate::aid::AgentId;
use crate::message::AclMessage;
use crate::performative::Performative;
use crate::time::{AclDateTime, Timestamp};
use std::time::Duration;

use super::{
    expected, step, undeliverable_to, Outcome, Party, Performatives, Protocol, ProtocolError,
    SessionState, StepError, Timeouts,
};

/// What the initiator's owner learns from a message or a deadline.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum InitiatorEvent {
    /// A responder's message that fits the protocol (agree, refuse, inform, failure,
    /// propose, not-understood, accept-/reject-proposal). Dispatch on its performative.
    Message(AclMessage),
    /// The answer to a cancel: `cancelled` is true for inform, false for failure.
    CancelAnswered {
        /// The responder concerned.
        responder: String,
        /// True if it cancelled (`inform`), false if it failed to.
        cancelled: bool,
        /// Its answer.
        msg: AclMessage,
    },
    /// The AMS could not deliver our message to this responder.
    Undeliverable {
        /// The responder the AMS could not reach.
        responder: String,
        /// The AMS's reason.
        reason: String,
    },
    /// A deadline passed while waiting for this responder.
    TimedOut {
        /// The responder concerned.
        responder: String,
        /// What it had not sent yet.
        expected: Performatives,
    },
    /// Every responder has given its first answer or timed out. In Contract Net this closes
    /// the proposal phase: [`Initiator::award`] may now be called.
    AllResponses,
    /// Every session is over.
    Finished,
}

/// The initiator's verdict on one proposal (Contract Net).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Decision {
    /// Send accept-proposal, with this content (or none).
    Accept(Option<String>),
    /// Send reject-proposal, with this content (or none).
    Reject(Option<String>),
}

#[derive(Debug, Clone)]
struct Session {
    responder: AgentId,
    state: SessionState,
    /// reply-with of every message we sent in this session; answers must echo one.
    sent_reply_with: Vec<String>,
    deadline: Option<Timestamp>,
    /// The responder's latest message (a proposal, in Contract Net).
    last: Option<AclMessage>,
}

/// The initiator of one conversation.
///
/// Built by [`Initiator::start`], which returns the initiating messages (one per receiver,
/// each with its own reply-with, a conversation-id and a reply-by deadline). Feed every
/// message of the conversation to [`Initiator::handle`], call [`Initiator::poll`] when
/// [`Initiator::next_deadline`] passes, and send what [`Initiator::award`] and
/// [`Initiator::cancel`] return.
#[derive(Debug, Clone)]
pub struct Initiator {
    protocol: Protocol,
    conversation_id: String,
    sessions: Vec<Session>,
    timeouts: Timeouts,
    counter: u64,
    all_responses_reported: bool,
    finished_reported: bool,
    awarded: bool,
    /// Contract Net: how long the result of an accepted proposal is awaited, if not
    /// `timeouts.result` ([`Initiator::set_result_within`]).
    result_within: Option<Duration>,
}

impl Initiator {
    /// Contract Net: await the result of every proposal accepted from now on for `within`
    /// (a task whose result comes when it has been carried out, say), and say so in the
    /// accept-proposal's reply-by.
    pub fn set_result_within(&mut self, within: Duration) {
        self.result_within = Some(within);
    }

    /// Starts a conversation. `msg` must have an initiating performative of `protocol` and
    /// at least one receiver. Its conversation-id is kept (one is made from the sender and
    /// `now` if it has none); its reply-by, if set, is the deadline for the first
    /// responses, otherwise `timeouts.response` from `now` is, and is written into the
    /// messages as an absolute reply-by.
    pub fn start(
        protocol: Protocol,
        mut msg: AclMessage,
        now: Timestamp,
        timeouts: Timeouts,
    ) -> Result<(Initiator, Vec<AclMessage>), ProtocolError> {
        if !protocol.initiating().contains(&msg.performative) {
            return Err(ProtocolError::NotInitiating {
                protocol,
                got: msg.performative,
                expected: Performatives(protocol.initiating().to_vec()),
            });
        }
        if msg.receivers.is_empty() {
            return Err(ProtocolError::NoReceivers { protocol });
        }
        let conversation_id = msg
            .conversation_id
            .clone()
            .unwrap_or_else(|| format!("C{}_{}", msg.sender_name(), now.0));
        msg.conversation_id = Some(conversation_id.clone());
        msg.protocol = Some(protocol.name().to_string());
        let deadline = match &msg.reply_by {
            Some(d) => d.resolve(now),
            None => {
                let d = now.after(timeouts.response);
                msg.reply_by = Some(AclDateTime::from_timestamp(d));
                d
            }
        };
        let receivers = std::mem::take(&mut msg.receivers);
        let mut out = Vec::with_capacity(receivers.len());
        let mut sessions = Vec::with_capacity(receivers.len());
        for (i, r) in receivers.into_iter().enumerate() {
            let mut m = msg.clone();
            let rw = format!("{conversation_id}.{i}");
            m.reply_with = Some(rw.clone());
            m.receivers = vec![r.clone()];
            sessions.push(Session {
                responder: r,
                state: SessionState::AwaitingResponse,
                sent_reply_with: vec![rw],
                deadline: Some(deadline),
                last: None,
            });
            out.push(m);
        }
        let n = sessions.len() as u64;
        Ok((
            Initiator {
                protocol,
                conversation_id,
                sessions,
                timeouts,
                counter: n,
                all_responses_reported: false,
                finished_reported: false,
                awarded: false,
                result_within: None,
            },
            out,
        ))
    }

    /// The conversation id.
    pub fn conversation_id(&self) -> &str {
        &self.conversation_id
    }

    /// The protocol.
    pub fn protocol(&self) -> Protocol {
        self.protocol
    }

    /// The state of the session with `responder`.
    pub fn session_state(&self, responder: &str) -> Option<&SessionState> {
        self.sessions
            .iter()
            .find(|s| s.responder.name == responder)
            .map(|s| &s.state)
    }

    /// The responders whose sessions are not over yet.
    pub fn open_responders(&self) -> impl Iterator<Item = &AgentId> {
        self.sessions
            .iter()
            .filter(|s| !s.state.is_done())
            .map(|s| &s.responder)
    }

    /// True once every session is over.
    pub fn is_done(&self) -> bool {
        self.sessions.iter().all(|s| s.state.is_done())
    }

    /// The earliest deadline of any session still waiting.
    pub fn next_deadline(&self) -> Option<Timestamp> {
        self.sessions.iter().filter_map(|s| s.deadline).min()
    }

    /// Handles a message of this conversation (from a responder, or an AMS delivery
    /// failure). A message that breaks the protocol, comes late or from a stranger is an
    /// error, and leaves the state unchanged.
    pub fn handle(
        &mut self,
        msg: &AclMessage,
        now: Timestamp,
    ) -> Result<Vec<InitiatorEvent>, ProtocolError> {
        if msg.conversation_id.as_deref() != Some(self.conversation_id.as_str()) {
            return Err(ProtocolError::WrongConversation {
                conversation: self.conversation_id.clone(),
                got_conversation: msg.conversation_id.clone(),
                got: msg.performative,
            });
        }
        let sender = msg.sender_name();
        let idx = match self
            .sessions
            .iter()
            .position(|s| s.responder.name == sender)
        {
            Some(i) => i,
            None => {
                if let Some(to) = undeliverable_to(msg) {
                    if let Some(i) = self.sessions.iter().position(|s| s.responder.name == to) {
                        return Ok(self.undeliverable(i, msg));
                    }
                }
                return Err(ProtocolError::NotAParty {
                    conversation: self.conversation_id.clone(),
                    sender: sender.to_string(),
                });
            }
        };
        let conversation = self.conversation_id.clone();
        let protocol = self.protocol;
        let s = &mut self.sessions[idx];
        if let Some(deadline) = s.deadline {
            if now > deadline && s.state.waiting_for() == Some(Party::Responder) {
                return Err(ProtocolError::Late {
                    conversation,
                    sender: sender.to_string(),
                    got: msg.performative,
                    deadline,
                    at: now,
                });
            }
        }
        if let SessionState::Done(Outcome::TimedOut) = s.state {
            return Err(ProtocolError::Late {
                conversation,
                sender: sender.to_string(),
                got: msg.performative,
                deadline: s.deadline.unwrap_or(now),
                at: now,
            });
        }
        if let Some(irt) = &msg.in_reply_to {
            if !s.sent_reply_with.iter().any(|rw| rw == irt) {
                return Err(ProtocolError::InReplyToMismatch {
                    conversation,
                    sender: sender.to_string(),
                    got: msg.performative,
                    got_in_reply_to: Some(irt.clone()),
                    expected: s.sent_reply_with.clone(),
                });
            }
        }
        let was_cancelling = matches!(s.state, SessionState::Cancelling { .. });
        let next = step(protocol, &s.state, Party::Responder, msg).map_err(|e| match e {
            StepError::Unexpected(expected) => ProtocolError::UnexpectedPerformative {
                conversation: conversation.clone(),
                from: Party::Responder,
                got: msg.performative,
                state: s.state.name(),
                expected,
            },
            StepError::Over(outcome) => ProtocolError::SessionOver {
                conversation: conversation.clone(),
                sender: sender.to_string(),
                got: msg.performative,
                outcome,
            },
        })?;
        let mut events = Vec::new();
        s.deadline = match &next {
            SessionState::AwaitingResult => Some(now.after(self.timeouts.result)),
            SessionState::Cancelling { .. } => s.deadline,
            _ => None,
        };
        let cancel_answer = matches!(
            next,
            SessionState::Done(Outcome::Cancelled) | SessionState::Done(Outcome::CancelFailed)
        );
        if was_cancelling && cancel_answer {
            events.push(InitiatorEvent::CancelAnswered {
                responder: sender.to_string(),
                cancelled: next == SessionState::Done(Outcome::Cancelled),
                msg: msg.clone(),
            });
        } else {
            events.push(InitiatorEvent::Message(msg.clone()));
        }
        s.state = next;
        s.last = Some(msg.clone());
        self.progress(&mut events);
        Ok(events)
    }

    fn undeliverable(&mut self, i: usize, msg: &AclMessage) -> Vec<InitiatorEvent> {
        let s = &mut self.sessions[i];
        let mut events = Vec::new();
        if !s.state.is_done() {
            s.state = SessionState::Done(Outcome::Undeliverable);
            s.deadline = None;
            events.push(InitiatorEvent::Undeliverable {
                responder: s.responder.name.clone(),
                reason: msg.content.clone().unwrap_or_default(),
            });
        }
        self.progress(&mut events);
        events
    }

    /// The events the conversation's state implies but has not reported yet (say, every
    /// session over after an [`Initiator::award`] that rejected every proposal).
    pub fn settle(&mut self) -> Vec<InitiatorEvent> {
        let mut events = Vec::new();
        self.progress(&mut events);
        events
    }

    /// Expires the sessions whose deadline is at or before `now`.
    pub fn poll(&mut self, now: Timestamp) -> Vec<InitiatorEvent> {
        let mut events = Vec::new();
        for s in &mut self.sessions {
            if let Some(d) = s.deadline {
                if d <= now && s.state.waiting_for() == Some(Party::Responder) {
                    events.push(InitiatorEvent::TimedOut {
                        responder: s.responder.name.clone(),
                        expected: expected(self.protocol, &s.state, Party::Responder),
                    });
                    s.state = SessionState::Done(Outcome::TimedOut);
                    s.deadline = None;
                }
            }
        }
        if !events.is_empty() {
            self.progress(&mut events);
        }
        events
    }

    fn progress(&mut self, events: &mut Vec<InitiatorEvent>) {
        if !self.all_responses_reported
            && self
                .sessions
                .iter()
                .all(|s| s.state != SessionState::AwaitingResponse)
        {
            self.all_responses_reported = true;
            events.push(InitiatorEvent::AllResponses);
        }
        if !self.finished_reported && self.is_done() {
            self.finished_reported = true;
            events.push(InitiatorEvent::Finished);
        }
    }

    /// The proposals received so far (Contract Net), in receiver order.
    pub fn proposals(&self) -> Vec<&AclMessage> {
        self.sessions
            .iter()
            .filter(|s| s.state == SessionState::AwaitingDecision)
            .filter_map(|s| s.last.as_ref())
            .collect()
    }

    /// Contract Net: decides every outstanding proposal and returns the accept-proposal and
    /// reject-proposal messages. Allowed once, after [`InitiatorEvent::AllResponses`].
    pub fn award(
        &mut self,
        now: Timestamp,
        mut decide: impl FnMut(&AclMessage) -> Decision,
    ) -> Result<Vec<AclMessage>, ProtocolError> {
        if self.protocol != Protocol::ContractNet {
            return Err(self.not_ready("award", "only Contract Net has an award step"));
        }
        if self.awarded {
            return Err(self.not_ready("award", "the proposals were already decided"));
        }
        if !self.all_responses_reported {
            return Err(self.not_ready(
                "award",
                "the proposal phase is open (responses outstanding, deadline not passed)",
            ));
        }
        self.awarded = true;
        let mut out = Vec::new();
        for s in &mut self.sessions {
            if s.state != SessionState::AwaitingDecision {
                continue;
            }
            let Some(proposal) = s.last.as_ref() else {
                continue;
            };
            let (p, content) = match decide(proposal) {
                Decision::Accept(c) => (Performative::AcceptProposal, c),
                Decision::Reject(c) => (Performative::RejectProposal, c),
            };
            let mut m = proposal.reply(p);
            m.content = content;
            self.counter += 1;
            let rw = format!("{}.{}", self.conversation_id, self.counter);
            m.reply_with = Some(rw.clone());
            s.sent_reply_with.push(rw);
            s.state = if p == Performative::AcceptProposal {
                let by = now.after(self.result_within.unwrap_or(self.timeouts.result));
                if self.result_within.is_some() {
                    m.reply_by = Some(AclDateTime::from_timestamp(by));
                }
                s.deadline = Some(by);
                SessionState::AwaitingResult
            } else {
                SessionState::Done(Outcome::Rejected)
            };
            out.push(m);
        }
        let mut events = Vec::new();
        self.progress(&mut events);
        Ok(out)
    }

    /// Sends `cancel` to `responder` (or to every session that can be cancelled) with this
    /// content, and returns the messages.
    pub fn cancel(
        &mut self,
        responder: Option<&str>,
        content: Option<String>,
        now: Timestamp,
    ) -> Result<Vec<AclMessage>, ProtocolError> {
        let mut out = Vec::new();
        let protocol = self.protocol;
        for s in &mut self.sessions {
            if responder.is_some_and(|r| r != s.responder.name) {
                continue;
            }
            let mut m = AclMessage::new(Performative::Cancel)
                .with_receiver(s.responder.clone())
                .with_conversation_id(self.conversation_id.clone())
                .with_protocol(protocol.name());
            m.content = content.clone();
            self.counter += 1;
            let rw = format!("{}.{}", self.conversation_id, self.counter);
            m.reply_with = Some(rw.clone());
            match step(protocol, &s.state, Party::Initiator, &m) {
                Ok(next) => {
                    s.state = next;
                    s.sent_reply_with.push(rw);
                    s.deadline = Some(now.after(self.timeouts.cancel));
                    out.push(m);
                }
                Err(_) if responder.is_none() => {}
                Err(_) => {
                    return Err(ProtocolError::NotReady {
                        conversation: self.conversation_id.clone(),
                        action: "cancel",
                        reason: format!("the session with {} is {}", s.responder, s.state.name()),
                    })
                }
            }
        }
        if responder.is_some() && out.is_empty() {
            return Err(ProtocolError::NotAParty {
                conversation: self.conversation_id.clone(),
                sender: responder.unwrap_or_default().to_string(),
            });
        }
        Ok(out)
    }

    fn not_ready(&self, action: &'static str, reason: &str) -> ProtocolError {
        ProtocolError::NotReady {
            conversation: self.conversation_id.clone(),
            action,
            reason: reason.to_string(),
        }
    }
}
