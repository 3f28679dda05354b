//! FIPA ACL for rade: the message model, its codecs, message templates, and the interaction
//! protocols as sans-IO state machines.
//!
//! This crate owns everything about *what* agents say to each other and nothing about how
//! it travels: it knows nothing of actix, tokio, threads or sockets. The runtime drives the
//! protocol machines by passing messages and the current time in and sending the messages
//! they return.
//!
//! * [`AclMessage`], [`Performative`] (all 22 acts of SC00037J), [`AgentId`];
//!   [`AclMessage::reply`] builds replies with the conversation fields right.
//! * [`codec`]: the FIPA string representation (SC00070) both ways, with located errors;
//!   JSON through serde ([`AclMessage::to_json`]).
//! * [`MessageTemplate`]: predicates for selecting messages.
//! * [`protocol`]: Request, Query, Request-When, Contract Net, Subscribe and Propose, both
//!   roles, the cancel meta-protocol, deadlines on every wait, and the conformance
//!   monitor ([`protocol::monitor::check_trace`]).
//! * [`content`]: reading and writing FIPA-SL style terms such as `(action ...)`, used by
//!   the AMS and DF.
//!
//! The string parser is hand-written rather than generated: it must report byte offsets
//! and expectations, count bytes in `#N"` strings, and never panic on any input (a fuzz
//! target in `fuzz/` and a property test hold it to that).

#![warn(missing_docs)]

pub mod aid;
pub mod codec;
pub mod content;
pub mod expr;
pub mod message;
pub mod performative;
pub mod protocol;
pub mod template;
pub mod time;

pub use aid::{AgentId, UserParam};
pub use codec::ParseError;
pub use expr::Expr;
pub use message::AclMessage;
pub use performative::Performative;
pub use protocol::{Protocol, ProtocolError};
pub use template::MessageTemplate;
pub use time::{AclDateTime, Timestamp};
