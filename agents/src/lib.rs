//! The agents of rade's delegation framework (thesis section 5.3).
//!
//! This crate owns agents that run on the agent platform and use the layers below. So far it
//! holds the DisCSP node agent ([`discsp`]): each platform's participation in a
//! distributed consistency check, exchanging real ACL messages. The interface, resource,
//! delegation and execution agents and AllocateTST (issue 4) will live here too. It depends
//! on `rade-acl`, `rade-runtime`, `rade-df`, `rade-constraints` and `rade-tst`, never on
//! `platforms` or `scenarios`.

pub mod allocate;
pub mod delegation;
pub mod discsp;
pub mod execution;
pub mod interface;
pub mod resource;
pub mod team;
