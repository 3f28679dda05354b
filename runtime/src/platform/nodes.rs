//! The nodes of a platform: the keeper thread that beats this process's nodes and finds the
//! lost ones ([`crate::liveness`]), what a loss does to the agents, and spawning a node's
//! agents, on the pool of arbiters when there is one ([`super::PlatformConfig::arbiters`]).

use std::sync::atomic::Ordering;
use std::sync::{Arc, Weak};
use std::time::Instant;

use actix::prelude::*;
use rade_acl::AgentId;

use super::{Entry, Inner, Platform};
use crate::agent::{Agent, AgentActor, Control, RestartPolicy};
use crate::lifecycle::{AgentState, AmsError};
use crate::liveness::{Liveness, Lost};

impl Platform {
    /// The keeper thread: beats this process's nodes and finds the lost ones (see
    /// [`crate::liveness`]). A thread of its own, so that a busy arbiter does not stop the
    /// beats; it ends with the platform.
    pub(super) fn start_keeper(&self) {
        let weak: Weak<Inner> = Arc::downgrade(&self.inner);
        let period = self.inner.liveness.config().beat;
        let r = std::thread::Builder::new()
            .name(format!("rade-keeper-{}", self.inner.name))
            .spawn(move || {
                let mut expected = Instant::now() + period;
                loop {
                    std::thread::sleep(expected.saturating_duration_since(Instant::now()));
                    let Some(inner) = weak.upgrade() else { return };
                    if inner.shut_down.load(Ordering::Relaxed) {
                        return;
                    }
                    let now = Instant::now();
                    let late = now.saturating_duration_since(expected);
                    let lost = inner.liveness.tick(now, late);
                    let p = Platform { inner };
                    for l in lost {
                        p.node_lost(l);
                    }
                    expected = now + period;
                }
            });
        if let Err(e) = r {
            tracing::error!("could not start the liveness keeper: {e}");
        }
    }

    /// Ends every open conversation with the agents of a lost node: each agent of this
    /// process gets told, and feeds its sessions the AMS's `failure`.
    fn node_lost(&self, lost: Lost) {
        self.inner.stats.nodes_lost.fetch_add(1, Ordering::Relaxed);
        tracing::warn!(node = %lost.node, "{}", lost.why);
        let node: Arc<str> = lost.node.into();
        let why: Arc<str> = lost.why.into();
        let controls: Vec<Recipient<Control>> = self
            .inner
            .directory
            .iter()
            .map(|e| e.control.clone())
            .collect();
        for c in controls {
            c.do_send(Control::NodeLost(node.clone(), why.clone()));
        }
    }

    /// The leases of the nodes this process knows.
    pub fn liveness(&self) -> &Liveness {
        &self.inner.liveness
    }

    /// The node whose agent `name` is (a local agent spawned with [`Platform::spawn_on`]).
    pub fn node_of(&self, name: &str) -> Option<Arc<str>> {
        let full = self.full_name(name);
        match self.inner.directory.get(&full) {
            Some(e) => e.node.clone(),
            None => self.remote_node_of(&full),
        }
    }

    /// [`Platform::spawn`] for an agent of `node` (a robotic platform or operator station
    /// this process hosts): the node's lease is kept by this process from now on, and when
    /// the node is lost ([`crate::liveness`]) every open conversation with its agents ends
    /// in the AMS's `failure` and later messages to them are refused.
    pub fn spawn_on<A: Agent + Send>(
        &self,
        node: &str,
        local_name: &str,
        agent: A,
    ) -> Result<AgentId, AmsError> {
        self.inner.liveness.host(node, Instant::now());
        if self.inner.handles.is_empty() {
            return self
                .spawn_inner(
                    local_name,
                    agent,
                    None,
                    RestartPolicy::Deregister,
                    Some(node.into()),
                )
                .map(|h| h.aid().clone());
        }
        // (The count is read before the entry is taken: a map's length under one of its
        // own entries would wait for itself.)
        let next = self.inner.node_arbiter.len() % self.inner.handles.len();
        let k = *self
            .inner
            .node_arbiter
            .entry(node.to_string())
            .or_insert(next);
        self.spawn_pooled(local_name, agent, node, &self.inner.handles[k])
    }

    /// Starts an agent of `node` on arbiter `on` of the pool.
    fn spawn_pooled<A: Agent + Send>(
        &self,
        local_name: &str,
        agent: A,
        node: &str,
        on: &ArbiterHandle,
    ) -> Result<AgentId, AmsError> {
        let (aid, slot) = self.reserve(local_name)?;
        let ending = crate::handle::Ending::new();
        // The mailbox is made here, with the platform's capacity, so that messages routed
        // before the actor runs on its arbiter see that capacity; the actor is built there.
        let (tx, rx) = actix::dev::channel::channel(self.inner.mailbox);
        let addr: Addr<AgentActor<A>> = Addr::new(tx);
        let (me, who, end) = (self.clone(), aid.clone(), ending.clone());
        let started = on.spawn_fn(move || {
            let mut ctx = actix::Context::with_receiver(rx);
            ctx.set_mailbox_capacity(me.inner.mailbox);
            let actor = AgentActor::new(who, me, agent, None, RestartPolicy::Deregister, end);
            actix::spawn(ctx.into_future(actor));
        });
        if !started {
            return Err(AmsError::ShutDown);
        }
        slot.insert(Entry {
            aid: aid.clone(),
            state: AgentState::Initiated,
            mailbox: addr.clone().recipient(),
            control: addr.recipient(),
            ending,
            node: Some(node.into()),
        });
        Ok(aid)
    }

    /// Stops the pool's arbiters (after every agent ended: [`Platform::shutdown_and_wait`]).
    pub(crate) fn stop_pool(&self) {
        if let Ok(mut pool) = self.inner.pool.lock() {
            for a in pool.drain(..) {
                a.stop();
            }
        }
    }
}
