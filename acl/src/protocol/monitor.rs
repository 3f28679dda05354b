//! The conformance monitor: checks a recorded trace, conversation by conversation.
//!
//! A trace is the messages in the order they were sent. Messages are grouped by
//! conversation-id; the first message of a conversation names the protocol and the
//! initiator, and each of its receivers opens a session. Every later message is checked
//! against the session table ([`super::step`]) and the reply rules: an answer's
//! `in-reply-to`, when present, must be the `reply-with` of a message the other party sent in
//! that session. FIPA ACL makes `in-reply-to` optional (JADE's replies to a message without
//! `reply-with` carry none), so an answer without it is matched by conversation-id and role
//! alone; its place in the session is still checked.
//! An AMS delivery failure (a `failure` from the AMS carrying
//! [`super::UNDELIVERABLE_PARAM`]) ends the session with the agent it names. The report
//! gives, for each bad conversation, the first violating message. A trace that stops while
//! sessions still wait is not a violation: deadlines are the live machines' business.

use std::collections::HashMap;
use std::fmt;

use crate::message::AclMessage;
use crate::performative::Performative;

use super::{
    step, undeliverable_to, Outcome, Party, Protocol, ProtocolError, SessionState, StepError,
};

/// The verdict on one conversation.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Verdict {
    /// Every message conforms.
    Conforms,
    /// The conversation carries no `:protocol`; nothing was checked.
    Unchecked,
    /// The first violating message: its position in the trace (0-based) and the error.
    Violation {
        /// The message's position in the trace (0-based).
        index: usize,
        /// What is wrong with it.
        error: ProtocolError,
    },
}

/// The report on one conversation.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ConversationReport {
    /// The conversation id (`(none)` for a protocol message without one).
    pub conversation_id: String,
    /// Its `:protocol`, if it names one.
    pub protocol: Option<String>,
    /// How many messages of the trace belong to it.
    pub messages: usize,
    /// What the check found.
    pub verdict: Verdict,
}

impl ConversationReport {
    /// True unless there is a violation.
    pub fn is_ok(&self) -> bool {
        !matches!(self.verdict, Verdict::Violation { .. })
    }
}

/// `s` with its control characters escaped (`\n`, `\u{1b}`): a conversation id or a
/// protocol name comes from the trace, and a report line must not be able to forge other
/// lines (or terminal commands) with it.
fn printable(s: &str) -> std::borrow::Cow<'_, str> {
    if s.chars().any(char::is_control) {
        s.chars()
            .map(|c| {
                if c.is_control() {
                    c.escape_default().to_string()
                } else {
                    c.to_string()
                }
            })
            .collect::<String>()
            .into()
    } else {
        s.into()
    }
}

impl fmt::Display for ConversationReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let proto = self.protocol.as_deref().unwrap_or("no protocol");
        write!(
            f,
            "{} ({}, {} messages): ",
            printable(&self.conversation_id),
            printable(proto),
            self.messages
        )?;
        match &self.verdict {
            Verdict::Conforms => f.write_str("ok"),
            Verdict::Unchecked => f.write_str("ok (unchecked: no protocol)"),
            Verdict::Violation { index, error } => {
                let error = error.to_string();
                write!(
                    f,
                    "violation at message {}: {}",
                    index + 1,
                    printable(&error)
                )
            }
        }
    }
}

#[derive(Debug)]
struct MonSession {
    state: SessionState,
    from_initiator: Vec<String>,
    from_responder: Vec<String>,
}

impl MonSession {
    fn opened_by(msg: &AclMessage) -> MonSession {
        MonSession {
            state: SessionState::AwaitingResponse,
            from_initiator: msg.reply_with.iter().cloned().collect(),
            from_responder: Vec::new(),
        }
    }
}

#[derive(Debug)]
struct Conv {
    id: String,
    protocol_name: Option<String>,
    protocol: Option<Protocol>,
    initiator: String,
    sessions: HashMap<String, MonSession>,
    messages: usize,
    verdict: Verdict,
    /// The initiator was found unreachable: what a responder had already sent it is in
    /// flight and comes back from the AMS too.
    initiator_gone: bool,
}

