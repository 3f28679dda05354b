//! Message templates: predicates over messages, as JADE's `MessageTemplate`.

use crate::message::AclMessage;
use crate::performative::Performative;

/// A predicate over messages. Templates compose with [`MessageTemplate::and`],
/// [`MessageTemplate::or`] and [`MessageTemplate::not`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum MessageTemplate {
    /// Matches every message.
    All,
    /// Matches the performative.
    Performative(Performative),
    /// Matches the conversation-id.
    ConversationId(String),
    /// Matches the protocol.
    Protocol(String),
    /// Matches the sender's name.
    Sender(String),
    /// Matches if any receiver has this name.
    Receiver(String),
    /// Matches the ontology.
    Ontology(String),
    /// Matches the content language.
    Language(String),
    /// Matches the `reply-with`.
    ReplyWith(String),
    /// Matches the `in-reply-to`.
    InReplyTo(String),
    /// Matches the exact content.
    Content(String),
    /// Matches when every one matches.
    And(Vec<MessageTemplate>),
    /// Matches when one matches.
    Or(Vec<MessageTemplate>),
    /// Matches when it does not.
    Not(Box<MessageTemplate>),
}

impl MessageTemplate {
    /// Does `m` match?
    pub fn matches(&self, m: &AclMessage) -> bool {
        let eq = |field: &Option<String>, want: &str| field.as_deref() == Some(want);
        match self {
            MessageTemplate::All => true,
            MessageTemplate::Performative(p) => m.performative == *p,
            MessageTemplate::ConversationId(c) => eq(&m.conversation_id, c),
            MessageTemplate::Protocol(p) => m
                .protocol
                .as_deref()
                .is_some_and(|x| x.eq_ignore_ascii_case(p)),
            MessageTemplate::Sender(s) => m.sender.as_ref().is_some_and(|a| a.name == *s),
            MessageTemplate::Receiver(r) => m.receivers.iter().any(|a| a.name == *r),
            MessageTemplate::Ontology(o) => eq(&m.ontology, o),
            MessageTemplate::Language(l) => eq(&m.language, l),
            MessageTemplate::ReplyWith(r) => eq(&m.reply_with, r),
            MessageTemplate::InReplyTo(r) => eq(&m.in_reply_to, r),
            MessageTemplate::Content(c) => eq(&m.content, c),
            MessageTemplate::And(ts) => ts.iter().all(|t| t.matches(m)),
            MessageTemplate::Or(ts) => ts.iter().any(|t| t.matches(m)),
            MessageTemplate::Not(t) => !t.matches(m),
        }
    }

    /// Both must match.
    pub fn and(self, other: MessageTemplate) -> MessageTemplate {
        match self {
            MessageTemplate::And(mut v) => {
                v.push(other);
                MessageTemplate::And(v)
            }
            s => MessageTemplate::And(vec![s, other]),
        }
    }

    /// Either may match.
    pub fn or(self, other: MessageTemplate) -> MessageTemplate {
        match self {
            MessageTemplate::Or(mut v) => {
                v.push(other);
                MessageTemplate::Or(v)
            }
            s => MessageTemplate::Or(vec![s, other]),
        }
    }

    /// Negation.
    #[allow(clippy::should_implement_trait)]
    pub fn not(self) -> MessageTemplate {
        MessageTemplate::Not(Box::new(self))
    }

    /// Matches the performative.
    pub fn performative(p: Performative) -> MessageTemplate {
        MessageTemplate::Performative(p)
    }

    /// Matches the conversation id.
    pub fn conversation(id: impl Into<String>) -> MessageTemplate {
        MessageTemplate::ConversationId(id.into())
    }

    /// Matches the protocol (case-insensitive).
    pub fn protocol(p: impl Into<String>) -> MessageTemplate {
        MessageTemplate::Protocol(p.into())
    }

    /// Matches the sender's name.
    pub fn sender(name: impl Into<String>) -> MessageTemplate {
        MessageTemplate::Sender(name.into())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn templates_compose() {
        let m = AclMessage::new(Performative::Propose)
            .with_sender("bob")
            .with_receiver("alice")
            .with_conversation_id("c7")
            .with_protocol("fipa-contract-net");
        let t = MessageTemplate::performative(Performative::Propose)
            .and(MessageTemplate::conversation("c7"))
            .and(MessageTemplate::protocol("FIPA-Contract-Net"));
        assert!(t.matches(&m));
        assert!(!t.clone().not().matches(&m));
        assert!(!MessageTemplate::sender("alice").matches(&m));
        assert!(MessageTemplate::sender("alice")
            .or(MessageTemplate::Receiver("alice".into()))
            .matches(&m));
        assert!(!MessageTemplate::InReplyTo("r".into()).matches(&m));
    }
}
