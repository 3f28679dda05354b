//! Missions executed end to end by agents, in virtual time (issue 14, execution): the
//! operator allocates, delegates and starts the mission; each platform's execution agent
//! runs its part by the node semantics, its actions by its simulated legacy system; the
//! operator's answer reports every elementary node, planned beside actual.

use std::sync::Arc;
use std::time::Duration;

use rade_acl::protocol::monitor::check_trace;
use rade_acl::AclMessage;
use rade_agents::interface::approve_all;
use rade_agents::resource::Publish;
use rade_agents::team::spawn_team_with;
use rade_allocate::AuctionStrategy;
use rade_ontology::{AllocateRequest, AllocationResult};
use rade_platforms::legacy::{Fault, SimulatedUav};
use rade_platforms::scenario::{Loaded, Scenario};
use rade_runtime::{Platform, PlatformConfig};

mod common;

fn load(path: &str) -> Loaded {
    let text =
        std::fs::read_to_string(format!("{}/{path}", env!("CARGO_MANIFEST_DIR"))).expect("fixture");
    Scenario::load(&text).expect("loads")
}

/// An agent platform named `name` (sniffing, if asked) with the DF and `loaded`'s team,
/// each platform a simulated UAV with `faults`; the operator's delegation agent.
fn team(
    name: &str,
    loaded: &Loaded,
    faults: Vec<Fault>,
    sniffing: bool,
) -> (Platform, rade_acl::AgentId) {
    let mut config = PlatformConfig::named(name);
    if sniffing {
        config = config.sniffing();
    }
    let p = Platform::start(config);
    rade_df::start(&p).expect("df");
    let shared = Arc::new(loaded.clone());
    let op = spawn_team_with(
        &p,
        shared.clone(),
        Arc::new(rade_platforms::told::ScenarioKnowledge::new(loaded)),
        |_| approve_all(),
        |_| Publish::Specification,
        |i| Box::new(SimulatedUav::of_scenario(shared.clone(), i, &faults)),
        "OP",
    )
    .expect("the agents start");
    (p, op)
}

/// Executes `loaded`'s mission with a condition agent `cond` answering `(P)` with each of
/// `answers` in turn: the answer, every message, and what the agent was asked.
async fn execute_asking(
    loaded: &Loaded,
    proposition: &str,
    answers: &[bool],
) -> (AllocationResult, Vec<AclMessage>) {
    let (p, op) = team("exec-cond", loaded, Vec::new(), true);
    p.spawn(
        "cond",
        rade_agents::conditions::ScriptedConditions::new()
            .answering(proposition, answers.iter().copied()),
    )
    .expect("the condition agent starts");
    common::registered(&p, rade_tst::PlatformModel::platforms(loaded)).await;
    let mut req = AllocateRequest::new(rade_tst::print(&loaded.tst));
    req.strategy = Some(AuctionStrategy::MarginalCost);
    req.execute = true;
    let (r, _) = common::ask(&p, &op, &req, Duration::from_secs(30)).await;
    let trace = p.trace().into_iter().map(|e| e.msg).collect();
    p.shutdown();
    (r, trace)
}

/// Executes `loaded`'s mission with `faults`: the operator's answer and every message.
async fn execute(loaded: &Loaded, faults: &[&str]) -> (AllocationResult, Vec<AclMessage>) {
    execute_with(loaded, faults, true).await
}

/// [`execute`], repairing a failure or not.
async fn execute_with(
    loaded: &Loaded,
    faults: &[&str],
    repair: bool,
) -> (AllocationResult, Vec<AclMessage>) {
    let faults: Vec<Fault> = faults.iter().map(|f| f.parse().expect("a fault")).collect();
    let (p, op) = team("exec", loaded, faults, true);
    common::registered(&p, rade_tst::PlatformModel::platforms(loaded)).await;
    let mut req = AllocateRequest::new(rade_tst::print(&loaded.tst));
    req.strategy = Some(AuctionStrategy::MarginalCost);
    req.steer = false;
    req.bound = loaded.scenario.bound;
    req.execute = true;
    req.repair = repair;
    let (r, _) = common::ask(&p, &op, &req, Duration::from_secs(30)).await;
    let trace = p.trace().into_iter().map(|e| e.msg).collect();
    p.shutdown();
    (r, trace)
}

