//! The agents of rade's delegation framework (thesis section 5.3).
//!
//! One module an agent: the interface ([`interface`]), resource ([`resource`]), delegation
//! ([`delegation`]) and execution ([`execution`]) agents of a platform's agent layer, the
//! DisCSP node agent ([`discsp`]), the agent answering loop and select conditions
//! ([`conditions`]) and an operator station's lender ([`lending`]). The agents know each
//! other only through the messages they exchange: each module uses the ontology
//! (`rade-ontology`: every content they send and read, the protocol constants), the search
//! (`rade-allocate`: AllocateTST, repair and run-time expansion as plain types), the
//! runtime and the DF client, and imports none of the other agents (checked by the tidy
//! test). [`team`] is the one composition root that knows every agent: it sets up a
//! platform's agents and an operator station, and counts a team's messages.
//!
//! Hand-written, as rade's own contribution: the Delegation Protocol and the agents'
//! protocol handling. The self-referential job state of a delegator (a search borrowing the
//! model and TST it owns) uses the `self_cell` crate rather than unsafe code.

pub mod conditions;
pub mod delegation;
pub mod discsp;
pub mod execution;
pub mod interface;
pub mod lending;
pub mod resource;
pub mod team;
