//! rade's ontology: every ACL content the agents of the delegation framework exchange, as
//! plain types and functions that write and read it, with the protocol constants (ontology
//! names, deadlines) beside the messages they govern. The agents know each other only
//! through what is here: an agent builds its requests and reads its answers with these
//! functions, and never imports another agent.
//!
//! | module | ontology | what it carries |
//! |---|---|---|
//! | [`allocation`] | `rade-delegation` | the `allocate` request and its result ([`AllocateRequest`], [`AllocationResult`], [`MissionReport`]), the Delegation Protocol's proposals |
//! | [`subtree`] | `rade-allocation` | the subtree allocation protocol (`allocate-subtree`, `activate`, `release`) |
//! | [`backjumping`] | `rade-allocation` | section 5.4.9's backjumping protocol (`activate-failure-point`, `search-downwards`, `backjump-point`) |
//! | [`resource`] | `rade-delegation` | the resource agent's acts (`bid`, `book`, `constraints`, `publish-state`, `cancel-mission`, `unbook`) and their answers |
//! | [`execution`] | `rade-execution` | `execute-tst`, `start-node`, `node-done`/`node-failed`, `abort-mission`, `(tasks)`; [`execution::WAIT_STEP`] |
//! | [`discsp`] | `rade-discsp` | the DisCSP node agents' messages (JSON) and the check's verdict |
//! | [`conditions`] | (the TST's) | the answers to loop and select conditions (`query-if`) |
//! | [`lending`] | `rade-lending` | `lend` between operator stations |
//! | [`records`] | | the SL form of an allocation's entries, repairs and expansions |
//! | [`names`] | | how a platform's agents are named (`{platform}-{role}`) |
//!
//! The plain records these contents carry ([`rade_allocate::Entry`],
//! [`rade_allocate::Executed`], [`rade_allocate::repair::Repair`],
//! [`rade_allocate::expand::Expansion`]) are defined beside the algorithms that compute
//! them, in `rade-allocate`; this crate gives them their SL form. Readers return
//! `Err(why)` on malformed content, never panic: every content here may come from a peer.
//!
//! Depends on `rade-acl`, `rade-constraints`, `rade-tst` and `rade-allocate`; no actix, no
//! runtime, no agent (checked by the tidy test).

pub mod allocation;
pub mod backjumping;
pub mod conditions;
pub mod discsp;
pub mod execution;
pub mod lending;
pub mod names;
pub mod records;
pub mod resource;
pub mod subtree;

pub use allocation::{AllocateRequest, AllocationResult, DisCspMode, MissionReport};
pub use rade_allocate::{Entry, Executed};
