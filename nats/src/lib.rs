//! The NATS transport of the rade agent platform: a process's agents talk to agents of
//! other processes through a NATS server (Debian's `nats-server`, the `async-nats` client),
//! with nothing changed in the agents.
//!
//! [`NatsLink::join`] attaches a [`rade_runtime::Transport`] to a platform: every copy for
//! an agent the process does not host is published on that agent's subject
//! ([`subjects`]), and the process subscribes to its own. The pieces, and why:
//!
//! - **Acknowledged, retried, de-duplicated** (not JetStream): every message is published
//!   with a reply subject; the receiving process acknowledges it once it is in the
//!   receiver's mailbox (or says why not). An unacknowledged message is published again
//!   every `ack_timeout` until it is acknowledged, its receiver's process is found lost, or
//!   `give_up` passes; then its sender gets the AMS's `failure`. Each message carries an id
//!   (`Rade-Id`: the sending platform's uuid and a counter) and the receiver drops
//!   repeats, so a retry never delivers twice. Every ACL message is treated so (cfp,
//!   propose, accept/reject, inform, failure, request alike): the cost is one small ack,
//!   and the agents' protocols need not know which messages matter. JetStream would add
//!   storage and a stream per agent for what the sender's retry gives already: the agents
//!   themselves hold the state a message belongs to, so a message outliving both
//!   processes is of no use.
//! - **No responders, slow consumers**: a message published before the receiver's
//!   subscription exists gets the server's "no responders" status and is retried like an
//!   unacknowledged one. At most `window` messages (1024) are unacknowledged at once, the
//!   next waiting their turn in routing order, so a burst (a DisCSP check's thousands of
//!   messages) cannot overflow a receiver's subscription; should one overflow anyway (a
//!   slow consumer), the dropped messages are retried, each retry waiting twice as long as
//!   the one before (up to 8 `ack_timeout`s), and the event is counted.
//! - **Heartbeats**: every `beat` the process publishes its key, and the platform's
//!   [`rade_runtime::Liveness`] keeps a lease on every process it hears. A process found
//!   lost is fenced: told so on its fence subject, it stops its agents, so that a process
//!   that was only paused does not carry out work that was repaired around. While this
//!   process's own connection is down, nobody is found lost for not being heard.
//! - **Who speaks as whom**: each process connects with its own user, whose subject
//!   permissions let it publish messages only on subjects ending in its own key; the
//!   receiver refuses (and counts) a message whose `:sender` is not an agent of that key
//!   ([`subjects::owner`]). Acknowledgements too end in the acknowledging process's key
//!   ([`subjects::ack`]), and a sender takes one only from the process it published to,
//!   so nobody can make a message look delivered; a process hears only its own inbox,
//!   its own acks, everybody's beats and its own fence notice, and only the main process
//!   may publish a fence notice ([`subjects::Subjects::permissions`]).
//!
//! The I/O runs on a tokio runtime of its own, on its own thread, so that a busy arbiter
//! neither delays the beats nor the acknowledgements.

pub mod server;
pub mod subjects;

mod link;

pub use link::{Counters, NatsError, NatsLink, NatsOptions};

/// The key of the main process: the one with the DF and the operator station, which
/// hosts every agent no platform process does.
pub const MAIN: &str = "main";
