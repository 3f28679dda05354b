//! The plain records of a mission that the search, repair and the agents share: an
//! allocation's [`Entry`] per node (as the Delegation Protocol and the execution agents
//! carry it; its SL form is `rade-ontology`'s) and what became of an elementary node,
//! [`Executed`], and how a node went, [`NodeOutcome`].

/// One node of an allocation, as the messages carry it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Entry {
    pub node: String,
    pub platform: String,
    pub start: i64,
    pub end: i64,
    /// The values the platform gave the node's free parameters when it booked it (its
    /// speed, say), as (variable, value); empty until booked, or if it has none.
    pub parameters: Vec<(String, String)>,
}

/// What became of an elementary node.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Executed {
    pub node: String,
    pub action: String,
    pub platform: String,
    pub planned_start: i64,
    pub planned_end: i64,
    /// `None` if it never started.
    pub actual_start: Option<i64>,
    pub actual_end: Option<i64>,
    /// `done`, `failed` or `not-started`.
    pub status: String,
    /// Why it failed.
    pub reason: Option<String>,
    /// The parameters it ran with (its speed), as (variable, value).
    pub parameters: Vec<(String, String)>,
}

/// How a node went: `Ok((actual start, actual end))`, or why it failed.
pub type NodeOutcome = Result<(i64, i64), String>;
