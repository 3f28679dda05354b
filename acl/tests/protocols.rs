//! Conformance tests of each protocol role: the happy path and every refuse, failure,
//! not-understood, cancel, timeout and out-of-sequence branch. Each test drives the sans-IO
//! machines with plain messages; passing means the machine emitted exactly the events and
//! errors a FIPA-conformant role must, and the recorded trace passes the monitor.

use std::time::Duration;

use rade_acl::protocol::monitor::{check_trace, Verdict};
use rade_acl::protocol::{
    Decision, Initiator, InitiatorEvent, Outcome, Performatives, Protocol, ProtocolError,
    Responder, ResponderEvent, SessionState, Timeouts, UNDELIVERABLE_PARAM,
};
use rade_acl::{AclMessage, Expr, Performative as P, Timestamp};

const T0: Timestamp = Timestamp(1_000_000);

fn at(ms: u64) -> Timestamp {
    Timestamp(T0.0 + ms)
}

fn timeouts() -> Timeouts {
    Timeouts {
        response: Duration::from_millis(100),
        result: Duration::from_millis(500),
        decision: Duration::from_millis(300),
        cancel: Duration::from_millis(50),
    }
}

fn opening(p: P, to: &[&str]) -> AclMessage {
    let mut m = AclMessage::new(p)
        .with_sender("init")
        .with_conversation_id("c1")
        .with_content("(act)");
    for r in to {
        m = m.with_receiver(*r);
    }
    m
}

/// Starts an initiator and one responder per receiver.
fn start(protocol: Protocol, p: P, to: &[&str]) -> (Initiator, Vec<Responder>, Vec<AclMessage>) {
    let (ini, out) = Initiator::start(protocol, opening(p, to), T0, timeouts()).expect("starts");
    let rs = out
        .iter()
        .map(|m| Responder::new(m, T0, timeouts()).expect("responder"))
        .collect();
    (ini, rs, out)
}

fn as_from(mut m: AclMessage, who: &str) -> AclMessage {
    m.sender = Some(who.into());
    m
}

fn perfs(events: &[InitiatorEvent]) -> Vec<String> {
    events
        .iter()
        .map(|e| match e {
            InitiatorEvent::Message(m) => m.performative.to_string(),
            InitiatorEvent::CancelAnswered { cancelled, .. } => {
                format!("cancel-answered:{cancelled}")
            }
            InitiatorEvent::Undeliverable { responder, .. } => format!("undeliverable:{responder}"),
            InitiatorEvent::TimedOut { responder, .. } => format!("timeout:{responder}"),
            InitiatorEvent::AllResponses => "all-responses".into(),
            InitiatorEvent::Finished => "finished".into(),
        })
        .collect()
}

fn assert_trace_conforms(trace: &[AclMessage]) {
    for r in check_trace(trace) {
        assert!(r.is_ok(), "{r}");
    }
}

#[test]
fn request_happy_path_with_agree() {
    let (mut ini, mut rs, mut trace) = start(Protocol::Request, P::Request, &["b"]);
    let r = &mut rs[0];
    let agree = as_from(r.reply(P::Agree, None, at(1)).expect("agree"), "b");
    let ev = ini.handle(&agree, at(2)).expect("agree ok");
    assert_eq!(perfs(&ev), ["agree", "all-responses"]);
    let inform = as_from(
        r.reply(P::Inform, Some("((done (act)))".into()), at(3))
            .expect("inform"),
        "b",
    );
    let ev = ini.handle(&inform, at(4)).expect("inform ok");
    assert_eq!(perfs(&ev), ["inform", "finished"]);
    assert!(r.is_done() && ini.is_done());
    assert_eq!(
        inform.in_reply_to, trace[0].reply_with,
        "the reply answers the request"
    );
    trace.extend([agree, inform]);
    assert_trace_conforms(&trace);
}

