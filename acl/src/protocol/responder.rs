//! The responder role of one conversation.

use crate::aid::AgentId;
use crate::message::AclMessage;
use crate::performative::Performative;
use crate::time::{AclDateTime, Timestamp};

use super::{
    expected, step, Outcome, Party, Performatives, Protocol, ProtocolError, SessionState,
    StepError, Timeouts,
};

/// What the responder's owner learns from an initiator's message or a deadline.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ResponderEvent {
    /// Contract Net: our proposal was accepted; the result is now owed.
    ProposalAccepted(AclMessage),
    /// Contract Net: our proposal was rejected; the session is over.
    ProposalRejected(AclMessage),
    /// The initiator asks to cancel; answer with inform (cancelled) or failure.
    CancelRequested(AclMessage),
    /// The initiator did not understand us; the session is over.
    NotUnderstood(AclMessage),
    /// We waited for the initiator's decision past the deadline; the session is over.
    TimedOut {
        /// What the initiator had not sent.
        expected: Performatives,
    },
}

/// The responder side of one conversation, built from the initiating message.
///
/// [`Responder::reply`] builds each answer (checking that the protocol allows it now) with
/// the conversation fields set; [`Responder::handle`] takes the initiator's later messages.
#[derive(Debug, Clone)]
pub struct Responder {
    protocol: Protocol,
    conversation_id: String,
    initiator: AgentId,
    state: SessionState,
    /// The initiator's latest message: the one our next reply answers.
    last_in: AclMessage,
    initiating: AclMessage,
    sent_reply_with: Vec<String>,
    deadline: Option<Timestamp>,
    timeouts: Timeouts,
    counter: u64,
}

impl Responder {
    /// Takes an initiating message. Its `:protocol` must name a protocol rade knows, its
    /// performative must open it, and it must have a conversation-id and a sender.
    pub fn new(
        msg: &AclMessage,
        _now: Timestamp,
        timeouts: Timeouts,
    ) -> Result<Responder, ProtocolError> {
        let protocol = msg
            .protocol
            .as_deref()
            .and_then(Protocol::from_name)
            .ok_or_else(|| ProtocolError::UnknownProtocol {
                got: msg.protocol.clone(),
            })?;
        if !protocol.initiating().contains(&msg.performative) {
            return Err(ProtocolError::NotInitiating {
                protocol,
                got: msg.performative,
                expected: Performatives(protocol.initiating().to_vec()),
            });
        }
        let conversation_id =
            msg.conversation_id
                .clone()
                .ok_or_else(|| ProtocolError::MissingConversationId {
                    protocol: protocol.name().to_string(),
                    got: msg.performative,
                })?;
        let initiator = msg.sender.clone().ok_or_else(|| ProtocolError::NotAParty {
            conversation: conversation_id.clone(),
            sender: "(anonymous)".to_string(),
        })?;
        Ok(Responder {
            protocol,
            conversation_id,
            initiator,
            state: SessionState::AwaitingResponse,
            last_in: msg.clone(),
            initiating: msg.clone(),
            sent_reply_with: Vec::new(),
            deadline: None,
            timeouts,
            counter: 0,
        })
    }

    /// The protocol.
    pub fn protocol(&self) -> Protocol {
        self.protocol
    }

    /// The conversation id.
    pub fn conversation_id(&self) -> &str {
        &self.conversation_id
    }

    /// The initiator.
    pub fn initiator(&self) -> &AgentId {
        &self.initiator
    }

    /// The message that opened the conversation.
    pub fn initiating(&self) -> &AclMessage {
        &self.initiating
    }

    /// The session state.
    pub fn state(&self) -> &SessionState {
        &self.state
    }

    /// True once the session is over.
    pub fn is_done(&self) -> bool {
        self.state.is_done()
    }

    /// When we stop waiting for the initiator, if we are waiting.
    pub fn next_deadline(&self) -> Option<Timestamp> {
        self.deadline
    }

    /// What we may send now.
    pub fn allowed(&self) -> Performatives {
        match &self.state {
            // Having seen the cancel, we answer it and nothing else.
            SessionState::Cancelling { .. } => Performatives(vec![
                Performative::Failure,
                Performative::Inform,
                Performative::NotUnderstood,
            ]),
            s => expected(self.protocol, s, Party::Responder),
        }
    }

