//! The Delegation Protocol as section 5.3.2 has it (issue 27), read from the traces of the
//! three chapter 6 missions: every delegation conversation is cfp -> propose | refuse ->
//! accept | reject -> inform | failure; an accepted one's final message reports the
//! sub-TST's execution (its `node-done` or `node-failed`, with the records) and comes after
//! that sub-TST's root ended; the conformance monitor accepts every conversation.

mod common;

use common::{rade, repo, run, succeeded, TempFile};

/// (conversation id, performatives in order, the sub-TST's root, the final message's
/// content and its index in the trace), for every conversation that opens with a
/// `(delegate ...)` cfp.
type Delegation = (String, Vec<String>, String, String, usize);

fn delegations(trace: &[serde_json::Value]) -> Vec<Delegation> {
    let mut out: Vec<Delegation> = Vec::new();
    for (i, line) in trace.iter().enumerate() {
        let m = &line["message"];
        if m["protocol"] != "fipa-contract-net" {
            continue;
        }
        let cid = m["conversation-id"].as_str().unwrap_or("").to_string();
        let perf = m["performative"].as_str().unwrap_or("").to_string();
        let content = m["content"].as_str().unwrap_or("").to_string();
        if perf == "cfp" && content.contains("(delegate ") {
            // `:tst "tau0(TS0, TE0) = ..."`: the root is the name before the parenthesis.
            let root = content
                .split(":tst \"")
                .nth(1)
                .and_then(|t| t.split('(').next())
                .unwrap_or("")
                .to_string();
            out.push((cid, vec![perf], root, String::new(), i));
        } else if let Some(d) = out.iter_mut().find(|d| d.0 == cid) {
            d.1.push(perf);
            d.3 = content;
            d.4 = i;
        }
    }
    out
}

/// Index of the last `node-done`/`node-failed` answer of the execution protocol for
/// `node` before `before`.
fn ended_before(trace: &[serde_json::Value], node: &str, before: usize) -> Option<usize> {
    let needle_done = format!("(node-done :node {node} ");
    let needle_failed = format!("(node-failed :node {node} ");
    trace[..before].iter().rposition(|l| {
        let m = &l["message"];
        let c = m["content"].as_str().unwrap_or("");
        m["protocol"] == "fipa-request" && (c.contains(&needle_done) || c.contains(&needle_failed))
    })
}

fn read_trace(path: &std::path::Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(path)
        .expect("the trace")
        .lines()
        .map(|l| serde_json::from_str(l).expect("a trace line"))
        .collect()
}

fn check_mission(name: &str, cmd: &mut std::process::Command) {
    let trace = TempFile::new(&format!("delegation-{name}.jsonl"), "");
    let out = cmd.arg("--trace").arg(&trace.0).output().expect("runs");
    assert_eq!(
        out.status.code(),
        Some(0),
        "{name}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    // The conformance monitor accepts every conversation.
    succeeded(run(&["trace", "check"], &trace.0));
    let lines = read_trace(&trace.0);
    let ds = delegations(&lines);
    assert!(!ds.is_empty(), "{name}: no delegation");
    let mut accepted = 0;
    for (cid, perfs, root, last, at) in &ds {
        let p: Vec<&str> = perfs.iter().map(String::as_str).collect();
        match p.as_slice() {
            ["cfp", "refuse"] | ["cfp", "propose", "reject-proposal"] => {}
            ["cfp", "propose", "accept-proposal", end @ ("inform" | "failure")] => {
                accepted += 1;
                let reported = if *end == "inform" {
                    format!("(node-done :node {root} ")
                } else {
                    format!("(node-failed :node {root} ")
                };
                assert!(
                    last.contains(&reported) && last.contains(":executed"),
                    "{name} {cid}: the final {end} reports {root}'s execution: {last}"
                );
                assert!(
                    ended_before(&lines, root, *at).is_some(),
                    "{name} {cid}: the final {end} comes after {root} ended"
                );
            }
            other => panic!("{name} {cid}: {other:?} is not the Delegation Protocol"),
        }
    }
    assert!(accepted > 0, "{name}: nothing accepted");
    // A subtree no allocation of which fits is refused (Figure 6.22), not informed.
    let failed = |perf: &str| {
        lines
            .iter()
            .filter(|l| {
                l["message"]["performative"] == perf
                    && l["message"]["content"]
                        .as_str()
                        .is_some_and(|c| c.contains("(allocation-failed :conflict"))
            })
            .count()
    };
    assert_eq!(failed("inform"), 0, "{name}");
    if name == "comm-relay" {
        assert!(
            failed("refuse") > 0,
            "{name}: Figure 6.22's refusal is a refuse"
        );
    }
}

#[test]
fn every_delegation_of_the_three_missions_reports_its_execution() {
    check_mission(
        "victim-search",
        &mut std::process::Command::new(env!("CARGO_BIN_EXE_victim-search")),
    );
    check_mission(
        "supply-delivery",
        &mut std::process::Command::new(env!("CARGO_BIN_EXE_supply-delivery")),
    );
    check_mission(
        "comm-relay",
        &mut std::process::Command::new(env!("CARGO_BIN_EXE_comm-relay")),
    );
    let scenario = repo("platforms/data/scenarios/victim_search_6_2.json");
    check_mission("execute", rade().arg("execute").arg(&scenario));
}
