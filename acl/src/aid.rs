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
