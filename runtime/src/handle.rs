//! Agents seen from outside: [`AgentHandle`], what [`crate::Platform::spawn_with_handle`]
//! returns. Await the agent's end and the value it finished with
//! ([`AgentContext::finish`]), or run a closure on it between its callbacks (JADE's
//! object-to-agent channel, in Rust's idiom: the closure's result comes back).
//! [`crate::Platform::shutdown_and_wait`] awaits every agent's end.

use std::any::Any;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use actix::Addr;
use rade_acl::AgentId;

use crate::agent::{Agent, AgentActor, AgentContext, Call};

/// The end of one agent: the value it finished with, and a signal once it has ended (after
/// its takedown).
#[derive(Debug)]
pub(crate) struct Ending {
    value: Mutex<Option<Box<dyn Any + Send>>>,
    done: tokio::sync::watch::Sender<bool>,
}

impl Ending {
    pub(crate) fn new() -> Arc<Ending> {
        Arc::new(Ending {
            value: Mutex::new(None),
            done: tokio::sync::watch::Sender::new(false),
        })
    }

    pub(crate) fn set_value(&self, v: Box<dyn Any + Send>) {
        if let Ok(mut slot) = self.value.lock() {
            *slot = Some(v);
        }
    }

    pub(crate) fn end(&self) {
        self.done.send_replace(true);
    }

    pub(crate) fn is_done(&self) -> bool {
        *self.done.borrow()
    }

    /// Waits until the agent has ended, for at most `deadline`; false if it has not.
    /// Has the agent ended?
    pub(crate) fn ended(&self) -> bool {
        *self.done.borrow()
    }

    pub(crate) async fn wait(&self, deadline: Duration) -> bool {
        let mut rx = self.done.subscribe();
        let ended = actix::clock::timeout(deadline, rx.wait_for(|d| *d))
            .await
            .is_ok_and(|r| r.is_ok());
        ended
    }

    fn take_value(&self) -> Option<Box<dyn Any + Send>> {
        self.value.lock().ok().and_then(|mut v| v.take())
    }
}

/// Why [`AgentHandle::join`] or [`AgentHandle::call`] gave no value.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum HandleError {
    /// The deadline passed first.
    #[error("agent {agent} did not end within {deadline:?}")]
    Timeout {
        /// The agent's name.
        agent: String,
        /// The deadline waited.
        deadline: Duration,
    },
    /// The agent finished with a value of another type.
    #[error("agent {agent} finished with a value of another type than the one asked for")]
    WrongType {
        /// The agent's name.
        agent: String,
    },
    /// The agent has ended, or panicked in the call.
    #[error("agent {agent} has ended (or panicked in the call): the call did not run")]
    Ended {
        /// The agent's name.
        agent: String,
    },
}

/// A running agent, seen from outside it.
pub struct AgentHandle<A: Agent> {
    aid: AgentId,
    addr: Addr<AgentActor<A>>,
    ending: Arc<Ending>,
}

impl<A: Agent> std::fmt::Debug for AgentHandle<A> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AgentHandle")
            .field("aid", &self.aid)
            .field("ended", &self.ending.is_done())
            .finish()
    }
}

impl<A: Agent> Clone for AgentHandle<A> {
    fn clone(&self) -> Self {
        AgentHandle {
            aid: self.aid.clone(),
            addr: self.addr.clone(),
            ending: self.ending.clone(),
        }
    }
}

impl<A: Agent> AgentHandle<A> {
    pub(crate) fn new(aid: AgentId, addr: Addr<AgentActor<A>>, ending: Arc<Ending>) -> Self {
        AgentHandle { aid, addr, ending }
    }

    /// The agent's identifier.
    pub fn aid(&self) -> &AgentId {
        &self.aid
    }

    /// Has the agent ended (stopped, finished, been deleted, or been deregistered after a
    /// panic), its takedown run?
    pub fn is_finished(&self) -> bool {
        self.ending.is_done()
    }

    /// Waits, for at most `deadline`, until the agent has ended, and returns the value it
    /// finished with ([`AgentContext::finish`]): `Ok(None)` if it ended without one
    /// (stopped, deleted). The value is handed out once; a second join gets `None`.
    pub async fn join<T: Any>(&self, deadline: Duration) -> Result<Option<T>, HandleError> {
        if !self.ending.wait(deadline).await {
            return Err(HandleError::Timeout {
                agent: self.aid.name.clone(),
                deadline,
            });
        }
        match self.ending.take_value() {
            None => Ok(None),
            Some(v) => v
                .downcast::<T>()
                .map(|b| Some(*b))
                .map_err(|_| HandleError::WrongType {
                    agent: self.aid.name.clone(),
                }),
        }
    }

    /// Runs `f` on the agent, between two of its callbacks (it may send, initiate, set
    /// timers or stop through the context), and returns what `f` returns; waits at most
    /// `deadline`. A panic in `f` is contained like any handler's.
    pub async fn call<R: Send + 'static>(
        &self,
        deadline: Duration,
        f: impl FnOnce(&mut A, &mut AgentContext<'_, A>) -> R + Send + 'static,
    ) -> Result<R, HandleError> {
        let (tx, rx) = tokio::sync::oneshot::channel();
        let call = Call(Box::new(
            move |agent: &mut A, ctx: &mut AgentContext<'_, A>| {
                let _ = tx.send(f(agent, ctx));
            },
        ));
        let ended = || HandleError::Ended {
            agent: self.aid.name.clone(),
        };
        if self.addr.try_send(call).is_err() {
            return Err(ended());
        }
        match actix::clock::timeout(deadline, rx).await {
            Ok(Ok(r)) => Ok(r),
            Ok(Err(_)) => Err(ended()),
            Err(_) => Err(HandleError::Timeout {
                agent: self.aid.name.clone(),
                deadline,
            }),
        }
    }
}
