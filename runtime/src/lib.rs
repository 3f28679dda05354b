//! The rade agent platform on actix: agents, the AMS, the message transport, the protocol
//! drivers and the sniffer.
//!
//! This crate owns *running* agents. It knows the FIPA machinery of `rade-acl` (messages,
//! protocol state machines) and drives it: every agent is an actix actor; routing hands a
//! message straight from sender to receiver mailbox; protocol deadlines become actor
//! timers. It knows nothing of the Directory Facilitator or of any concrete agent beyond
//! the AMS.
//!
//! ```no_run
//! use rade_runtime::{Agent, AgentContext, Platform, PlatformConfig};
//! use rade_acl::{AclMessage, Performative};
//!
//! struct Echo;
//! impl Agent for Echo {
//!     fn handle_message(&mut self, msg: AclMessage, ctx: &mut AgentContext<Self>) {
//!         let mut r = msg.reply(Performative::Inform);
//!         r.content = msg.content.clone();
//!         ctx.send(r);
//!     }
//! }
//!
//! #[actix::main]
//! async fn main() {
//!     let platform = Platform::start(PlatformConfig::named("demo"));
//!     platform.spawn("echo", Echo).expect("spawned");
//! }
//! ```
//!
//! See [`agent`] for the life cycle and the protocol callbacks, [`Platform`] for the
//! transport and the AMS, [`ams`] for life-cycle states.
//!
//! # One program per protocol
//!
//! These are the programs in `scenarios/examples/`, shown whole; each runs as one of this
//! crate's doc tests (and as itself in `scenarios/tests/examples.rs`), ends by itself and
//! prints what happened. The Subscribe example, which needs the DF, is in `rade_df`'s
//! documentation.
//!
//! **FIPA Request** (`cargo run -p rade --example request`): a worker agrees, then informs;
//! the client finishes with the result, which `main` awaits through its handle.
//!
#![doc = concat!("```\n", include_str!("../../scenarios/examples/request.rs"), "```")]
//!
//! **FIPA Query** (`cargo run -p rade --example query`):
//!
#![doc = concat!("```\n", include_str!("../../scenarios/examples/query.rs"), "```")]
//!
//! **FIPA Contract Net with ten responders** (`cargo run -p rade --example contract_net_ten`):
//!
#![doc = concat!("```\n", include_str!("../../scenarios/examples/contract_net_ten.rs"), "```")]
#![warn(missing_docs)]

pub mod agent;
pub mod ams;
pub mod handle;
pub mod lifecycle;
pub mod liveness;
pub mod platform;
pub mod prelude;

/// The FIPA ACL layer, re-exported so that agent code needs one dependency.
pub use rade_acl as acl;

pub use agent::{
    Agent, AgentContext, Deliver, InitiatorHandler, Reply, ResponderHandler, RestartPolicy, TimerId,
};
pub use handle::{AgentHandle, HandleError};
pub use lifecycle::{AgentState, AmsError, Transition};
pub use liveness::{Liveness, LivenessConfig};
pub use platform::{
    AgentInfo, AgentPlatform, GatewayError, InboundError, Names, Platform, PlatformConfig,
    ShutdownError, Stats, TraceEntry, Transport,
};
