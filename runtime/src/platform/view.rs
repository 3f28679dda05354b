//! What an agent may do with its platform: [`AgentPlatform`], the handle
//! [`crate::AgentContext::platform`] gives out.
//!
//! It is the [`Platform`] without the calls that let code speak as someone else or read
//! everyone's mail: no `route` (which sends a message with whatever `:sender` it carries),
//! no sniffer or observers. An agent sends through its context, where the transport stamps
//! its own name, so receivers can trust `:sender`. Code that holds the [`Platform`] itself
//! (the program that started it, tests, benchmarks) is trusted and keeps every call.

use std::sync::Arc;

use rade_acl::protocol::Timeouts;
use rade_acl::AgentId;

use super::{AgentInfo, Platform, Stats};
use crate::agent::Agent;
use crate::lifecycle::{AgentState, AmsError};
use crate::liveness::Liveness;

/// Anything that names agents `local@platform`: a [`Platform`] or an [`AgentPlatform`].
pub trait Names {
    /// The agent platform's name.
    fn platform_name(&self) -> &str;
    /// `local@platform` for a local name; a name with `@` is returned as it is.
    fn full_name(&self, name: &str) -> String {
        if name.contains('@') {
            name.to_string()
        } else {
            format!("{name}@{}", self.platform_name())
        }
    }
}

impl Names for Platform {
    fn platform_name(&self) -> &str {
        self.name()
    }
}

/// An agent's handle on its platform (see the module doc): naming, deadlines, the life
/// cycle of agents, leases and counters, but no way to send as another agent.
///
/// An agent sends through its context, and the transport stamps its name:
///
/// ```
/// use rade_runtime::prelude::*;
/// struct Honest;
/// impl Agent for Honest {
///     fn setup(&mut self, ctx: &mut AgentContext<Self>) {
///         let to = ctx.platform().full_name("x");
///         let m = AclMessage::new(Performative::Inform).with_receiver(to);
///         ctx.send(m);
///     }
/// }
/// ```
///
/// and nothing it is given routes a message as it stands, with another agent's `:sender`:
///
/// ```compile_fail
/// use rade_runtime::prelude::*;
/// struct Forger;
/// impl Agent for Forger {
///     fn setup(&mut self, ctx: &mut AgentContext<Self>) {
///         let to = ctx.platform().full_name("x");
///         let m = AclMessage::new(Performative::Inform)
///             .with_sender("victim")
///             .with_receiver(to);
///         ctx.platform().route(m);
///     }
/// }
/// ```
#[derive(Clone)]
pub struct AgentPlatform(Platform);

impl std::fmt::Debug for AgentPlatform {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_tuple("AgentPlatform")
            .field(&self.0.name())
            .finish()
    }
}

impl Names for AgentPlatform {
    fn platform_name(&self) -> &str {
        self.0.name()
    }
}

impl Platform {
    /// The handle an agent of this platform gets ([`AgentPlatform`]).
    pub fn for_agents(&self) -> AgentPlatform {
        AgentPlatform(self.clone())
    }
}

impl AgentPlatform {
    /// The platform name.
    pub fn name(&self) -> &str {
        self.0.name()
    }
    /// `local@platform` for a local name; a name with `@` is returned as it is.
    pub fn full_name(&self, name: &str) -> String {
        self.0.full_name(name)
    }
    /// Whether two names denote the same agent of this platform.
    pub fn same_agent(&self, a: &str, b: &str) -> bool {
        self.0.same_agent(a, b)
    }
    /// The default protocol deadlines.
    pub fn timeouts(&self) -> Timeouts {
        self.0.timeouts()
    }
    /// The AMS's identifier.
    pub fn ams(&self) -> AgentId {
        self.0.ams()
    }
    /// A conversation id unique across processes.
    pub fn new_conversation_id(&self, who: &str) -> String {
        self.0.new_conversation_id(who)
    }
    /// Starts another agent ([`Platform::spawn`]); it speaks as itself.
    pub fn spawn<A: Agent>(&self, local_name: &str, agent: A) -> Result<AgentId, AmsError> {
        self.0.spawn(local_name, agent)
    }
    /// Starts another agent of `node` ([`Platform::spawn_on`]).
    pub fn spawn_on<A: Agent + Send>(
        &self,
        node: &str,
        local_name: &str,
        agent: A,
    ) -> Result<AgentId, AmsError> {
        self.0.spawn_on(node, local_name, agent)
    }
    /// Deletes an agent ([`Platform::kill`]).
    pub fn kill(&self, name: &str) -> Result<(), AmsError> {
        self.0.kill(name)
    }
    /// Suspends an agent ([`Platform::suspend`]).
    pub fn suspend(&self, name: &str) -> Result<(), AmsError> {
        self.0.suspend(name)
    }
    /// Resumes a suspended agent ([`Platform::resume`]).
    pub fn resume(&self, name: &str) -> Result<(), AmsError> {
        self.0.resume(name)
    }
    /// The state of an agent.
    pub fn state_of(&self, name: &str) -> Option<AgentState> {
        self.0.state_of(name)
    }
    /// Every registered agent.
    pub fn agents(&self) -> Vec<AgentInfo> {
        self.0.agents()
    }
    /// Transport counters.
    pub fn stats(&self) -> &Stats {
        self.0.stats()
    }
    /// The nodes' leases.
    pub fn liveness(&self) -> &Liveness {
        self.0.liveness()
    }
    /// The node of agent `name`, if it has one.
    pub fn node_of(&self, name: &str) -> Option<Arc<str>> {
        self.0.node_of(name)
    }
    /// How many messages an agent's mailbox holds (0: unbounded).
    pub fn mailbox_capacity(&self) -> usize {
        self.0.mailbox_capacity()
    }
}
