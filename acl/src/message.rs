//! The ACL message (SC00061G) and its builders.

use serde::{Deserialize, Serialize};

use crate::aid::{AgentId, UserParam};
use crate::expr::Expr;
use crate::performative::Performative;
use crate::time::AclDateTime;

/// A FIPA ACL message with every SC00061 parameter. Only the performative is mandatory.
///
/// Expression-valued parameters (language, encoding, ontology, conversation-id, reply-with,
/// in-reply-to) are kept as text: a word, string or number is kept as written, a nested
/// expression as its canonical text. The JSON form uses the FIPA parameter names.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub struct AclMessage {
    /// The communicative act.
    pub performative: Performative,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// Who sends it (on a rade platform, stamped by the transport).
    pub sender: Option<AgentId>,
    #[serde(default, skip_serializing_if = "Vec::is_empty", rename = "receiver")]
    /// Who receives it.
    pub receivers: Vec<AgentId>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    /// Where replies go instead of the sender.
    pub reply_to: Vec<AgentId>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// The content, in `language`.
    pub content: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// The content language (`fipa-sl0`, ...).
    pub language: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// The content encoding.
    pub encoding: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// The ontology the content uses.
    pub ontology: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// The interaction protocol.
    pub protocol: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// The conversation it belongs to.
    pub conversation_id: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// What a reply must name in `in-reply-to`.
    pub reply_with: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// The `reply-with` of the message it answers.
    pub in_reply_to: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// The deadline for a reply.
    pub reply_by: Option<AclDateTime>,
    #[serde(
        default,
        skip_serializing_if = "Vec::is_empty",
        rename = "user-defined"
    )]
    /// `:X-` parameters.
    pub user_params: Vec<UserParam>,
}

impl AclMessage {
    /// An empty message with this performative.
    pub fn new(performative: Performative) -> AclMessage {
        AclMessage {
            performative,
            sender: None,
            receivers: Vec::new(),
            reply_to: Vec::new(),
            content: None,
            language: None,
            encoding: None,
            ontology: None,
            protocol: None,
            conversation_id: None,
            reply_with: None,
            in_reply_to: None,
            reply_by: None,
            user_params: Vec::new(),
        }
    }

    /// Sets the sender.
    pub fn with_sender(mut self, sender: impl Into<AgentId>) -> Self {
        self.sender = Some(sender.into());
        self
    }

    /// Adds a receiver.
    pub fn with_receiver(mut self, receiver: impl Into<AgentId>) -> Self {
        self.receivers.push(receiver.into());
        self
    }

    /// Adds a reply-to agent.
    pub fn with_reply_to(mut self, agent: impl Into<AgentId>) -> Self {
        self.reply_to.push(agent.into());
        self
    }

    /// Sets the content.
    pub fn with_content(mut self, content: impl Into<String>) -> Self {
        self.content = Some(content.into());
        self
    }

    /// Sets the content language.
    pub fn with_language(mut self, language: impl Into<String>) -> Self {
        self.language = Some(language.into());
        self
    }

    /// Sets the content encoding.
    pub fn with_encoding(mut self, encoding: impl Into<String>) -> Self {
        self.encoding = Some(encoding.into());
        self
    }

    /// Sets the ontology.
    pub fn with_ontology(mut self, ontology: impl Into<String>) -> Self {
        self.ontology = Some(ontology.into());
        self
    }

    /// Sets the interaction protocol name (`fipa-request`, ...).
    pub fn with_protocol(mut self, protocol: impl Into<String>) -> Self {
        self.protocol = Some(protocol.into());
        self
    }

    /// Sets the conversation id.
    pub fn with_conversation_id(mut self, id: impl Into<String>) -> Self {
        self.conversation_id = Some(id.into());
        self
    }

    /// Sets reply-with.
    pub fn with_reply_with(mut self, id: impl Into<String>) -> Self {
        self.reply_with = Some(id.into());
        self
    }

    /// Sets in-reply-to.
    pub fn with_in_reply_to(mut self, id: impl Into<String>) -> Self {
        self.in_reply_to = Some(id.into());
        self
    }

    /// Sets reply-by.
    pub fn with_reply_by(mut self, at: AclDateTime) -> Self {
        self.reply_by = Some(at);
        self
    }

    /// Adds a user-defined parameter; `X-` is prefixed to the name if it lacks it.
    pub fn with_user_param(mut self, name: &str, value: Expr) -> Self {
        let name = if name.len() >= 2 && name[..2].eq_ignore_ascii_case("x-") {
            name.to_string()
        } else {
            format!("X-{name}")
        };
        self.user_params.push(UserParam { name, value });
        self
    }