    /// Builds our next message with this performative and content, if the protocol allows
    /// it now. The message answers the initiator's latest message.
    pub fn reply(
        &mut self,
        performative: Performative,
        content: Option<String>,
        now: Timestamp,
    ) -> Result<AclMessage, ProtocolError> {
        let mut m = self.last_in.reply(performative);
        m.content = content;
        m.protocol = Some(self.protocol.name().to_string());
        m.conversation_id = Some(self.conversation_id.clone());
        self.counter += 1;
        let rw = format!("{}.r{}", self.conversation_id, self.counter);
        m.reply_with = Some(rw.clone());
        let allowed = self.allowed();
        if !allowed.0.contains(&performative) {
            return Err(self.unexpected(performative, allowed));
        }
        let next = step(self.protocol, &self.state, Party::Responder, &m).map_err(|e| match e {
            StepError::Unexpected(exp) => self.unexpected(performative, exp),
            StepError::Over(outcome) => ProtocolError::SessionOver {
                conversation: self.conversation_id.clone(),
                sender: "us".into(),
                got: performative,
                outcome,
            },
        })?;
        if next == SessionState::AwaitingDecision {
            let d = match &m.reply_by {
                Some(d) => d.resolve(now),
                None => now.after(self.timeouts.decision),
            };
            m.reply_by = Some(AclDateTime::from_timestamp(d));
            self.deadline = Some(d);
        } else {
            self.deadline = None;
        }
        self.state = next;
        self.sent_reply_with.push(rw);
        Ok(m)
    }

    fn unexpected(&self, got: Performative, expected: Performatives) -> ProtocolError {
        ProtocolError::UnexpectedPerformative {
            conversation: self.conversation_id.clone(),
            from: Party::Responder,
            got,
            state: self.state.name(),
            expected,
        }
    }

    /// Handles a later message from the initiator (accept/reject-proposal, cancel,
    /// not-understood).
    pub fn handle(
        &mut self,
        msg: &AclMessage,
        now: Timestamp,
    ) -> Result<ResponderEvent, ProtocolError> {
        if msg.conversation_id.as_deref() != Some(self.conversation_id.as_str()) {
            return Err(ProtocolError::WrongConversation {
                conversation: self.conversation_id.clone(),
                got_conversation: msg.conversation_id.clone(),
                got: msg.performative,
            });
        }
        if msg.sender_name() != self.initiator.name {
            return Err(ProtocolError::NotAParty {
                conversation: self.conversation_id.clone(),
                sender: msg.sender_name().to_string(),
            });
        }
        if let Some(deadline) = self.deadline {
            if now > deadline || self.state == SessionState::Done(Outcome::TimedOut) {
                return Err(ProtocolError::Late {
                    conversation: self.conversation_id.clone(),
                    sender: self.initiator.name.clone(),
                    got: msg.performative,
                    deadline,
                    at: now,
                });
            }
        }
        let answers = matches!(
            msg.performative,
            Performative::AcceptProposal | Performative::RejectProposal
        );
        if answers {
            if let Some(irt) = &msg.in_reply_to {
                if !self.sent_reply_with.iter().any(|rw| rw == irt) {
                    return Err(ProtocolError::InReplyToMismatch {
                        conversation: self.conversation_id.clone(),
                        sender: self.initiator.name.clone(),
                        got: msg.performative,
                        got_in_reply_to: Some(irt.clone()),
                        expected: self.sent_reply_with.clone(),
                    });
                }
            }
        }
        let next =
            step(self.protocol, &self.state, Party::Initiator, msg).map_err(|e| match e {
                StepError::Unexpected(expected) => ProtocolError::UnexpectedPerformative {
                    conversation: self.conversation_id.clone(),
                    from: Party::Initiator,
                    got: msg.performative,
                    state: self.state.name(),
                    expected,
                },
                StepError::Over(outcome) => ProtocolError::SessionOver {
                    conversation: self.conversation_id.clone(),
                    sender: self.initiator.name.clone(),
                    got: msg.performative,
                    outcome,
                },
            })?;
        self.state = next;
        self.last_in = msg.clone();
        self.deadline = None;
        Ok(match msg.performative {
            Performative::AcceptProposal => ResponderEvent::ProposalAccepted(msg.clone()),
            Performative::RejectProposal => ResponderEvent::ProposalRejected(msg.clone()),
            Performative::Cancel => ResponderEvent::CancelRequested(msg.clone()),
            _ => ResponderEvent::NotUnderstood(msg.clone()),
        })
    }

    /// Expires the wait for the initiator's decision.
    pub fn poll(&mut self, now: Timestamp) -> Option<ResponderEvent> {
        let d = self.deadline?;
        if d > now {
            return None;
        }
        let exp = expected(self.protocol, &self.state, Party::Initiator);
        self.state = SessionState::Done(Outcome::TimedOut);
        Some(ResponderEvent::TimedOut { expected: exp })
    }
}