/// (node, platform, actual start, actual end, status) of a record.
type Record = (String, String, Option<i64>, Option<i64>, String);

/// Every record, sorted by node.
fn records(r: &AllocationResult) -> Vec<Record> {
    let mut v: Vec<_> = r
        .mission
        .as_ref()
        .expect("a mission report")
        .executed
        .iter()
        .map(|e| {
            (
                e.node.clone(),
                e.platform.clone(),
                e.actual_start,
                e.actual_end,
                e.status.clone(),
            )
        })
        .collect();
    v.sort();
    v
}

#[actix::test]
async fn a_mission_executes_as_planned_deterministically_and_every_conversation_conforms() {
    let loaded = load("data/scenarios/victim_search_6_2.json");
    let (r, trace) = execute(&loaded, &[]).await;
    let m = r.mission.as_ref().expect("executed");
    assert!(m.completed, "{m:?}");
    assert_eq!(m.end, r.makespan, "no fault: it ends when planned");
    // Every elementary node ran on its platform, in its planned interval.
    let leaves: Vec<&str> = loaded
        .tst
        .walk()
        .into_iter()
        .filter(|n| n.is_leaf())
        .map(|n| n.name.as_str())
        .collect();
    assert_eq!(m.executed.len(), leaves.len());
    for e in &m.executed {
        let planned = r
            .nodes
            .iter()
            .find(|n| n.node == e.node)
            .expect("allocated");
        assert_eq!(e.platform, planned.platform);
        assert_eq!(
            (e.actual_start, e.actual_end),
            (Some(planned.start), Some(planned.end))
        );
        assert_eq!(e.status, "done");
    }
    for c in check_trace(&trace) {
        assert!(c.is_ok(), "{c}");
    }
    // The root was started through its platform's interface, and the sub-TSTs handed
    // over by the delegation agents.
    assert!(trace.iter().any(|m| m
        .content
        .as_deref()
        .is_some_and(|c| c.contains("(start-node"))));
    assert!(trace.iter().any(|m| m
        .content
        .as_deref()
        .is_some_and(|c| c.contains("(execute-tst"))));
    // Virtual time: the same run again executes alike (another mission id).
    let (again, _) = execute(&loaded, &[]).await;
    assert_eq!(records(&again), records(&r));
    assert_ne!(again.mission.as_ref().map(|m| &m.id), Some(&m.id));
}

#[actix::test]
async fn a_slow_action_is_absorbed_by_flying_faster_then_by_the_monitor_until_it_cannot_be() {
    let loaded = load("../tests/data/scenarios/execute_slack.json");
    // Booked at speed 5 for 100 steps; a 1.5x head wind: at 8 it takes 94.
    let (r, _) = execute(&loaded, &["slow:flyto:1.5"]).await;
    let m = r.mission.as_ref().expect("executed");
    assert!(m.completed, "{m:?}");
    let e = &m.executed[0];
    assert_eq!((e.actual_start, e.actual_end), (Some(0), Some(95)));
    assert_eq!(e.parameters, vec![("Speed0".to_string(), "8".to_string())]);
    // 2.5x: even at 10 it takes 125 of the 100 it agreed to. Nothing in the mission
    // needs it done by 100: the monitor lets the delay stand.
    let (r, _) = execute_with(&loaded, &["slow:flyto:2.5"], false).await;
    let m = r.mission.as_ref().expect("executed");
    assert!(m.completed, "{m:?}");
    assert_eq!(m.executed[0].actual_end, Some(125));
    let [d] = &m.deviations[..] else {
        panic!("one late action: {:?}", m.deviations);
    };
    assert!(d.absorbed && d.late_by() == 25, "{d:?}");
    // With TE0 <= 110 it cannot stand: the action fails at its booked end.
    let loaded = load("../tests/data/scenarios/execute_deadline.json");
    let (r, _) = execute_with(&loaded, &["slow:flyto:2.5"], false).await;
    let m = r.mission.as_ref().expect("executed");
    assert!(!m.completed);
    let why = m.reason.as_deref().unwrap_or("");
    assert!(why.contains("tau0") && why.contains("125"), "{why}");
    assert!(
        why.contains("TE0 <= 110"),
        "the monitor says which constraint: {why}"
    );
    assert_eq!(m.executed[0].status, "failed");
    assert!(!m.deviations[0].absorbed);
    assert!(m.repairs.is_empty(), ":repair false");
    // Repaired, nothing can end by 110 any more: a clean failure after one repair that
    // found no allocation.
    let (r, _) = execute(&loaded, &["slow:flyto:2.5"]).await;
    let m = r.mission.as_ref().expect("executed");
    assert!(!m.completed);
    let [fix] = &m.repairs[..] else {
        panic!("one repair: {:?}", m.repairs);
    };
    assert_eq!(fix.outcome, "no-allocation", "{fix:?}");
    assert!(fix.failure.contains("TE0 <= 110"), "{fix:?}");
    assert_eq!(m.executed.len(), 1);
    assert_eq!(m.executed[0].status, "failed");
}

