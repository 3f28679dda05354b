//! The agents of rade's delegation framework (thesis section 5.3).
//!
//! This crate owns the agents of a platform's agent layer and what they compute: AllocateTST
//! as a resumable search over a [`allocate::PlatformModel`] ([`allocate`]) with its chain
//! bound ([`chains`]), the interface
//! ([`interface`]), resource ([`resource`]), delegation ([`delegation`]) and execution
//! ([`execution`]) agents, the DisCSP node agent ([`discsp`]), the contents of the subtree
//! allocation protocol by which the search is distributed ([`subtree`]), and setting up a
//! team and counting its messages ([`team`]). It depends on `rade-acl`, `rade-runtime`, `rade-df`,
//! `rade-constraints` and `rade-tst`, never on `platforms` or `scenarios`.
//!
//! Hand-written, as rade's own contribution: AllocateTST with its auction strategies, sound
//! pruning and the three backtracking modes (the chain bound's assignment solver too: it
//! runs at every search node on buffers kept between calls), and the Delegation Protocol; the temporal core
//! it checks consistency with lives in `rade-constraints`. The self-referential job state of a
//! delegator (a search borrowing the model and TST it owns) uses the `self_cell` crate rather
//! than unsafe code.

pub mod allocate;
pub mod backjumping;
pub mod chains;
pub mod conditions;
pub mod contents;
pub mod delegation;
pub mod discsp;
pub mod execution;
pub mod interface;
pub mod lending;
pub mod resource;
pub mod subtree;
pub mod team;