#[test]
fn request_result_without_agree_and_every_negative_answer() {
    for (answer, outcome) in [
        (P::Inform, Outcome::Completed),
        (P::Refuse, Outcome::Refused),
        (P::Failure, Outcome::Failed),
        (P::NotUnderstood, Outcome::NotUnderstood),
    ] {
        let (mut ini, mut rs, _) = start(Protocol::Request, P::Request, &["b"]);
        let m = as_from(rs[0].reply(answer, None, at(1)).expect("answer"), "b");
        let ev = ini.handle(&m, at(2)).expect("accepted");
        assert_eq!(perfs(&ev), [answer.as_str(), "all-responses", "finished"]);
        assert_eq!(ini.session_state("b"), Some(&SessionState::Done(outcome)));
    }
}

#[test]
fn request_out_of_sequence_names_the_expected_performatives() {
    let (mut ini, mut rs, _) = start(Protocol::Request, P::Request, &["b"]);
    // The responder machine refuses to build an illegal message...
    let err = rs[0]
        .reply(P::Propose, None, at(1))
        .expect_err("propose is not allowed");
    assert!(matches!(
        err,
        ProtocolError::UnexpectedPerformative {
            got: P::Propose,
            ..
        }
    ));
    assert!(
        err.to_string()
            .contains("expected agree, failure, inform, not-understood, refuse"),
        "{err}"
    );
    // ...and the initiator rejects one that arrives anyway, without changing state.
    let bogus = as_from(AclMessage::new(P::Propose).with_conversation_id("c1"), "b");
    let err = ini.handle(&bogus, at(1)).expect_err("out of sequence");
    assert!(
        matches!(err, ProtocolError::UnexpectedPerformative { .. }),
        "{err}"
    );
    assert_eq!(
        ini.session_state("b"),
        Some(&SessionState::AwaitingResponse)
    );
    let agree = as_from(rs[0].reply(P::Agree, None, at(1)).expect("agree"), "b");
    ini.handle(&agree, at(2)).expect("agree");
    let again = as_from(AclMessage::new(P::Agree).with_conversation_id("c1"), "b");
    match ini.handle(&again, at(3)).expect_err("second agree") {
        ProtocolError::UnexpectedPerformative {
            expected, state, ..
        } => {
            assert_eq!(
                expected,
                Performatives(vec![P::Failure, P::Inform, P::NotUnderstood])
            );
            assert_eq!(state, "awaiting-result");
        }
        e => panic!("wrong error {e}"),
    }
}

#[test]
fn request_strangers_wrong_conversations_and_wrong_in_reply_to_are_errors() {
    let (mut ini, _, _) = start(Protocol::Request, P::Request, &["b"]);
    let stranger = as_from(
        AclMessage::new(P::Agree).with_conversation_id("c1"),
        "mallory",
    );
    assert!(matches!(
        ini.handle(&stranger, at(1)),
        Err(ProtocolError::NotAParty { .. })
    ));
    let other = as_from(AclMessage::new(P::Agree).with_conversation_id("c2"), "b");
    assert!(matches!(
        ini.handle(&other, at(1)),
        Err(ProtocolError::WrongConversation { .. })
    ));
    let wrong = as_from(
        AclMessage::new(P::Agree)
            .with_conversation_id("c1")
            .with_in_reply_to("nope"),
        "b",
    );
    assert!(matches!(
        ini.handle(&wrong, at(1)),
        Err(ProtocolError::InReplyToMismatch { .. })
    ));
}

#[test]
fn request_times_out_waiting_for_the_response_and_rejects_late_answers() {
    let (mut ini, mut rs, _) = start(Protocol::Request, P::Request, &["b"]);
    assert_eq!(ini.next_deadline(), Some(at(100)));
    assert!(ini.poll(at(99)).is_empty());
    let ev = ini.poll(at(100));
    assert_eq!(perfs(&ev), ["timeout:b", "all-responses", "finished"]);
    let late = as_from(rs[0].reply(P::Agree, None, at(150)).expect("agree"), "b");
    assert!(matches!(
        ini.handle(&late, at(150)),
        Err(ProtocolError::Late { .. })
    ));
}