#[actix::test]
async fn a_lost_uav_is_repaired_and_the_rest_completes_the_mission() {
    let loaded = load("data/scenarios/victim_search_6_2.json");
    let (r, trace) = execute(&loaded, &["lose:P1@10"]).await;
    let m = r.mission.as_ref().expect("a report");
    assert!(m.completed, "{m:#?}");
    // P1 held the root and scanned first; it was lost at 10, during its scan. P2 had
    // scanned Section1 (tau2) by then: the repair re-allocates the rest to P2, from
    // when P2 was done.
    let [fix] = &m.repairs[..] else {
        panic!("one repair: {:?}", m.repairs);
    };
    assert_eq!(fix.lost, ["P1"]);
    assert_eq!(fix.reallocated, ["tau3", "tau4"]);
    assert_eq!(fix.outcome, "completed");
    assert!(fix.allocation.iter().all(|e| e.platform == "P2"));
    assert!(fix.mission.starts_with(&m.id) && fix.mission.ends_with("/repair-1"));
    let tau2 = m.executed.iter().find(|e| e.node == "tau2").expect("tau2");
    assert_eq!(tau2.actual_end, Some(fix.at));
    // One record per elementary node, all done, none by P1; the repaired ones from `at`.
    assert_eq!(m.executed.len(), 3);
    for e in &m.executed {
        assert_eq!(
            (e.status.as_str(), e.platform.as_str()),
            ("done", "P2"),
            "{e:?}"
        );
        if fix.reallocated.contains(&e.node) {
            assert!(e.actual_start >= Some(fix.at), "{e:?}");
        }
    }
    assert_eq!(m.end, m.executed.iter().filter_map(|e| e.actual_end).max());
    // The first allocation is still the one reported.
    assert!(r.nodes.iter().any(|e| e.platform == "P1"));
    for c in check_trace(&trace) {
        assert!(c.is_ok(), "{c}");
    }
    let aborts: Vec<&str> = trace
        .iter()
        .filter(|m| {
            m.content
                .as_deref()
                .is_some_and(|c| c.contains("(abort-mission"))
        })
        .flat_map(|m| m.receivers.iter().map(|r| r.name.as_str()))
        .collect();
    // P2 is asked to abort; P1, which the failure named silent, is not waited for again.
    assert!(aborts.iter().any(|r| r.starts_with("P2-")), "{aborts:?}");
    assert!(!aborts.iter().any(|r| r.starts_with("P1-")), "{aborts:?}");
}

#[actix::test]
async fn a_mission_no_repair_can_save_fails_with_every_undone_node_and_why() {
    // Only P1 can scan: once it is lost, nothing can do the scans.
    let loaded = load("../tests/data/scenarios/victim_one_scanner.json");
    let (r, trace) = execute(&loaded, &["lose:P1@10"]).await;
    let m = r.mission.as_ref().expect("a report");
    assert!(!m.completed);
    let why = m.reason.as_deref().unwrap_or("");
    assert!(
        why.contains("P1 stopped answering") && why.contains("without P1"),
        "{why}"
    );
    let [fix] = &m.repairs[..] else {
        panic!("one repair: {:?}", m.repairs);
    };
    assert_eq!(fix.outcome, "no-allocation");
    assert!(fix.allocation.is_empty());
    // Every elementary node has a record; the scans were never done, and say why.
    let mut nodes: Vec<&str> = m.executed.iter().map(|e| e.node.as_str()).collect();
    nodes.sort();
    assert_eq!(nodes, ["tau2", "tau3", "tau4"]);
    for e in m.executed.iter().filter(|e| e.action == "scan") {
        assert_ne!(e.status, "done", "{e:?}");
        assert!(e.reason.is_some(), "{e:?}");
    }
    for c in check_trace(&trace) {
        assert!(c.is_ok(), "{c}");
    }
}

