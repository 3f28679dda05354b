//! rade's ontology: every ACL content the agents of the delegation framework exchange, as
//! plain types and functions that write and read it, with the protocol constants (ontology
//! names, deadlines) beside the messages they govern. The agents know each other only
//! through what is here: an agent builds its requests and reads its answers with these
//! functions, and never imports another agent.
//!
//! | module | ontology | what it carries |
//! |---|---|---|
//! | [`allocation`] | `rade-delegation` | the `allocate` request and its result ([`AllocateRequest`], [`AllocationResult`], [`MissionReport`]) |
//! | [`delegation`] | `rade-delegation` | the Delegation Protocol: the `delegate` cfp ([`DelegateAct`]), proposals, the final `done`; the operator's `abort-mission` |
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
//! The request, result, delegation and subtree readers also refuse a present slot that
//! holds the wrong thing (`:tightest yes`, a negative time), naming it (`slot.rs`); a
//! repair's `:took-ms` and an expansion's `:iteration`, figures for the report, are still
//! read leniently (an unreadable one as absent).
//!
//! ```
//! use rade_acl::Expr;
//! use rade_ontology::AllocateRequest;
//!
//! // What an operator asks a delegation agent: allocate this TST by 300.
//! let mut request = AllocateRequest::new("tau0(TS0, TE0) = scan(TS0, TE0, A)".into());
//! request.bound = Some(300);
//! let sl = request.to_act().to_string(); // (allocate :tst "..." :bound 300 ...)
//! let back = AllocateRequest::from_act(&Expr::parse(&sl)?)?;
//! assert_eq!(back, request);
//! // A peer's odd value is refused, naming the slot, never read as something else.
//! let odd = Expr::parse("(allocate :tst \"t\" :time-limit -5)")?;
//! assert!(AllocateRequest::from_act(&odd).unwrap_err().contains(":time-limit"));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! Depends on `rade-acl`, `rade-constraints`, `rade-tst` and `rade-allocate`; no actix, no
//! runtime, no agent (checked by the tidy test).

pub mod allocation;
pub mod backjumping;
pub mod conditions;
pub mod delegation;
pub mod discsp;
pub mod execution;
pub mod lending;
pub mod names;
pub mod records;
pub mod resource;
mod slot;
pub mod subtree;

pub use allocation::{AllocateRequest, AllocationResult, DisCspMode, MissionReport};
pub use delegation::DelegateAct;
pub use rade_allocate::{Entry, Executed};