#[test]
fn request_times_out_waiting_for_the_result_after_agree() {
    // JADE waits forever here; rade does not.
    let (mut ini, mut rs, _) = start(Protocol::Request, P::Request, &["b"]);
    let agree = as_from(rs[0].reply(P::Agree, None, at(10)).expect("agree"), "b");
    ini.handle(&agree, at(10)).expect("agree");
    assert_eq!(ini.next_deadline(), Some(at(510)));
    let ev = ini.poll(at(510));
    assert_eq!(perfs(&ev), ["timeout:b", "finished"]);
    match &ev[0] {
        InitiatorEvent::TimedOut { expected, .. } => {
            assert_eq!(
                expected,
                &Performatives(vec![P::Failure, P::Inform, P::NotUnderstood])
            )
        }
        e => panic!("{e:?}"),
    }
}

#[test]
fn request_cancel_both_answers() {
    for (answer, cancelled) in [(P::Inform, true), (P::Failure, false)] {
        let (mut ini, mut rs, mut trace) = start(Protocol::Request, P::Request, &["b"]);
        let agree = as_from(rs[0].reply(P::Agree, None, at(1)).expect("agree"), "b");
        ini.handle(&agree, at(1)).expect("agree");
        let cancel = as_from(
            ini.cancel(None, Some("(act)".into()), at(2))
                .expect("cancel")
                .remove(0),
            "init",
        );
        match rs[0]
            .handle(&cancel, at(3))
            .expect("cancel reaches responder")
        {
            ResponderEvent::CancelRequested(_) => {}
            e => panic!("{e:?}"),
        }
        // Having seen the cancel, the responder may only answer it.
        assert!(rs[0].reply(P::Agree, None, at(4)).is_err());
        let ans = as_from(rs[0].reply(answer, None, at(4)).expect("answer"), "b");
        assert_eq!(ans.in_reply_to, cancel.reply_with);
        let ev = ini.handle(&ans, at(5)).expect("answer");
        assert_eq!(
            perfs(&ev),
            [
                format!("cancel-answered:{cancelled}"),
                "finished".to_string()
            ]
        );
        trace.extend([agree, cancel, ans]);
        assert_trace_conforms(&trace);
    }
}

#[test]
fn cancel_that_is_never_answered_times_out() {
    let (mut ini, _, _) = start(Protocol::Request, P::Request, &["b"]);
    ini.cancel(Some("b"), None, at(1)).expect("cancel");
    assert_eq!(
        perfs(&ini.poll(at(51))),
        ["timeout:b", "all-responses", "finished"]
    );
}

#[test]
fn ams_delivery_failure_ends_the_session() {
    let (mut ini, _, _) = start(Protocol::Request, P::Request, &["ghost"]);
    let fail = AclMessage::new(P::Failure)
        .with_sender("ams")
        .with_conversation_id("c1")
        .with_content("agent not found")
        .with_user_param(UNDELIVERABLE_PARAM, Expr::word("ghost"));
    let ev = ini.handle(&fail, at(1)).expect("handled");
    assert_eq!(
        perfs(&ev),
        ["undeliverable:ghost", "all-responses", "finished"]
    );
}