#[actix::test]
async fn a_lost_platform_is_noticed_by_its_lease_and_the_mission_fails_cleanly() {
    let loaded = load("data/scenarios/victim_search_6_2.json");
    let (r, trace) = execute_with(&loaded, &["lose:P1@10"], false).await;
    let m = r.mission.as_ref().expect("a report, not a hang");
    assert!(!m.completed);
    let why = m.reason.as_deref().unwrap_or("");
    assert!(why.contains("P1 stopped answering"), "{why}");
    // P1 holds the root here (N0, N1, N3 on P1, as section 6.2.2 has it), so what P2 did
    // went down with it: no record of P1 says done, and the allocation is still reported.
    assert!(!m
        .executed
        .iter()
        .any(|e| e.platform == "P1" && e.status == "done"));
    assert!(r.allocated && !r.nodes.is_empty());
    for c in check_trace(&trace) {
        assert!(c.is_ok(), "{c}");
    }
}

#[actix::test]
async fn execution_requests_that_cannot_be_served_are_refused_with_the_reason() {
    let loaded = load("data/scenarios/victim_search_6_2.json");
    let (p, _) = team("exec-bad", &loaded, Vec::new(), false);
    let to = rade_acl::AgentId::new(p.full_name("P1-interface"));
    for (text, why) in [
        (
            "(start-node :mission \"nope\" :node tau0 :at 0 :within 100)",
            "no mission nope",
        ),
        ("(start-node :mission \"m\" :node tau0)", ":at"),
        (
            "(start-node :mission \"m\" :node tau0 :at 0 :realtime -2)",
            ":realtime",
        ),
        ("(execute-tst :mission \"m\" :tst \"t0(\")", "the sub-TST"),
        ("(fly-away)", "fly-away"),
    ] {
        let act = rade_acl::content::terms(text).expect("parses").remove(0);
        let msg = rade_acl::AclMessage::new(rade_acl::Performative::Request)
            .with_receiver(to.clone())
            .with_protocol("fipa-request")
            .with_language(rade_acl::content::SL0)
            .with_ontology(rade_ontology::execution::EXECUTION_ONTOLOGY)
            .with_content(rade_acl::content::content_of([rade_acl::content::action(
                &to, act,
            )]));
        let a = p
            .request(msg, Duration::from_secs(5))
            .await
            .expect("an answer");
        assert_eq!(
            a.performative,
            rade_acl::Performative::Refuse,
            "{text}: {}",
            a.to_fipa_string()
        );
        let reason = a.content.unwrap_or_default();
        assert!(reason.contains(why), "{text}: {reason}");
    }
    p.shutdown();
}

#[actix::test]
async fn a_second_mission_on_the_same_team_is_allocated_around_the_first() {
    let loaded = load("data/scenarios/victim_search_6_2.json");
    let (p, op) = team("exec-two", &loaded, Vec::new(), false);
    common::registered(&p, rade_tst::PlatformModel::platforms(&loaded)).await;
    let mut req = AllocateRequest::new(rade_tst::print(&loaded.tst));
    req.strategy = Some(AuctionStrategy::MarginalCost);
    req.execute = true;
    let (first, _) = common::ask(&p, &op, &req, Duration::from_secs(30)).await;
    assert!(
        first.mission.as_ref().is_some_and(|m| m.completed),
        "{first:?}"
    );
    // The same TST again, a new mission: the platforms published where they are and
    // when they are free, and the search plans around it.
    let (second, _) = common::ask(&p, &op, &req, Duration::from_secs(30)).await;
    let m = second.mission.as_ref().expect("executed");
    assert!(m.completed, "{m:?}");
    assert_ne!(Some(&m.id), first.mission.as_ref().map(|m| &m.id));
    assert_eq!(
        second.check_rejections, 0,
        "the delegator knew the bookings"
    );
    // Its nodes have the first mission's names: bookings are the mission's, so the
    // first allocation offered is taken.
    assert_eq!(second.delegations, 1, "{second:?}");
    for e in second.nodes.iter().filter(|e| {
        loaded
            .tst
            .walk()
            .iter()
            .any(|n| n.name == e.node && n.is_leaf())
    }) {
        let busy = first
            .nodes
            .iter()
            .filter(|f| f.platform == e.platform)
            .map(|f| f.end)
            .max()
            .unwrap_or(0);
        assert!(
            e.start >= busy,
            "{} on {} at {} before {busy}",
            e.node,
            e.platform,
            e.start
        );
    }
    assert!(second.makespan > first.makespan);
    p.shutdown();
}

