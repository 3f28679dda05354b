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

/// A delegator asks a platform's DisCSP host ([`crate::names::discsp_host`]), by a
/// `fipa-request` in ontology [`ONTOLOGY`] (language `json`), to start that platform's
/// node of a check in its own process: the host spawns agent `peers[node]` holding `part`
/// (only what the node needs: its own variables' domains, the constraints that touch
/// them) and answers `inform` once it runs, or `failure` saying why not. Node 0's host
/// is asked last, when every other node runs: node 0 starts the check as it starts, and
/// gives the verdict to `report_to`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct StartNode {
    /// The check's conversation id (every node message carries it).
    pub conversation: String,
    /// Which node this is.
    pub node: usize,
    /// Every node's agent, by node index (full names).
    pub peers: Vec<String>,
    /// Every node's platform, by node index (a platform lost during the check ends it).
    pub platforms: Vec<String>,
    /// AWCS, or else bounds propagation.
    pub awcs: bool,
    /// How long node 0 waits for a verdict, and the others for node 0, in milliseconds.
    pub deadline_ms: u64,
    /// Who gets node 0's verdict (full name).
    pub report_to: String,
    /// The node's part of the problem ([`rade_constraints::discsp::Problem::part`]).
    pub part: rade_constraints::discsp::Problem,
}

/// The most a check may wait for its verdict: an hour.
pub const MAX_DEADLINE_MS: u64 = 3_600_000;

/// Writes a [`StartNode`] request's content.
pub fn start_content(s: &StartNode) -> String {
    serde_json::to_string(s).unwrap_or_default()
}

/// Reads and checks a [`StartNode`] request's content: the part within rade's limits
/// ([`rade_constraints::discsp::Problem::check`]), one peer and one platform per node of
/// the part, the node one of them, a deadline of at most [`MAX_DEADLINE_MS`].
pub fn read_start(content: &str) -> Result<StartNode, String> {
    let s: StartNode = serde_json::from_str(content)
        .map_err(|e| format!("an unreadable request to start a DisCSP node: {e}"))?;
    s.part
        .check(s.node)
        .map_err(|e| format!("the node's part of the problem: {e}"))?;
    let nodes = s.part.nodes();
    if s.peers.len() != nodes || s.platforms.len() != nodes {
        return Err(format!(
            "{} peers and {} platforms for a problem of {nodes} nodes",
            s.peers.len(),
            s.platforms.len()
        ));
    }
    if s.deadline_ms == 0 || s.deadline_ms > MAX_DEADLINE_MS {
        return Err(format!(
            "a deadline of {} ms (1 to {MAX_DEADLINE_MS})",
            s.deadline_ms
        ));
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rade_constraints::discsp::Problem;
    use rade_constraints::Constraint;

    fn start() -> StartNode {
        let mut p = Problem::default();
        let a = p.var("a", 0, 0, 10);
        let b = p.var("b", 1, 0, 10);
        p.constrain(Constraint::difference(a, b, -1));
        StartNode {
            conversation: "c1".into(),
            node: 1,
            peers: vec!["P0-discsp7@ap".into(), "P1-discsp7@ap".into()],
            platforms: vec!["P0".into(), "P1".into()],
            awcs: false,
            deadline_ms: 1000,
            report_to: "op-delegation@ap".into(),
            part: p.part(1),
        }
    }

    #[test]
    fn a_start_request_reads_back_as_written() {
        let s = start();
        assert_eq!(read_start(&start_content(&s)), Ok(s));
    }

    #[test]
    fn a_bad_start_request_is_refused_with_the_reason() {
        let mut s = start();
        s.peers.pop();
        assert!(read_start(&start_content(&s))
            .expect_err("refused")
            .contains("1 peers"));
        let mut s = start();
        s.node = 5;
        assert!(read_start(&start_content(&s))
            .expect_err("refused")
            .contains("node 5"));
        let mut s = start();
        s.deadline_ms = 0;
        assert!(read_start(&start_content(&s))
            .expect_err("refused")
            .contains("deadline"));
        assert!(read_start("{\"node\": 1")
            .expect_err("refused")
            .contains("unreadable"));
    }
}