/// A node found lost (issue 25): the subscription's initiator is unreachable, so the
/// responder's next notification comes back to it from the AMS. The conversation is over,
/// not violated; a failure naming an agent that is no party still is.
#[test]
fn the_monitor_ends_a_conversation_whose_initiator_became_unreachable() {
    let sub = AclMessage::new(P::Subscribe)
        .with_sender("init")
        .with_receiver("df")
        .with_protocol("fipa-subscribe")
        .with_conversation_id("s1");
    let agree = sub.reply(P::Agree).with_sender("df");
    let note = sub.reply(P::Inform).with_sender("df");
    let back = |about: &str| {
        AclMessage::new(P::Failure)
            .with_sender("ams")
            .with_receiver("df")
            .with_conversation_id("s1")
            .with_user_param(UNDELIVERABLE_PARAM, Expr::word(about))
    };
    let trace = vec![sub.clone(), agree.clone(), note.clone(), back("init")];
    let r = check_trace(&trace);
    assert!(r.iter().all(|c| c.verdict == Verdict::Conforms), "{r:?}");
    // A notification already in flight comes back too: not a violation.
    let mut more = trace.clone();
    more.push(note.clone());
    more.push(back("init"));
    let r = check_trace(&more);
    assert!(r.iter().all(|c| c.verdict == Verdict::Conforms), "{r:?}");
    // But the initiator itself may say nothing more.
    let mut late = trace.clone();
    late.push(
        AclMessage::new(P::Cancel)
            .with_sender("init")
            .with_receiver("df")
            .with_conversation_id("s1"),
    );
    assert!(check_trace(&late)
        .iter()
        .any(|c| c.verdict != Verdict::Conforms));
    // A stranger named: still a violation.
    let stranger = vec![sub, agree, note, back("nobody")];
    assert!(check_trace(&stranger)
        .iter()
        .any(|c| c.verdict != Verdict::Conforms));
}

#[test]
fn open_responders_are_the_sessions_still_waiting() {
    let (mut ini, _, out) = start(Protocol::Request, P::Request, &["a", "b"]);
    let names =
        |i: &Initiator| -> Vec<String> { i.open_responders().map(|r| r.name.clone()).collect() };
    assert_eq!(names(&ini), ["a", "b"]);
    let refuse = out[0].reply(P::Refuse).with_sender("a");
    ini.handle(&refuse, at(1)).expect("handled");
    assert_eq!(names(&ini), ["b"]);
}

#[test]
fn responder_rejects_bad_openings() {
    let no_proto = AclMessage::new(P::Request)
        .with_sender("a")
        .with_conversation_id("c");
    assert!(matches!(
        Responder::new(&no_proto, T0, timeouts()),
        Err(ProtocolError::UnknownProtocol { .. })
    ));
    let wrong = no_proto.clone().with_protocol("fipa-contract-net");
    assert!(matches!(
        Responder::new(&wrong, T0, timeouts()),
        Err(ProtocolError::NotInitiating { .. })
    ));
    let no_conv = AclMessage::new(P::Request)
        .with_sender("a")
        .with_protocol("fipa-request");
    assert!(matches!(
        Responder::new(&no_conv, T0, timeouts()),
        Err(ProtocolError::MissingConversationId { .. })
    ));
    assert!(matches!(
        Initiator::start(
            Protocol::Request,
            AclMessage::new(P::Request),
            T0,
            timeouts()
        ),
        Err(ProtocolError::NoReceivers { .. })
    ));
}

#[test]
fn responder_cannot_speak_after_the_end() {
    let (_, mut rs, _) = start(Protocol::Request, P::Request, &["b"]);
    rs[0].reply(P::Refuse, None, at(1)).expect("refuse");
    assert!(matches!(
        rs[0].reply(P::Inform, None, at(2)),
        Err(ProtocolError::UnexpectedPerformative { .. }) | Err(ProtocolError::SessionOver { .. })
    ));
}

#[test]
fn query_if_and_query_ref() {
    for p in [P::QueryIf, P::QueryRef] {
        let (mut ini, mut rs, mut trace) = start(Protocol::Query, p, &["b"]);
        let inform = as_from(
            rs[0]
                .reply(P::Inform, Some("((= (iota ?x (p ?x)) 3))".into()), at(1))
                .expect("inform"),
            "b",
        );
        assert_eq!(
            perfs(&ini.handle(&inform, at(1)).expect("ok")),
            ["inform", "all-responses", "finished"]
        );
        trace.push(inform);
        assert_trace_conforms(&trace);
    }
    assert!(matches!(
        Initiator::start(Protocol::Query, opening(P::Request, &["b"]), T0, timeouts()),
        Err(ProtocolError::NotInitiating { .. })
    ));
}

