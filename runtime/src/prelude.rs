//! Everything an agent writer needs, in one import: `use rade_runtime::prelude::*;`.
//!
//! The agent platform and agents ([`Platform`], [`Agent`], [`AgentContext`]), the protocol
//! callbacks and what they take and return ([`InitiatorHandler`], [`ResponderHandler`],
//! [`Reply`], [`Decision`], [`Performatives`], [`Timeouts`], [`ProtocolError`]), and the ACL
//! types ([`AclMessage`], [`AgentId`], [`Performative`], [`Protocol`], [`Expr`], and the
//! FIPA-SL helpers in [`content`]).
//!
//! ```
//! use rade_runtime::prelude::*;
//!
//! /// Answers every fipa-request with `inform`.
//! struct Worker;
//! struct Jobs;
//!
//! impl Agent for Worker {
//!     fn setup(&mut self, ctx: &mut AgentContext<Self>) {
//!         ctx.register_responder(Protocol::Request, Jobs);
//!     }
//! }
//!
//! impl ResponderHandler<Worker> for Jobs {
//!     fn prepare_response(&mut self, _: &mut Worker, _: &AclMessage, _: &mut AgentContext<Worker>) -> Reply {
//!         Reply::Inform("((done))".into())
//!     }
//! }
//!
//! actix::System::new().block_on(async {
//!     let platform = Platform::start(PlatformConfig::named("base"));
//!     platform.spawn("worker", Worker).expect("spawned");
//!     let ask = AclMessage::new(Performative::Request)
//!         .with_receiver("worker")
//!         .with_content("((action (agent-identifier :name worker@base) (work)))");
//!     let answer = platform.request(ask, std::time::Duration::from_secs(1)).await.expect("answered");
//!     assert_eq!(answer.performative, Performative::Inform);
//! });
//! ```

pub use crate::agent::{Agent, AgentContext, InitiatorHandler, Reply, ResponderHandler, TimerId};
pub use crate::handle::{AgentHandle, HandleError};
pub use crate::lifecycle::AgentState;
pub use crate::platform::{
    AgentPlatform, GatewayError, Names, Platform, PlatformConfig, ShutdownError,
};
pub use rade_acl::protocol::{Decision, Performatives, ProtocolError, Timeouts};
pub use rade_acl::{content, AclMessage, AgentId, Expr, Performative, Protocol};