#[actix::test]
async fn a_loop_runs_three_iterations_decided_by_query_if_answers() {
    let loaded = load("../tests/data/scenarios/victim_loop.json");
    let (r, trace) = execute_asking(&loaded, "(more-areas)", &[true, true, true, false]).await;
    let m = r.mission.as_ref().expect("a report");
    assert!(m.completed, "{m:#?}");
    // Four questions: three yes (one iteration each), then no.
    let answers: Vec<(bool, Option<u32>)> = m
        .expansions
        .iter()
        .map(|e| (e.holds, e.iteration))
        .collect();
    assert_eq!(
        answers,
        [
            (true, Some(1)),
            (true, Some(2)),
            (true, Some(3)),
            (false, Some(4))
        ]
    );
    assert_eq!(m.expansions[0].node, "tau1");
    assert!(m.expansions[1..].iter().all(|e| e.node == "tau1_more"));
    // Each iteration is asked for after the one before it ended, and runs after it.
    let mut rows: Vec<_> = m.executed.iter().collect();
    rows.sort_by_key(|e| e.actual_start);
    let names: Vec<&str> = rows.iter().map(|e| e.node.as_str()).collect();
    assert_eq!(names, ["sweep_1", "sweep_2", "sweep_3", "tau4"]);
    for w in rows.windows(2) {
        assert!(w[0].actual_end <= w[1].actual_start, "{w:?}");
    }
    for (e, x) in rows.iter().zip(&m.expansions[1..]) {
        assert_eq!(e.actual_end, Some(x.at), "asked once {} ended", e.node);
    }
    assert!(m.executed.iter().all(|e| e.status == "done"));
    // The allocation reported holds every stage's nodes.
    for n in ["sweep_1", "sweep_2", "sweep_3", "tau4"] {
        assert!(r.nodes.iter().any(|e| e.node == n), "{n}: {:?}", r.nodes);
    }
    // The questions were FIPA query-ifs, every conversation conforms.
    let asked = trace
        .iter()
        .filter(|m| m.performative == rade_acl::Performative::QueryIf)
        .count();
    assert_eq!(asked, 4);
    for c in check_trace(&trace) {
        assert!(c.is_ok(), "{c}");
    }
}

#[actix::test]
async fn a_select_takes_the_branch_its_condition_chooses() {
    let loaded = load("../tests/data/scenarios/victim_select.json");
    for (holds, branch, action) in [(true, "help", "flyto"), (false, "more", "scan")] {
        let (r, trace) = execute_asking(&loaded, "(victim-found)", &[holds]).await;
        let m = r.mission.as_ref().expect("a report");
        assert!(m.completed, "{m:#?}");
        let mut names: Vec<&str> = m.executed.iter().map(|e| e.node.as_str()).collect();
        names.sort();
        let mut want = ["tau1", branch];
        want.sort();
        assert_eq!(names, want);
        let e = m.executed.iter().find(|e| e.node == branch).expect("ran");
        assert_eq!(e.action, action);
        let tau1 = m.executed.iter().find(|e| e.node == "tau1").expect("ran");
        assert!(
            tau1.actual_end <= e.actual_start,
            "the branch follows the scan"
        );
        assert_eq!(m.expansions.len(), 1);
        assert_eq!(
            (m.expansions[0].holds, m.expansions[0].iteration),
            (holds, None)
        );
        for c in check_trace(&trace) {
            assert!(c.is_ok(), "{c}");
        }
    }
}