#[test]
fn request_when_agrees_then_informs() {
    let (mut ini, mut rs, _) = start(Protocol::RequestWhen, P::RequestWhen, &["b"]);
    let agree = as_from(rs[0].reply(P::Agree, None, at(1)).expect("agree"), "b");
    ini.handle(&agree, at(1)).expect("agree");
    let inform = as_from(rs[0].reply(P::Inform, None, at(2)).expect("inform"), "b");
    assert_eq!(
        perfs(&ini.handle(&inform, at(2)).expect("inform")),
        ["inform", "finished"]
    );
}

/// The mixed flow of JADE's contract-net test: five responders, of which one refuses, one
/// does not understand, one never answers, one proposes late, and one wins.
#[test]
fn contract_net_mixed_flow() {
    let names = ["win", "lose", "refuser", "confused", "silent", "late"];
    let (mut ini, mut rs, mut trace) = start(Protocol::ContractNet, P::Cfp, &names);
    assert!(
        trace.iter().all(|m| m.reply_by.is_some()),
        "cfps carry the proposal deadline"
    );
    let mut all = Vec::new();
    for (i, (p, content)) in [
        (P::Propose, "(price 5)"),
        (P::Propose, "(price 9)"),
        (P::Refuse, "busy"),
        (P::NotUnderstood, "??"),
    ]
    .into_iter()
    .enumerate()
    {
        let m = as_from(
            rs[i]
                .reply(p, Some(content.into()), at(10))
                .expect("answer"),
            names[i],
        );
        all.extend(ini.handle(&m, at(10 + i as u64)).expect("accepted"));
        trace.push(m);
    }
    assert!(!all.contains(&InitiatorEvent::AllResponses));
    assert!(matches!(
        ini.award(at(20), |_| Decision::Reject(None)),
        Err(ProtocolError::NotReady { .. })
    ));
    assert_eq!(ini.proposals().len(), 2);
    let ev = ini.poll(at(100));
    assert_eq!(
        perfs(&ev),
        ["timeout:silent", "timeout:late", "all-responses"]
    );
    let late = as_from(
        rs[5]
            .reply(P::Propose, Some("(price 1)".into()), at(101))
            .expect("p"),
        "late",
    );
    assert!(matches!(
        ini.handle(&late, at(101)),
        Err(ProtocolError::Late { .. })
    ));
    let best = ini
        .proposals()
        .into_iter()
        .min_by_key(|m| m.content.clone())
        .map(|m| m.sender_name().to_string())
        .expect("a proposal");
    assert_eq!(best, "win");
    let decisions = ini
        .award(at(101), |m| {
            if m.sender_name() == best {
                Decision::Accept(Some("(go)".into()))
            } else {
                Decision::Reject(Some("(too expensive)".into()))
            }
        })
        .expect("award");
    assert_eq!(decisions.len(), 2);
    assert!(
        ini.award(at(102), |_| Decision::Reject(None)).is_err(),
        "award only once"
    );
    let decisions: Vec<_> = decisions.into_iter().map(|m| as_from(m, "init")).collect();
    for d in &decisions {
        let i = names
            .iter()
            .position(|n| d.receivers[0].name == *n)
            .expect("receiver");
        let ev = rs[i]
            .handle(d, at(110))
            .expect("decision reaches responder");
        match (d.performative, ev) {
            (P::AcceptProposal, ResponderEvent::ProposalAccepted(_)) => {}
            (P::RejectProposal, ResponderEvent::ProposalRejected(_)) => {}
            (p, e) => panic!("{p}: {e:?}"),
        }
        trace.push(d.clone());
    }
    let inform = as_from(
        rs[0]
            .reply(P::Inform, Some("(done)".into()), at(120))
            .expect("inform"),
        "win",
    );
    assert_eq!(
        perfs(&ini.handle(&inform, at(120)).expect("inform")),
        ["inform", "finished"]
    );
    trace.push(inform);
    assert_trace_conforms(&trace);
}

