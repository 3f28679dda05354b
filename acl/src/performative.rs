//! The 22 FIPA communicative acts (SC00037J) as a closed enum.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// A FIPA communicative act. Variants are in the order of SC00037J (alphabetical), which is
/// also JADE's integer order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Performative {
    /// Accepting a proposal made earlier (Contract Net, fipa-propose).
    AcceptProposal,
    /// Agreeing to perform a requested action.
    Agree,
    /// Cancelling an earlier request (the cancel meta-protocol).
    Cancel,
    /// A call for proposals.
    Cfp,
    /// Telling a receiver that doubts it that a proposition is true.
    Confirm,
    /// Telling a receiver that believes it that a proposition is false.
    Disconfirm,
    /// An attempted action failed.
    Failure,
    /// A proposition is true (a result, a notification).
    Inform,
    /// Macro act: inform whether a proposition holds.
    InformIf,
    /// Macro act: inform of the object an expression refers to.
    InformRef,
    /// The message was not understood.
    NotUnderstood,
    /// Pass the embedded message on to the agents a description denotes, and on.
    Propagate,
    /// A proposal.
    Propose,
    /// Forward the embedded message to the agents a description denotes.
    Proxy,
    /// Asking whether a proposition holds.
    QueryIf,
    /// Asking for the object an expression refers to.
    QueryRef,
    /// Refusing to perform a requested action.
    Refuse,
    /// Rejecting a proposal.
    RejectProposal,
    /// Asking the receiver to perform an action.
    Request,
    /// Asking for an action once a proposition becomes true.
    RequestWhen,
    /// Asking for an action each time a proposition becomes true.
    RequestWhenever,
    /// Asking to be told whenever the object an expression refers to changes.
    Subscribe,
}

impl Performative {
    /// Every communicative act, in spec order.
    pub const ALL: [Performative; 22] = [
        Performative::AcceptProposal,
        Performative::Agree,
        Performative::Cancel,
        Performative::Cfp,
        Performative::Confirm,
        Performative::Disconfirm,
        Performative::Failure,
        Performative::Inform,
        Performative::InformIf,
        Performative::InformRef,
        Performative::NotUnderstood,
        Performative::Propagate,
        Performative::Propose,
        Performative::Proxy,
        Performative::QueryIf,
        Performative::QueryRef,
        Performative::Refuse,
        Performative::RejectProposal,
        Performative::Request,
        Performative::RequestWhen,
        Performative::RequestWhenever,
        Performative::Subscribe,
    ];

    /// The spec name, lower case (`accept-proposal`, `cfp`, ...).
    pub fn as_str(self) -> &'static str {
        match self {
            Performative::AcceptProposal => "accept-proposal",
            Performative::Agree => "agree",
            Performative::Cancel => "cancel",
            Performative::Cfp => "cfp",
            Performative::Confirm => "confirm",
            Performative::Disconfirm => "disconfirm",
            Performative::Failure => "failure",
            Performative::Inform => "inform",
            Performative::InformIf => "inform-if",
            Performative::InformRef => "inform-ref",
            Performative::NotUnderstood => "not-understood",
            Performative::Propagate => "propagate",
            Performative::Propose => "propose",
            Performative::Proxy => "proxy",
            Performative::QueryIf => "query-if",
            Performative::QueryRef => "query-ref",
            Performative::Refuse => "refuse",
            Performative::RejectProposal => "reject-proposal",
            Performative::Request => "request",
            Performative::RequestWhen => "request-when",
            Performative::RequestWhenever => "request-whenever",
            Performative::Subscribe => "subscribe",
        }
    }

    /// Looks a name up case-insensitively, as JADE's lexer does (`INFORM`, `Inform`).
    pub fn from_name(name: &str) -> Option<Performative> {
        Performative::ALL
            .iter()
            .copied()
            .find(|p| p.as_str().eq_ignore_ascii_case(name))
    }
}

impl fmt::Display for Performative {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The error of parsing a performative name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown performative `{0}`")]
pub struct UnknownPerformative(pub String);

impl FromStr for Performative {
    type Err = UnknownPerformative;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Performative::from_name(s).ok_or_else(|| UnknownPerformative(s.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_are_case_insensitive() {
        for p in Performative::ALL {
            assert_eq!(Performative::from_name(p.as_str()), Some(p));
            assert_eq!(Performative::from_name(&p.as_str().to_uppercase()), Some(p));
        }
        assert_eq!(Performative::from_name("inform-all"), None);
    }
}
