//! Agents of other processes: the [`Transport`] a platform hands the messages for agents it
//! does not host, and the calls a transport makes back into it.
//!
//! The in-process transport is the directory itself ([`Platform::route`] puts a copy
//! straight into the receiver's mailbox). A platform with a transport attached
//! ([`Platform::attach`]) gives it every copy whose receiver is not in its directory; the
//! transport carries it to the process that hosts the receiver, which hands it in with
//! [`Platform::deliver_inbound`]. Agents see no difference: names stay `local@platform`,
//! and a copy that cannot be carried comes back to its sender as the AMS's `failure`, as
//! an undeliverable local one does ([`Platform::returned`]).

use std::borrow::Cow;
use std::sync::atomic::Ordering;
use std::sync::Arc;

use actix::prelude::*;
use rade_acl::{AclMessage, AgentId};

use super::Platform;
use crate::agent::Deliver;

/// Carries messages to agents of other processes (`rade-nats` is one).
pub trait Transport: Send + Sync + 'static {
    /// Takes one copy of `msg` for `receiver`, an agent this process does not host. `Err`
    /// (why) if it knows no process that hosts it; a later failure to deliver comes back
    /// through [`Platform::returned`].
    fn carry(&self, receiver: &AgentId, msg: AclMessage) -> Result<(), String>;
    /// The node (process) that hosts agent `name`, if the transport knows it: its lease is
    /// the one [`crate::liveness`] watches for conversations with that agent.
    fn node_of(&self, name: &str) -> Option<Arc<str>>;
}

/// Why [`Platform::deliver_inbound`] did not deliver a message.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum InboundError {
    /// It has no single receiver.
    #[error("a carried message must have exactly one receiver, it has {0}")]
    Receivers(usize),
    /// The receiver is not hosted here.
    #[error("agent not found: {0}")]
    NotFound(String),
    /// The receiver's mailbox is full.
    #[error("mailbox-full: {0}")]
    Full(String),
    /// The receiver stopped.
    #[error("agent unreachable: it has stopped: {0}")]
    Stopped(String),
    /// It claims to come from this process's AMS.
    #[error("a carried message may not claim to come from the AMS")]
    FromAms,
}

impl Platform {
    /// Attaches the transport that carries messages to other processes' agents. Once per
    /// platform: a second transport is refused (and returned).
    pub fn attach(&self, t: Arc<dyn Transport>) -> Result<(), Arc<dyn Transport>> {
        self.inner.transport.set(t)
    }

    /// Whether a transport is attached.
    pub fn has_transport(&self) -> bool {
        self.inner.transport.get().is_some()
    }

    /// Hands a copy to the transport (a receiver not in the directory). `None`: no
    /// transport is attached.
    pub(super) fn carry(
        &self,
        to: &AgentId,
        msg: &AclMessage,
    ) -> Option<Result<(), Cow<'static, str>>> {
        let t = self.inner.transport.get()?;
        if let Some(n) = t.node_of(&to.name) {
            if self.inner.liveness.is_lost(&n) {
                return Some(Err(Cow::Borrowed(
                    "agent unreachable: its node was found lost (no heartbeat within its lease)",
                )));
            }
        }
        let mut copy = msg.clone();
        copy.receivers = vec![to.clone()];
        Some(match t.carry(to, copy) {
            Ok(()) => {
                self.inner.stats.carried.fetch_add(1, Ordering::Relaxed);
                Ok(())
            }
            Err(why) => Err(Cow::Owned(why)),
        })
    }

    /// The node of a remote agent, from the transport.
    pub(super) fn remote_node_of(&self, name: &str) -> Option<Arc<str>> {
        self.inner.transport.get()?.node_of(name)
    }

    /// A message a transport brought from another process, for the one agent it names here.
    /// It is seen by the observers and the sniffer of this process as well, and delivered
    /// as a local copy is; it is never passed on to another process.
    pub fn deliver_inbound(&self, mut msg: AclMessage) -> Result<(), InboundError> {
        let inner = &*self.inner;
        if msg.receivers.len() != 1 {
            return Err(InboundError::Receivers(msg.receivers.len()));
        }
        if msg.sender.as_ref().is_some_and(|s| s.local_name() == "ams") {
            return Err(InboundError::FromAms);
        }
        self.qualify(&mut msg);
        self.witness(&msg, true);
        let name = msg.receivers[0].name.clone();
        let mailbox = match inner.directory.get(&name) {
            Some(e) => e.mailbox.clone(),
            None => return Err(InboundError::NotFound(name)),
        };
        match mailbox.try_send(Deliver(msg)) {
            Ok(()) => {
                inner.stats.delivered.fetch_add(1, Ordering::SeqCst);
                inner.stats.inbound.fetch_add(1, Ordering::Relaxed);
                Ok(())
            }
            Err(SendError::Full(_)) => {
                inner.stats.full.fetch_add(1, Ordering::Relaxed);
                Err(InboundError::Full(name))
            }
            Err(SendError::Closed(_)) => Err(InboundError::Stopped(name)),
        }
    }

    /// The transport could not deliver `msg` to `to`: its sender, an agent of this process,
    /// gets the AMS's `failure` saying why (as for an undeliverable local copy).
    pub fn returned(&self, msg: &AclMessage, to: &str, why: &str) {
        self.bounce(msg, to, why);
    }
}