    /// The value of user-defined parameter `name` (with or without `X-`, case-insensitive).
    pub fn user_param(&self, name: &str) -> Option<&Expr> {
        let bare = |n: &str| -> String {
            if n.len() >= 2 && n[..2].eq_ignore_ascii_case("x-") {
                n[2..].to_ascii_lowercase()
            } else {
                n.to_ascii_lowercase()
            }
        };
        let want = bare(name);
        self.user_params
            .iter()
            .find(|p| bare(&p.name) == want)
            .map(|p| &p.value)
    }

    /// The sender's name, or `""` for an anonymous message. On a rade agent platform it is
    /// the qualified name (`bidder3@cnet` for an agent spawned as `bidder3`): compare the
    /// sender with `msg.sender.as_ref().is_some_and(|s| *s == "bidder3")` ([`AgentId::is`]),
    /// `AgentContext::is_from` or `Platform::same_agent`, which take either form.
    pub fn sender_name(&self) -> &str {
        self.sender.as_ref().map(|a| a.name.as_str()).unwrap_or("")
    }

    /// Starts a reply with the performative the caller chooses. The reply goes to the
    /// reply-to agents, or to the sender if there are none; it keeps conversation-id,
    /// protocol, language, encoding and ontology, and its in-reply-to is this message's
    /// reply-with. Sender and content are left for the caller (the runtime fills the sender).
    pub fn reply(&self, performative: Performative) -> AclMessage {
        let receivers = if !self.reply_to.is_empty() {
            self.reply_to.clone()
        } else {
            self.sender.iter().cloned().collect()
        };
        AclMessage {
            performative,
            sender: None,
            receivers,
            reply_to: Vec::new(),
            content: None,
            language: self.language.clone(),
            encoding: self.encoding.clone(),
            ontology: self.ontology.clone(),
            protocol: self.protocol.clone(),
            conversation_id: self.conversation_id.clone(),
            reply_with: None,
            in_reply_to: self.reply_with.clone(),
            reply_by: None,
            user_params: Vec::new(),
        }
    }

    /// The JSON form (one line).
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}"))
    }

    /// Reads the JSON form.
    pub fn from_json(text: &str) -> Result<AclMessage, serde_json::Error> {
        serde_json::from_str(text)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reply_keeps_the_conversation_and_answers_reply_with() {
        let req = AclMessage::new(Performative::Request)
            .with_sender("alice")
            .with_receiver("bob")
            .with_protocol("fipa-request")
            .with_conversation_id("c1")
            .with_reply_with("r1")
            .with_language("fipa-sl0")
            .with_ontology("o")
            .with_content("(do it)");
        let rep = req.reply(Performative::Agree);
        assert_eq!(rep.performative, Performative::Agree);
        assert_eq!(rep.receivers, vec![AgentId::new("alice")]);
        assert_eq!(rep.conversation_id.as_deref(), Some("c1"));
        assert_eq!(rep.in_reply_to.as_deref(), Some("r1"));
        assert_eq!(rep.protocol.as_deref(), Some("fipa-request"));
        assert_eq!(rep.language.as_deref(), Some("fipa-sl0"));
        assert_eq!(rep.ontology.as_deref(), Some("o"));
        assert_eq!(rep.content, None);
        assert_eq!(rep.sender, None);
    }

    #[test]
    fn reply_goes_to_reply_to_when_given() {
        let req = AclMessage::new(Performative::QueryIf)
            .with_sender("alice")
            .with_reply_to("carol");
        assert_eq!(
            req.reply(Performative::Inform).receivers,
            vec![AgentId::new("carol")]
        );
    }

    #[test]
    fn user_params_are_found_with_or_without_prefix() {
        let m = AclMessage::new(Performative::Inform).with_user_param("trace", Expr::word("a"));
        assert_eq!(m.user_params[0].name, "X-trace");
        assert_eq!(m.user_param("X-TRACE"), Some(&Expr::word("a")));
        assert_eq!(m.user_param("trace"), Some(&Expr::word("a")));
    }

    #[test]
    fn json_uses_fipa_names() {
        let m = AclMessage::new(Performative::NotUnderstood)
            .with_conversation_id("c")
            .with_receiver("b");
        let j = m.to_json();
        assert!(j.contains("\"performative\":\"not-understood\""), "{j}");
        assert!(j.contains("\"conversation-id\":\"c\""), "{j}");
        assert_eq!(AclMessage::from_json(&j).expect("parses"), m);
    }
}