#[test]
fn contract_net_responder_times_out_waiting_for_the_decision() {
    let (_, mut rs, out) = start(Protocol::ContractNet, P::Cfp, &["b"]);
    let propose = rs[0].reply(P::Propose, None, at(1)).expect("propose");
    assert!(
        propose.reply_by.is_some(),
        "the proposal states how long it stands"
    );
    assert_eq!(rs[0].next_deadline(), Some(at(301)));
    assert!(rs[0].poll(at(300)).is_none());
    assert!(matches!(
        rs[0].poll(at(301)),
        Some(ResponderEvent::TimedOut { .. })
    ));
    let accept = as_from(propose.reply(P::AcceptProposal), "init");
    assert!(matches!(
        rs[0].handle(&accept, at(400)),
        Err(ProtocolError::Late { .. })
    ));
    let _ = out;
}

#[test]
fn contract_net_awaits_a_carried_out_task_as_long_as_the_initiator_says() {
    // A task whose result is its execution: the initiator waits 5 s, not the default
    // 500 ms, and says so in the accept's reply-by.
    let (mut ini, mut rs, _) = start(Protocol::ContractNet, P::Cfp, &["b"]);
    let propose = as_from(rs[0].reply(P::Propose, None, at(1)).expect("propose"), "b");
    ini.handle(&propose, at(1)).expect("propose");
    ini.set_result_within(Duration::from_secs(5));
    let accept = ini
        .award(at(2), |_| Decision::Accept(None))
        .expect("award")
        .remove(0);
    assert_eq!(
        accept.reply_by.map(|t| t.resolve(at(2))),
        Some(at(5_002)),
        "{accept:?}"
    );
    assert_eq!(ini.next_deadline(), Some(at(5_002)));
    assert!(
        ini.poll(at(600)).is_empty(),
        "the default would have timed out"
    );
    rs[0]
        .handle(&as_from(accept, "init"), at(3))
        .expect("accept");
    let inform = as_from(
        rs[0].reply(P::Inform, None, at(4_000)).expect("inform"),
        "b",
    );
    assert_eq!(
        perfs(&ini.handle(&inform, at(4_000)).expect("inform")),
        ["inform", "finished"]
    );
    // Without it, the default holds and the accept carries no reply-by.
    let (mut ini, mut rs, _) = start(Protocol::ContractNet, P::Cfp, &["b"]);
    let propose = as_from(rs[0].reply(P::Propose, None, at(1)).expect("propose"), "b");
    ini.handle(&propose, at(1)).expect("propose");
    let accept = ini
        .award(at(2), |_| Decision::Accept(None))
        .expect("award")
        .remove(0);
    assert_eq!(accept.reply_by, None);
    assert_eq!(perfs(&ini.poll(at(502))), ["timeout:b", "finished"]);
}

#[test]
fn contract_net_failure_after_accept_and_wrong_decisions() {
    let (mut ini, mut rs, _) = start(Protocol::ContractNet, P::Cfp, &["b"]);
    let propose = as_from(rs[0].reply(P::Propose, None, at(1)).expect("propose"), "b");
    ini.handle(&propose, at(1)).expect("propose");
    // The responder must not inform before the decision.
    assert!(rs[0].reply(P::Inform, None, at(2)).is_err());
    let accept = as_from(
        ini.award(at(2), |_| Decision::Accept(None))
            .expect("award")
            .remove(0),
        "init",
    );
    rs[0].handle(&accept, at(3)).expect("accept");
    let failure = as_from(
        rs[0]
            .reply(P::Failure, Some("(crashed)".into()), at(4))
            .expect("failure"),
        "b",
    );
    assert_eq!(
        perfs(&ini.handle(&failure, at(5)).expect("failure")),
        ["failure", "finished"]
    );
    assert_eq!(
        ini.session_state("b"),
        Some(&SessionState::Done(Outcome::Failed))
    );
}