/// Checks a whole trace. Reports come in the order conversations first appear.
pub fn check_trace(trace: &[AclMessage]) -> Vec<ConversationReport> {
    let mut order: Vec<String> = Vec::new();
    let mut convs: HashMap<String, Conv> = HashMap::new();
    let mut loose: Vec<ConversationReport> = Vec::new();
    for (index, msg) in trace.iter().enumerate() {
        let Some(cid) = msg.conversation_id.clone() else {
            if let Some(p) = &msg.protocol {
                loose.push(ConversationReport {
                    conversation_id: "(none)".into(),
                    protocol: Some(p.clone()),
                    messages: 1,
                    verdict: Verdict::Violation {
                        index,
                        error: ProtocolError::MissingConversationId {
                            protocol: p.clone(),
                            got: msg.performative,
                        },
                    },
                });
            }
            continue;
        };
        match convs.get_mut(&cid) {
            None => {
                order.push(cid.clone());
                convs.insert(cid.clone(), open(cid, index, msg));
            }
            Some(c) => {
                c.messages += 1;
                if matches!(c.verdict, Verdict::Conforms) {
                    if let Err(error) = check(c, msg) {
                        c.verdict = Verdict::Violation { index, error };
                    }
                }
            }
        }
    }
    let mut out: Vec<ConversationReport> = order
        .into_iter()
        .filter_map(|id| convs.remove(&id))
        .map(|c| ConversationReport {
            conversation_id: c.id,
            protocol: c.protocol_name,
            messages: c.messages,
            verdict: c.verdict,
        })
        .collect();
    out.extend(loose);
    out
}

fn open(id: String, index: usize, msg: &AclMessage) -> Conv {
    let mut c = Conv {
        id: id.clone(),
        protocol_name: msg.protocol.clone(),
        protocol: None,
        initiator: msg.sender_name().to_string(),
        sessions: HashMap::new(),
        messages: 1,
        verdict: Verdict::Conforms,
        initiator_gone: false,
    };
    let Some(name) = &msg.protocol else {
        c.verdict = Verdict::Unchecked;
        return c;
    };
    let Some(protocol) = Protocol::from_name(name) else {
        c.verdict = Verdict::Violation {
            index,
            error: ProtocolError::UnknownProtocol {
                got: Some(name.clone()),
            },
        };
        return c;
    };
    c.protocol = Some(protocol);
    if !protocol.initiating().contains(&msg.performative) {
        c.verdict = Verdict::Violation {
            index,
            error: ProtocolError::NotInitiating {
                protocol,
                got: msg.performative,
                expected: super::Performatives(protocol.initiating().to_vec()),
            },
        };
        return c;
    }
    if msg.receivers.is_empty() {
        c.verdict = Verdict::Violation {
            index,
            error: ProtocolError::NoReceivers { protocol },
        };
        return c;
    }
    for r in &msg.receivers {
        c.sessions
            .insert(r.name.clone(), MonSession::opened_by(msg));
    }
    c
}

