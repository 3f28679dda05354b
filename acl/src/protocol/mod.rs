//! FIPA interaction protocols as sans-IO state machines.
//!
//! One table, [`step`], says which performative each party may send in each state of an
//! initiator-responder *session* (one initiator talking to one responder within one
//! conversation). Three things are built on it and on nothing else, so they cannot
//! disagree:
//!
//! * [`Initiator`]: the initiator role towards N responders (Request, Query, Request-When,
//!   Contract Net with its proposal deadline and award step, Subscribe, Propose);
//! * [`Responder`]: the responder role of one conversation;
//! * [`monitor`]: the conformance monitor that checks a recorded trace.
//!
//! The state machines never read a clock or touch I/O: the caller passes `now` and sends
//! the messages they return. Every state in which a role waits for the other party has a
//! deadline (`reply-by`, or a [`Timeouts`] default); [`Initiator::poll`] and
//! [`Responder::poll`] report what expired. Unlike JADE, waiting for the result after an
//! `agree` is bounded too.
//!
//! Protocols and the states of a session, numbered as the FIPA specifications draw them:
//!
//! * `fipa-request` (SC00026H), `fipa-query` (SC00027H), `fipa-request-when` (SC00028H):
//!   (1) I: request | query-if | query-ref | request-when → (2) `AwaitingResponse`;
//!   R: agree → (3) `AwaitingResult`; R: refuse → done; R: inform | failure → done.
//!   (3) R: inform | failure → done.
//! * `fipa-contract-net` (SC00029H): (1) I: cfp → (2) `AwaitingResponse`; R: propose →
//!   (3) `AwaitingDecision`; R: refuse | failure → done. (3) I: accept-proposal →
//!   (4) `AwaitingResult`; I: reject-proposal → done. (4) R: inform | failure → done.
//! * `fipa-subscribe` (SC00035H): (1) I: subscribe → (2) `AwaitingResponse`; R: agree |
//!   inform → (3) `Notifying`; R: refuse | failure → done. (3) R: inform → (3); R: failure →
//!   done.
//! * `fipa-propose` (SC00036H): (1) I: propose → (2); R: accept-proposal | reject-proposal →
//!   done.
//! * Everywhere: `not-understood` from either party ends the session. The cancel
//!   meta-protocol: in any waiting state of every protocol but fipa-propose, I: cancel →
//!   `Cancelling`; R: inform (cancelled) | failure (could not cancel) answering the cancel
//!   ends the session. Messages the responder sent before it saw the cancel may still
//!   arrive; they are checked against the state before the cancel.

mod initiator;
pub mod monitor;
mod responder;

use std::fmt;
use std::time::Duration;

pub use initiator::{Decision, Initiator, InitiatorEvent};
pub use responder::{Responder, ResponderEvent};

use crate::message::AclMessage;
use crate::performative::Performative;
use crate::time::Timestamp;

/// The name of the user-defined parameter with which the AMS marks a delivery failure: its
/// value is the name of the agent the message could not be delivered to.
pub const UNDELIVERABLE_PARAM: &str = "X-rade-undeliverable";

/// The interaction protocols rade implements.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Protocol {
    /// fipa-request.
    Request,
    /// fipa-query (query-if, query-ref).
    Query,
    /// fipa-request-when.
    RequestWhen,
    /// fipa-contract-net.
    ContractNet,
    /// fipa-subscribe.
    Subscribe,
    /// fipa-propose.
    Propose,
}

impl Protocol {
    /// Every protocol.
    pub const ALL: [Protocol; 6] = [
        Protocol::Request,
        Protocol::Query,
        Protocol::RequestWhen,
        Protocol::ContractNet,
        Protocol::Subscribe,
        Protocol::Propose,
    ];