#[test]
fn subscribe_notifications_then_cancel_with_a_crossing_notification() {
    let (mut ini, mut rs, mut trace) = start(Protocol::Subscribe, P::Subscribe, &["df"]);
    let agree = as_from(rs[0].reply(P::Agree, None, at(1)).expect("agree"), "df");
    ini.handle(&agree, at(1)).expect("agree");
    trace.push(agree);
    for i in 0..3 {
        let n = as_from(
            rs[0]
                .reply(P::Inform, Some(format!("(n {i})")), at(2 + i))
                .expect("notify"),
            "df",
        );
        assert_eq!(
            perfs(&ini.handle(&n, at(2 + i)).expect("notify")),
            ["inform"]
        );
        trace.push(n);
    }
    assert_eq!(
        ini.next_deadline(),
        None,
        "a standing subscription is not a wait"
    );
    let cancel = as_from(
        ini.cancel(None, None, at(10)).expect("cancel").remove(0),
        "init",
    );
    // A notification sent before the responder saw the cancel.
    let crossing = as_from(
        rs[0]
            .reply(P::Inform, Some("(n 3)".into()), at(10))
            .expect("notify"),
        "df",
    );
    assert_eq!(
        perfs(&ini.handle(&crossing, at(11)).expect("crossing")),
        ["inform"]
    );
    rs[0].handle(&cancel, at(12)).expect("cancel");
    let done = as_from(rs[0].reply(P::Inform, None, at(13)).expect("done"), "df");
    assert_eq!(
        perfs(&ini.handle(&done, at(14)).expect("done")),
        ["cancel-answered:true", "finished"]
    );
    trace.extend([cancel, crossing, done]);
    assert_trace_conforms(&trace);
}

#[test]
fn subscribe_refused_and_failed() {
    let (mut ini, mut rs, _) = start(Protocol::Subscribe, P::Subscribe, &["df"]);
    let refuse = as_from(rs[0].reply(P::Refuse, None, at(1)).expect("refuse"), "df");
    assert_eq!(
        perfs(&ini.handle(&refuse, at(1)).expect("refuse")),
        ["refuse", "all-responses", "finished"]
    );
    let (mut ini, mut rs, _) = start(Protocol::Subscribe, P::Subscribe, &["df"]);
    ini.handle(
        &as_from(rs[0].reply(P::Agree, None, at(1)).expect("agree"), "df"),
        at(1),
    )
    .expect("agree");
    let fail = as_from(rs[0].reply(P::Failure, None, at(2)).expect("failure"), "df");
    assert_eq!(
        perfs(&ini.handle(&fail, at(2)).expect("failure")),
        ["failure", "finished"]
    );
}

#[test]
fn propose_protocol_accept_and_reject() {
    for (p, o) in [
        (P::AcceptProposal, Outcome::Accepted),
        (P::RejectProposal, Outcome::Rejected),
    ] {
        let (mut ini, mut rs, _) = start(Protocol::Propose, P::Propose, &["b"]);
        let m = as_from(rs[0].reply(p, None, at(1)).expect("answer"), "b");
        ini.handle(&m, at(1)).expect("answer");
        assert_eq!(ini.session_state("b"), Some(&SessionState::Done(o)));
    }
}

#[test]
fn not_understood_from_the_initiator_ends_the_responder_session() {
    let (_, mut rs, _) = start(Protocol::ContractNet, P::Cfp, &["b"]);
    let propose = rs[0].reply(P::Propose, None, at(1)).expect("propose");
    let nu = as_from(propose.reply(P::NotUnderstood), "init");
    assert!(matches!(
        rs[0].handle(&nu, at(2)),
        Ok(ResponderEvent::NotUnderstood(_))
    ));
    assert!(rs[0].is_done());
}

