//! rade's constraint layer: the constraint model, an incremental temporal core, a local CSP
//! solver, and (in [`discsp`]) distributed constraint satisfaction as sans-IO nodes.
//!
//! This crate owns *what is consistent*: it knows nothing of actix, agents or ACL. A DisCSP
//! node takes messages in and returns the messages it wants sent; whoever drives it (a test
//! simulator, or an actor adapter in the agent layer) delivers them.
//!
//! * [`model`]: integer variables with interval domains; linear constraints (with all six
//!   comparisons), `end - start = ceil(amount / speed)` duration constraints, disjunctions and
//!   implications. [`expr`]: constraint *expressions* over names with functions of platform
//!   state (abstract constraints), instantiated to concrete model constraints.
//! * [`temporal`]: the hand-written incremental simple temporal network that holds the
//!   earliest schedule (why hand-written: see its docs).
//! * [`solver`]: bounds propagation and search over the model, with add/remove by id.
//! * [`limits`]: the magnitudes rade computes exactly, checked where numbers enter.
//!
//! We hand-write the solver rather than wrap pumpkin-solver because what AllocateTST needs
//! is mostly the temporal core (difference constraints, earliest schedules, conflict cycles
//! for backjumping), which no solver crate offers incrementally; the general solver is small
//! and deterministic, which the distributed algorithms and their message counts rely on.

pub mod discsp;
pub mod expr;
pub mod limits;
pub mod model;
pub mod solver;
pub mod temporal;

pub use model::{Cmp, Constraint, Linear, Var};
pub use solver::{ConstraintId, Outcome, Solver, SolverStats};
pub use temporal::{Conflict, EdgeId, Point, Stn, ORIGIN};