    /// The `:protocol` name.
    pub fn name(self) -> &'static str {
        match self {
            Protocol::Request => "fipa-request",
            Protocol::Query => "fipa-query",
            Protocol::RequestWhen => "fipa-request-when",
            Protocol::ContractNet => "fipa-contract-net",
            Protocol::Subscribe => "fipa-subscribe",
            Protocol::Propose => "fipa-propose",
        }
    }

    /// Looks a `:protocol` name up (case-insensitive).
    pub fn from_name(name: &str) -> Option<Protocol> {
        Protocol::ALL
            .into_iter()
            .find(|p| p.name().eq_ignore_ascii_case(name))
    }

    /// The protocol a conversation opened by `p` follows when it names none: the one FIPA
    /// protocol that `p` opens (`request` → fipa-request, `query-if`/`query-ref` →
    /// fipa-query, `cfp` → fipa-contract-net, ...), or `None` if no protocol opens with it.
    pub fn opened_by(p: Performative) -> Option<Protocol> {
        Protocol::ALL
            .into_iter()
            .find(|proto| proto.initiating().contains(&p))
    }

    /// The performatives that open a conversation of this protocol.
    pub fn initiating(self) -> &'static [Performative] {
        match self {
            Protocol::Request => &[Performative::Request],
            Protocol::Query => &[Performative::QueryIf, Performative::QueryRef],
            Protocol::RequestWhen => &[Performative::RequestWhen],
            Protocol::ContractNet => &[Performative::Cfp],
            Protocol::Subscribe => &[Performative::Subscribe],
            Protocol::Propose => &[Performative::Propose],
        }
    }
}

impl fmt::Display for Protocol {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Which side of a session sends a message.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Party {
    /// The party that opened the conversation.
    Initiator,
    /// A party that answers it.
    Responder,
}

impl fmt::Display for Party {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Party::Initiator => "initiator",
            Party::Responder => "responder",
        })
    }
}

/// How a session ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Outcome {
    /// The responder refused.
    Refused,
    /// One party did not understand the other.
    NotUnderstood,
    /// The responder reported failure.
    Failed,
    /// The responder informed the result (or the subscription ended normally).
    Completed,
    /// The initiator rejected the proposal (Contract Net), or the responder rejected it
    /// (fipa-propose).
    Rejected,
    /// The responder accepted the proposal (fipa-propose).
    Accepted,
    /// The cancel was confirmed.
    Cancelled,
    /// The responder could not cancel.
    CancelFailed,
    /// A deadline passed.
    TimedOut,
    /// The message could not be delivered to the responder.
    Undeliverable,
}

impl fmt::Display for Outcome {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(self, f)
    }
}

/// The state of one session, named for what it waits for.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SessionState {
    /// Nothing sent yet.
    Idle,
    /// The initiating message is out; the responder's first answer is awaited.
    AwaitingResponse,
    /// The responder agreed (or its proposal was accepted); the result is awaited.
    AwaitingResult,
    /// Contract Net: the responder proposed; the initiator's decision is awaited.
    AwaitingDecision,
    /// Subscribe: the subscription stands and notifications flow.
    Notifying,
    /// The initiator sent `cancel`; its answer is awaited.
    Cancelling {
        /// reply-with of the cancel, which the answer must echo (if it was set).
        cancel_reply_with: Option<String>,
        /// The state before the cancel, against which crossing messages are checked.
        before: Box<SessionState>,
    },
    /// The session is over.
    Done(Outcome),
}

impl SessionState {
    /// A short name for error messages.
    pub fn name(&self) -> &'static str {
        match self {
            SessionState::Idle => "idle",
            SessionState::AwaitingResponse => "awaiting-response",
            SessionState::AwaitingResult => "awaiting-result",
            SessionState::AwaitingDecision => "awaiting-decision",
            SessionState::Notifying => "notifying",
            SessionState::Cancelling { .. } => "cancelling",
            SessionState::Done(_) => "done",
        }
    }

    /// True once the session is over.
    pub fn is_done(&self) -> bool {
        matches!(self, SessionState::Done(_))
    }

    /// Who is expected to send next (`None` when done or idle-awaiting the initiator).
    pub fn waiting_for(&self) -> Option<Party> {
        match self {
            SessionState::AwaitingResponse
            | SessionState::AwaitingResult
            | SessionState::Notifying
            | SessionState::Cancelling { .. } => Some(Party::Responder),
            SessionState::Idle | SessionState::AwaitingDecision => Some(Party::Initiator),
            SessionState::Done(_) => None,
        }
    }
}

/// A performative list that prints as `agree, refuse, ...`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Performatives(pub Vec<Performative>);

