//! The contents of a distributed check (ontology [`ONTOLOGY`], language `json`, one
//! conversation id for the whole check): what the DisCSP node agents send each other
//! ([`Envelope`]: the algorithm's and termination detection's messages, node 0's request
//! for results and each node's answer) and node 0's verdict to whoever asked
//! ([`ReportMessage`]).

use std::collections::BTreeMap;

use rade_constraints::discsp::{NodeResult, Wrapped};
use serde::{Deserialize, Serialize};

/// The ontology of DisCSP messages.
pub const ONTOLOGY: &str = "rade-discsp";

/// What travels in the content of a DisCSP message.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Envelope<M> {
    /// A message of the algorithm or of termination detection.
    Node(Wrapped<M>),
    /// Node 0 asks for results after termination.
    ResultRequest,
    /// A node's result and the messages it sent.
    Result {
        result: NodeResult,
        sent: BTreeMap<String, u64>,
        detection: u64,
    },
}

/// The verdict as a report message carries it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ReportMessage {
    pub strategy: String,
    /// The solution, if consistent (the earliest schedule for bounds propagation).
    pub consistent: Option<Vec<i64>>,
    /// The strategy's messages, and termination detection's.
    pub messages: u64,
    pub detection: u64,
    /// Why there is no verdict.
    pub error: Option<String>,
}

/// Reads a report message's content.
pub fn read_report(content: &str) -> Result<ReportMessage, String> {
    serde_json::from_str(content).map_err(|e| format!("an unreadable DisCSP report: {e}"))
}
