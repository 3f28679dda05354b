//! The Contract Net demonstration on a real platform: one initiator, five responders (one
//! refuses, one never answers, one replies not-understood). Passes when the cheapest
//! proposer wins, every branch is seen, and the recorded trace conforms.

use std::time::Duration;

use rade_acl::protocol::monitor::check_trace;
use rade_acl::{AclMessage, Performative};

#[actix::test]
async fn contract_net_mixed_responders_conform() {
    let (outcome, platform) = rade::cnet::run(Duration::from_millis(200))
        .await
        .expect("runs");
    assert_eq!(
        outcome.proposals,
        vec![("uav1@demo".into(), 12), ("uav2@demo".into(), 7)]
    );
    assert_eq!(outcome.refused, vec!["uav3@demo".to_string()]);
    assert_eq!(outcome.timed_out, vec!["uav4@demo".to_string()]);
    assert_eq!(outcome.not_understood, vec!["uav5@demo".to_string()]);
    assert_eq!(outcome.winner.as_deref(), Some("uav2@demo"));
    assert_eq!(outcome.result.as_deref(), Some("((done (deliver box)))"));
    let trace: Vec<AclMessage> = platform.trace().into_iter().map(|e| e.msg).collect();
    let perfs: Vec<Performative> = trace.iter().map(|m| m.performative).collect();
    assert_eq!(perfs.iter().filter(|p| **p == Performative::Cfp).count(), 5);
    assert!(
        perfs.contains(&Performative::AcceptProposal)
            && perfs.contains(&Performative::RejectProposal)
    );
    let reports = check_trace(&trace);
    assert_eq!(reports.len(), 1);
    assert!(reports[0].is_ok(), "{}", reports[0]);
    // The string form round-trips through the checker too.
    let text = platform.trace_fipa();
    let reparsed = rade_acl::codec::parse_messages(&text).expect("trace parses");
    assert_eq!(reparsed, trace);
}