impl fmt::Display for Performatives {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.0.is_empty() {
            return f.write_str("nothing");
        }
        for (i, p) in self.0.iter().enumerate() {
            if i > 0 {
                f.write_str(", ")?;
            }
            f.write_str(p.as_str())?;
        }
        Ok(())
    }
}

/// A protocol violation or misuse. Every variant names the conversation; those about a
/// wrong message name what was expected instead.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ProtocolError {
    #[error("conversation {conversation}: the {from} may not send {got} while {state}; expected {expected}")]
    /// A performative the protocol does not allow at this point.
    UnexpectedPerformative {
        /// The conversation's id.
        conversation: String,
        /// Which party sent it.
        from: Party,
        /// What the message had.
        got: Performative,
        /// The session's state.
        state: &'static str,
        /// What was expected instead.
        expected: Performatives,
    },
    #[error("conversation {conversation}: {got} from {sender} after the session ended ({outcome}); expected nothing")]
    /// A message after the session ended.
    SessionOver {
        /// The conversation's id.
        conversation: String,
        /// Who sent it.
        sender: String,
        /// What the message had.
        got: Performative,
        /// How the session ended.
        outcome: Outcome,
    },
    #[error("conversation {conversation}: {got} from {sender} is late: the deadline was {deadline}, it came at {at}; expected nothing")]
    /// A message after its deadline.
    Late {
        /// The conversation's id.
        conversation: String,
        /// Who sent it.
        sender: String,
        /// What the message had.
        got: Performative,
        /// The deadline that passed.
        deadline: Timestamp,
        /// When the message came.
        at: Timestamp,
    },
    #[error("conversation {conversation}: {sender} is not a party to it")]
    /// A message from an agent that is not a party to the conversation.
    NotAParty {
        /// The conversation's id.
        conversation: String,
        /// Who sent it.
        sender: String,
    },
    #[error("message {got} belongs to conversation {got_conversation:?}, not {conversation}")]
    /// A message of another conversation.
    WrongConversation {
        /// The conversation's id.
        conversation: String,
        /// The conversation-id the message carried.
        got_conversation: Option<String>,
        /// What the message had.
        got: Performative,
    },
    #[error("{got} opens no {protocol} conversation; expected {expected}")]
    /// A message that cannot open a conversation of this protocol.
    NotInitiating {
        /// The protocol.
        protocol: Protocol,
        /// What the message had.
        got: Performative,
        /// What was expected instead.
        expected: Performatives,
    },
    #[error("unknown or missing :protocol {got:?}; expected one of fipa-request, fipa-query, fipa-request-when, fipa-contract-net, fipa-subscribe, fipa-propose")]
    /// A `:protocol` rade does not know, or none.
    UnknownProtocol {
        /// The `:protocol` given, if any.
        got: Option<String>,
    },
    #[error(
        "conversation {conversation}: :protocol {got:?} differs from the conversation's {expected}"
    )]
    /// A message naming another protocol than its conversation.
    ProtocolMismatch {
        /// The conversation's id.
        conversation: String,
        /// What was expected instead.
        expected: Protocol,
        /// What the message had.
        got: String,
    },
    #[error("conversation {conversation}: {got} from {sender} has in-reply-to {got_in_reply_to:?}; expected one of {expected:?}")]
    /// An `in-reply-to` that names no `reply-with` of the other party.
    InReplyToMismatch {
        /// The conversation's id.
        conversation: String,
        /// Who sent it.
        sender: String,
        /// What the message had.
        got: Performative,
        /// The `in-reply-to` the message carried.
        got_in_reply_to: Option<String>,
        /// What was expected instead.
        expected: Vec<String>,
    },
    #[error("{got} without :conversation-id in a {protocol} conversation")]
    /// A protocol message without a conversation-id.
    MissingConversationId {
        /// The protocol named.
        protocol: String,
        /// The performative received.
        got: Performative,
    },
    #[error("a {protocol} initiation needs at least one receiver")]
    /// An initiation with no receiver.
    NoReceivers {
        /// The protocol to open.
        protocol: Protocol,
    },
    #[error("conversation {conversation} has ended: {got} from {sender} came after it; expected nothing")]
    /// A message for a conversation this agent has ended.
    ConversationEnded {
        /// The conversation's id.
        conversation: String,
        /// Who sent it.
        sender: String,
        /// What the message had.
        got: Performative,
    },
    #[error("conversation {conversation}: cannot {action} now: {reason}")]
    /// An action the machine cannot take yet (awarding before every proposal is in).
    NotReady {
        /// The conversation's id.
        conversation: String,
        /// What was asked of the machine.
        action: &'static str,
        /// Why it cannot be done yet.
        reason: String,
    },
}

