//! Task Specification Trees (thesis chapter 3): the model, the text syntax and its
//! constraint semantics.
//!
//! This crate owns what a delegated task *is*: [`model`] (the six node types, node
//! interfaces, `with` variables, `where` constraints, compound tasks, pre-assigned
//! platforms and per-node status), [`syntax`] (the section 3.2 text form with its grammar,
//! located errors and a printer that round-trips), JSON through serde, [`semantics`] (the
//! constraint network of section 4.1), and [`platform`]: the [`PlatformModel`] trait, what
//! platforms can do with its nodes, which the allocation search reads. It depends on
//! `rade-acl` (conditions are FIPA `query-if` messages) and `rade-constraints`, never on
//! actix or on the agents.

pub mod goal;
pub mod legacy;
pub mod model;
pub mod platform;
pub mod semantics;
pub mod syntax;

pub use legacy::{LeafRun, LegacySystem};
pub use model::{Arg, Node, Status, Task};
pub use platform::{compound_work, PlatformModel, Published, TeamKnowledge};
pub use semantics::{
    derive, derive_with, platform_relation, Network, Origin, PlatformRelation, PlatformTerm,
};
pub use syntax::{parse, parse_expr, print, SyntaxError};
