//! Agent identifiers (`agent-identifier` of SC00023K).

use std::fmt;

use serde::{Deserialize, Serialize};

use crate::expr::Expr;

/// A user-defined parameter (`:X-name value`), of a message or an agent identifier. `name`
/// is stored as written after the colon, including its `X-` prefix.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct UserParam {
    /// The parameter's name, `X-` prefix included.
    pub name: String,
    /// Its value.
    pub value: Expr,
}

/// A FIPA agent identifier: a globally unique name (`local@platform`), transport addresses
/// in order of preference, and name resolvers.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct AgentId {
    /// The parameter's name, `X-` prefix included.
    pub name: String,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    /// Transport addresses (URLs).
    pub addresses: Vec<String>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    /// Naming services that can resolve the name.
    pub resolvers: Vec<AgentId>,
    #[serde(
        default,
        skip_serializing_if = "Vec::is_empty",
        rename = "user-defined"
    )]
    /// `:X-` parameters.
    pub user_params: Vec<UserParam>,
}

impl AgentId {
    /// An identifier with just a name.
    pub fn new(name: impl Into<String>) -> AgentId {
        AgentId {
            name: name.into(),
            addresses: Vec::new(),
            resolvers: Vec::new(),
            user_params: Vec::new(),
        }
    }

    /// Adds a transport address.
    pub fn with_address(mut self, url: impl Into<String>) -> AgentId {
        self.addresses.push(url.into());
        self
    }

    /// The part of the name before `@` (the whole name if there is none).
    pub fn local_name(&self) -> &str {
        self.name.split('@').next().unwrap_or(&self.name)
    }

    /// Does `name` name this agent? A qualified name (`bidder3@cnet`) must be this one's; a
    /// local name (`bidder3`) matches this one's local part, as a user who spawned
    /// `bidder3` means it. `AgentId == "bidder3"` is this test. (Two `AgentId`s compare
    /// whole with `==`, addresses included; `Platform::same_agent` also knows which
    /// platform a local name is on.)
    pub fn is(&self, name: &str) -> bool {
        if name.contains('@') {
            self.name == name
        } else {
            self.local_name() == name
        }
    }
}

impl PartialEq<str> for AgentId {
    fn eq(&self, name: &str) -> bool {
        self.is(name)
    }
}

impl PartialEq<&str> for AgentId {
    fn eq(&self, name: &&str) -> bool {
        self.is(name)
    }
}

impl PartialEq<String> for AgentId {
    fn eq(&self, name: &String) -> bool {
        self.is(name)
    }
}

impl fmt::Display for AgentId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name)
    }
}

impl From<&str> for AgentId {
    fn from(name: &str) -> AgentId {
        AgentId::new(name)
    }
}

impl From<String> for AgentId {
    fn from(name: String) -> AgentId {
        AgentId::new(name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_agent_id_is_named_by_its_local_or_its_qualified_name() {
        let a = AgentId::new("bidder3@cnet").with_address("http://x:7778/acc");
        assert!(a == "bidder3");
        assert!(a == "bidder3@cnet");
        let owned = String::from("bidder3");
        assert!(a == owned);
        assert!(a != "bidder3@other");
        assert!(a != "bidder");
        assert!(a != "bidder30");
        let local = AgentId::new("solo");
        assert!(local == "solo" && local != "solo@p");
        // Whole identifiers still compare whole.
        assert_ne!(a, AgentId::new("bidder3@cnet"));
    }
}