/// Default deadlines for waits that the messages do not bound themselves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Timeouts {
    /// For the first response, when the initiating message has no `reply-by`.
    pub response: Duration,
    /// For the result after `agree` or `accept-proposal`.
    pub result: Duration,
    /// For the initiator's accept/reject after a `propose` without `reply-by`.
    pub decision: Duration,
    /// For the answer to a `cancel`.
    pub cancel: Duration,
}

impl Default for Timeouts {
    fn default() -> Self {
        Timeouts {
            response: Duration::from_secs(10),
            result: Duration::from_secs(30),
            decision: Duration::from_secs(30),
            cancel: Duration::from_secs(5),
        }
    }
}

/// A rule of the session table was broken: what was expected instead.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum StepError {
    /// The performative is not allowed from this party in this state.
    Unexpected(Performatives),
    /// The session is over.
    Over(Outcome),
}

/// The session table: the state after `from` sends `msg` in `state`, or what was expected.
pub fn step(
    protocol: Protocol,
    state: &SessionState,
    from: Party,
    msg: &AclMessage,
) -> Result<SessionState, StepError> {
    if let SessionState::Done(o) = state {
        return Err(StepError::Over(*o));
    }
    next_state(protocol, state, from, msg)
        .ok_or_else(|| StepError::Unexpected(expected(protocol, state, from)))
}

/// The table itself: `None` if the move is not allowed.
fn next_state(
    protocol: Protocol,
    state: &SessionState,
    from: Party,
    msg: &AclMessage,
) -> Option<SessionState> {
    use Outcome as O;
    use Party::{Initiator as I, Responder as R};
    use Performative as P;
    use SessionState as S;
    let p = msg.performative;
    if let S::Done(_) = state {
        return None;
    }
    if p == P::NotUnderstood && *state != S::Idle {
        return Some(S::Done(O::NotUnderstood));
    }
    let result_like = matches!(
        protocol,
        Protocol::Request | Protocol::Query | Protocol::RequestWhen
    );
    match (state, from) {
        (S::Idle, I) if protocol.initiating().contains(&p) => Some(S::AwaitingResponse),
        (S::AwaitingResponse | S::AwaitingResult | S::AwaitingDecision | S::Notifying, I)
            if p == P::Cancel && protocol != Protocol::Propose =>
        {
            Some(S::Cancelling {
                cancel_reply_with: msg.reply_with.clone(),
                before: Box::new(state.clone()),
            })
        }
        (S::AwaitingResponse, R) => match (protocol, p) {
            (_, P::Agree) if result_like => Some(S::AwaitingResult),
            (_, P::Inform) if result_like => Some(S::Done(O::Completed)),
            (Protocol::ContractNet, P::Propose) => Some(S::AwaitingDecision),
            (Protocol::Subscribe, P::Agree | P::Inform) => Some(S::Notifying),
            (Protocol::Propose, P::AcceptProposal) => Some(S::Done(O::Accepted)),
            (Protocol::Propose, P::RejectProposal) => Some(S::Done(O::Rejected)),
            (Protocol::Propose, _) => None,
            (_, P::Refuse) => Some(S::Done(O::Refused)),
            (_, P::Failure) => Some(S::Done(O::Failed)),
            _ => None,
        },
        (S::AwaitingResult, R) => match p {
            P::Inform => Some(S::Done(O::Completed)),
            P::Failure => Some(S::Done(O::Failed)),
            _ => None,
        },
        (S::AwaitingDecision, I) => match p {
            P::AcceptProposal => Some(S::AwaitingResult),
            P::RejectProposal => Some(S::Done(O::Rejected)),
            _ => None,
        },
        (S::Notifying, R) => match p {
            P::Inform => Some(S::Notifying),
            P::Failure => Some(S::Done(O::Failed)),
            _ => None,
        },
        (
            S::Cancelling {
                cancel_reply_with,
                before,
            },
            R,
        ) => {
            let answers_cancel = match cancel_reply_with {
                None => true,
                Some(rw) => msg.in_reply_to.as_deref() == Some(rw.as_str()),
            };
            if answers_cancel && p == P::Inform {
                Some(S::Done(O::Cancelled))
            } else if answers_cancel && p == P::Failure {
                Some(S::Done(O::CancelFailed))
            } else if answers_cancel && cancel_reply_with.is_some() {
                // Only inform or failure may answer a cancel.
                None
            } else {
                // A message the responder sent before it saw the cancel.
                match next_state(protocol, before, R, msg)? {
                    S::Done(o) => Some(S::Done(o)),
                    after => Some(S::Cancelling {
                        cancel_reply_with: cancel_reply_with.clone(),
                        before: Box::new(after),
                    }),
                }
            }
        }
        _ => None,
    }
}