/// A Contract Net as JADE-style agents write it: `reply-with` only where they chose one, and
/// replies whose `in-reply-to` is absent (FIPA ACL makes it optional) or names any
/// `reply-with` the other side sent earlier in the conversation.
fn jade_contract_net(inform_in_reply_to: Option<&str>) -> Vec<AclMessage> {
    let cfp = AclMessage::new(P::Cfp)
        .with_sender("init")
        .with_receiver("r")
        .with_protocol("fipa-contract-net")
        .with_conversation_id("j1")
        .with_reply_with("cfp-1")
        .with_content("(act)");
    let propose = AclMessage::new(P::Propose)
        .with_sender("r")
        .with_receiver("init")
        .with_protocol("fipa-contract-net")
        .with_conversation_id("j1")
        .with_in_reply_to("cfp-1")
        .with_reply_with("prop-1")
        .with_content("(price 5)");
    // The acceptance names the proposal but carries no reply-with of its own.
    let accept = AclMessage::new(P::AcceptProposal)
        .with_sender("init")
        .with_receiver("r")
        .with_protocol("fipa-contract-net")
        .with_conversation_id("j1")
        .with_in_reply_to("prop-1");
    let mut inform = AclMessage::new(P::Inform)
        .with_sender("r")
        .with_receiver("init")
        .with_protocol("fipa-contract-net")
        .with_conversation_id("j1")
        .with_content("(done)");
    inform.in_reply_to = inform_in_reply_to.map(str::to_string);
    vec![cfp, propose, accept, inform]
}

#[test]
fn in_reply_to_is_optional_as_fipa_says_and_checked_when_present() {
    // Absent, or naming the cfp (the initiator's only reply-with): conforms.
    for irt in [None, Some("cfp-1")] {
        let trace = jade_contract_net(irt);
        let reports = check_trace(&trace);
        assert_eq!(reports.len(), 1);
        assert!(reports[0].is_ok(), "{irt:?}: {}", reports[0]);
    }
    // Naming something the initiator never sent: a violation at the inform.
    let reports = check_trace(&jade_contract_net(Some("nonsense")));
    assert!(
        matches!(
            &reports[0].verdict,
            rade_acl::protocol::monitor::Verdict::Violation {
                index: 3,
                error: ProtocolError::InReplyToMismatch { .. }
            }
        ),
        "{}",
        reports[0]
    );
    // Out of order is still out of order, whatever in-reply-to says: the inform before the
    // acceptance.
    let mut trace = jade_contract_net(None);
    trace.swap(2, 3);
    let reports = check_trace(&trace);
    assert!(
        matches!(
            &reports[0].verdict,
            rade_acl::protocol::monitor::Verdict::Violation { index: 2, .. }
        ),
        "{}",
        reports[0]
    );

    // The live machines read the same messages alike: the initiator takes an inform
    // without in-reply-to after its acceptance, and the responder an acceptance without
    // reply-with.
    let (mut ini, mut rs, _) = start(Protocol::ContractNet, P::Cfp, &["r"]);
    let p = as_from(
        rs[0]
            .reply(P::Propose, Some("(price 5)".into()), at(1))
            .expect("p"),
        "r",
    );
    ini.handle(&p, at(2)).expect("proposal");
    let out = ini
        .award(at(3), |_| Decision::Accept(None))
        .expect("awarded");
    let mut accept = as_from(out[0].clone(), "init");
    accept.reply_with = None;
    rs[0]
        .handle(&accept, at(4))
        .expect("acceptance without reply-with");
    let mut inform = as_from(
        rs[0]
            .reply(P::Inform, Some("(done)".into()), at(5))
            .expect("i"),
        "r",
    );
    inform.in_reply_to = None;
    let ev = ini
        .handle(&inform, at(6))
        .expect("inform without in-reply-to");
    assert!(
        perfs(&ev).contains(&"inform".to_string()),
        "{:?}",
        perfs(&ev)
    );
}