#[actix::test]
async fn a_condition_nobody_answers_fails_the_mission_with_the_reason() {
    let loaded = load("../tests/data/scenarios/victim_loop.json");
    // Two answers scripted, a third question: the agent fails it.
    let (r, _) = execute_asking(&loaded, "(more-areas)", &[true, true]).await;
    let m = r.mission.as_ref().expect("a report");
    assert!(!m.completed);
    let why = m.reason.as_deref().unwrap_or("");
    assert!(
        why.contains("tau1_more") && why.contains("no answer is scripted"),
        "{why}"
    );
    let done: Vec<&str> = m
        .executed
        .iter()
        .filter(|e| e.status == "done")
        .map(|e| e.node.as_str())
        .collect();
    assert_eq!(done, ["sweep_1", "sweep_2"]);
    // Without :execute the loop cannot be expanded: refused with the reason.
    let (p, op) = team("exec-noexec", &loaded, Vec::new(), false);
    common::registered(&p, rade_tst::PlatformModel::platforms(&loaded)).await;
    let req = AllocateRequest::new(rade_tst::print(&loaded.tst));
    let msg = rade_ontology::resource::request(&op, req.to_act());
    let a = p
        .request(msg, Duration::from_secs(5))
        .await
        .expect("an answer");
    assert_eq!(a.performative, rade_acl::Performative::Refuse);
    assert!(a.content.unwrap_or_default().contains(":execute true"));
    p.shutdown();
}

#[actix::test]
async fn the_operator_aborts_a_running_mission_and_the_report_says_what_was_done() {
    let loaded = load("data/scenarios/victim_search_6_2.json");
    let (p, op) = team("exec-abort", &loaded, Vec::new(), true);
    common::registered(&p, rade_tst::PlatformModel::platforms(&loaded)).await;
    let mut req = AllocateRequest::new(rade_tst::print(&loaded.tst));
    req.strategy = Some(AuctionStrategy::MarginalCost);
    req.steer = false;
    req.execute = true;
    // Against the wall clock: 1275 time steps at 500 a second, about 2.5 s.
    req.realtime = Some(500.0);
    req.mission = Some("victims-1".into());
    let running = {
        let p = p.clone();
        let op = op.clone();
        let req = req.clone();
        actix::spawn(async move { common::ask(&p, &op, &req, Duration::from_secs(30)).await })
    };
    // The event itself, not a sleep that a loaded machine outlasts: the mission runs once
    // the execution agents are handed their tasks (a loaded machine that allocates slowly
    // then still aborts a running mission, and the flight home, 2 s of wall time later,
    // has not begun).
    let deadline = std::time::Instant::now() + Duration::from_secs(20);
    while !p
        .trace()
        .iter()
        .any(|e| e.msg.ontology.as_deref() == Some(rade_ontology::execution::EXECUTION_ONTOLOGY))
    {
        assert!(
            std::time::Instant::now() < deadline,
            "the mission did not start within 20 s"
        );
        actix::clock::sleep(Duration::from_millis(5)).await;
    }
    let abort = |mission: &str| {
        rade_ontology::resource::request(
            &op,
            rade_ontology::delegation::operator_abort_act(mission, "weather"),
        )
    };
    let a = p
        .request(abort("victims-1"), Duration::from_secs(5))
        .await
        .expect("an answer");
    assert_eq!(a.performative, rade_acl::Performative::Inform, "{a:?}");
    let (r, _) = running.await.expect("the request ends");
    let m = r.mission.as_ref().expect("a report");
    assert_eq!(m.id, "victims-1");
    assert!(!m.completed);
    let why = m.reason.as_deref().unwrap_or("");
    assert!(why.contains("aborted by the operator: weather"), "{why}");
    assert!(m.repairs.is_empty(), "an abort is not repaired");
    // Half way through: some scans done, the flight home not.
    let status = |n: &str| {
        m.executed
            .iter()
            .find(|e| e.node == n)
            .map(|e| e.status.clone())
    };
    assert_eq!(status("tau4").as_deref(), Some("not-started"), "{m:#?}");
    assert_eq!(m.executed.len(), 3, "{m:#?}");
    // A mission that is not running is refused with the reason.
    let a = p
        .request(abort("victims-2"), Duration::from_secs(5))
        .await
        .expect("an answer");
    assert_eq!(a.performative, rade_acl::Performative::Refuse);
    assert!(a
        .content
        .unwrap_or_default()
        .contains("no mission victims-2"));
    let trace: Vec<AclMessage> = p.trace().into_iter().map(|e| e.msg).collect();
    for c in check_trace(&trace) {
        assert!(c.is_ok(), "{c}");
    }
    p.shutdown();
}