/// The performatives `from` may send in `state`.
pub fn expected(protocol: Protocol, state: &SessionState, from: Party) -> Performatives {
    let mut probe = AclMessage::new(Performative::Inform);
    if let SessionState::Cancelling {
        cancel_reply_with: Some(rw),
        ..
    } = state
    {
        probe.in_reply_to = Some(rw.clone());
    }
    Performatives(
        Performative::ALL
            .into_iter()
            .filter(|&p| {
                probe.performative = p;
                next_state(protocol, state, from, &probe).is_some()
            })
            .collect(),
    )
}

/// Reads the responder name from an AMS delivery failure.
pub fn undeliverable_to(msg: &AclMessage) -> Option<&str> {
    if msg.performative != Performative::Failure {
        return None;
    }
    msg.user_param(UNDELIVERABLE_PARAM)?.as_text()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(p: Performative) -> AclMessage {
        AclMessage::new(p)
    }

    #[test]
    fn request_table() {
        use Performative as P;
        let pr = Protocol::Request;
        let s = step(pr, &SessionState::Idle, Party::Initiator, &m(P::Request)).expect("opens");
        assert_eq!(s, SessionState::AwaitingResponse);
        assert_eq!(
            expected(pr, &s, Party::Responder).0,
            vec![P::Agree, P::Failure, P::Inform, P::NotUnderstood, P::Refuse]
        );
        let s = step(pr, &s, Party::Responder, &m(P::Agree)).expect("agree");
        assert_eq!(
            step(pr, &s, Party::Responder, &m(P::Agree)),
            Err(StepError::Unexpected(Performatives(vec![
                P::Failure,
                P::Inform,
                P::NotUnderstood
            ])))
        );
        let s = step(pr, &s, Party::Responder, &m(P::Inform)).expect("result");
        assert_eq!(s, SessionState::Done(Outcome::Completed));
        assert_eq!(
            step(pr, &s, Party::Responder, &m(P::Inform)),
            Err(StepError::Over(Outcome::Completed))
        );
    }

    #[test]
    fn cancel_answer_must_echo_the_cancel() {
        use Performative as P;
        let pr = Protocol::Subscribe;
        let s = SessionState::Notifying;
        let s = step(pr, &s, Party::Initiator, &m(P::Cancel).with_reply_with("k")).expect("cancel");
        // A notification crossing the cancel keeps the session cancelling.
        let s = step(
            pr,
            &s,
            Party::Responder,
            &m(P::Inform).with_in_reply_to("other"),
        )
        .expect("crossing notification");
        assert!(matches!(s, SessionState::Cancelling { .. }));
        let s = step(
            pr,
            &s,
            Party::Responder,
            &m(P::Inform).with_in_reply_to("k"),
        )
        .expect("done");
        assert_eq!(s, SessionState::Done(Outcome::Cancelled));
    }

    #[test]
    fn propose_protocol_has_no_cancel() {
        let s = SessionState::AwaitingResponse;
        assert!(step(
            Protocol::Propose,
            &s,
            Party::Initiator,
            &m(Performative::Cancel)
        )
        .is_err());
    }
}