fn check(c: &mut Conv, msg: &AclMessage) -> Result<(), ProtocolError> {
    let Some(protocol) = c.protocol else {
        return Ok(());
    };
    if let Some(p) = &msg.protocol {
        if !p.eq_ignore_ascii_case(protocol.name()) {
            return Err(ProtocolError::ProtocolMismatch {
                conversation: c.id.clone(),
                expected: protocol,
                got: p.clone(),
            });
        }
    }
    let sender = msg.sender_name();
    if sender == c.initiator {
        if msg.receivers.is_empty() {
            return Err(ProtocolError::NoReceivers { protocol });
        }
        for r in &msg.receivers {
            // One initiating message per receiver (JADE clones the cfp) opens a session each.
            if protocol.initiating().contains(&msg.performative)
                && !c.sessions.contains_key(&r.name)
            {
                c.sessions
                    .insert(r.name.clone(), MonSession::opened_by(msg));
                continue;
            }
            let s = c
                .sessions
                .get_mut(&r.name)
                .ok_or_else(|| ProtocolError::NotAParty {
                    conversation: c.id.clone(),
                    sender: r.name.clone(),
                })?;
            let answers = matches!(
                msg.performative,
                Performative::AcceptProposal | Performative::RejectProposal
            );
            if answers {
                check_in_reply_to(&c.id, sender, msg, &s.from_responder)?;
            }
            s.state = advance(&c.id, protocol, &s.state, Party::Initiator, sender, msg)?;
            s.from_initiator.extend(msg.reply_with.iter().cloned());
        }
        return Ok(());
    }
    if c.initiator_gone {
        // Nothing reaches the initiator any more: a responder's message to it was sent
        // before the responder heard (it bounces), and so are the AMS's notices.
        let to_initiator = msg.receivers.iter().all(|r| r.name == c.initiator);
        let notice = undeliverable_to(msg).is_some()
            && msg.sender.as_ref().is_some_and(|a| a.local_name() == "ams");
        if (to_initiator && c.sessions.contains_key(sender)) || notice {
            return Ok(());
        }
    }
    if let Some(s) = c.sessions.get_mut(sender) {
        check_in_reply_to(&c.id, sender, msg, &s.from_initiator)?;
        s.state = advance(&c.id, protocol, &s.state, Party::Responder, sender, msg)?;
        s.from_responder.extend(msg.reply_with.iter().cloned());
        return Ok(());
    }
    if let Some(to) = undeliverable_to(msg) {
        if msg.sender.as_ref().is_some_and(|a| a.local_name() == "ams") {
            if let Some(s) = c.sessions.get_mut(to) {
                s.state = SessionState::Done(Outcome::Undeliverable);
                return Ok(());
            }
            // The initiator itself is unreachable (stopped, or its node lost): a responder's
            // message came back, and the conversation can go no further.
            if to == c.initiator
                && msg
                    .receivers
                    .iter()
                    .any(|r| c.sessions.contains_key(&r.name))
            {
                for s in c.sessions.values_mut() {
                    s.state = SessionState::Done(Outcome::Undeliverable);
                }
                c.initiator_gone = true;
                return Ok(());
            }
        }
    }
    Err(ProtocolError::NotAParty {
        conversation: c.id.clone(),
        sender: sender.to_string(),
    })
}

fn check_in_reply_to(
    conversation: &str,
    sender: &str,
    msg: &AclMessage,
    sent: &[String],
) -> Result<(), ProtocolError> {
    match &msg.in_reply_to {
        // Optional in FIPA ACL: the conversation-id and the sender's role place it.
        None => Ok(()),
        Some(_) if sent.is_empty() => Ok(()),
        Some(irt) if sent.iter().any(|s| s == irt) => Ok(()),
        other => Err(ProtocolError::InReplyToMismatch {
            conversation: conversation.to_string(),
            sender: sender.to_string(),
            got: msg.performative,
            got_in_reply_to: other.clone(),
            expected: sent.to_vec(),
        }),
    }
}

fn advance(
    conversation: &str,
    protocol: Protocol,
    state: &SessionState,
    from: Party,
    sender: &str,
    msg: &AclMessage,
) -> Result<SessionState, ProtocolError> {
    step(protocol, state, from, msg).map_err(|e| match e {
        StepError::Unexpected(expected) => ProtocolError::UnexpectedPerformative {
            conversation: conversation.to_string(),
            from,
            got: msg.performative,
            state: state.name(),
            expected,
        },
        StepError::Over(outcome) => ProtocolError::SessionOver {
            conversation: conversation.to_string(),
            sender: sender.to_string(),
            got: msg.performative,
            outcome,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Issue 24: a newline in a conversation id was printed raw by `rade trace check`, so
    /// a trace could forge report lines of its own.
    #[test]
    fn a_report_line_cannot_forge_other_lines() {
        let r = ConversationReport {
            conversation_id: "c1\nc2 (fipa-request, 2 messages): ok\u{1b}[2J".into(),
            protocol: Some("fipa-request\r".into()),
            messages: 3,
            verdict: Verdict::Conforms,
        };
        let line = r.to_string();
        assert!(!line.chars().any(char::is_control), "{line:?}");
        assert!(
            line.starts_with("c1\\nc2 (fipa-request, 2 messages): ok\\u{1b}[2J"),
            "{line}"
        );
        assert!(line.contains("(fipa-request\\r, 3 messages): ok"), "{line}");
        assert_eq!(printable("plain id"), "plain id");
    }
}
