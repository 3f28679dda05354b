//! Section 5.4.9's backjumping protocol, replayed on the section's own example with the
//! failure point allocator and the backjump point on different platforms.
//!
//! The thesis's example (`section_5_4_9.json`) has every node the search revisits on `P0`
//! (`P0` is in charge of `tau0`, runs Search Upwards/Downwards itself and is the failure
//! point allocator), so its protocol carries no message there. Two variants put a level on
//! `P1`, with the same numbers (positions, speeds, bound 108), so that the same questions
//! cross platforms:
//!
//! * `section_5_4_9_downwards.json` (`tau1.P = P1`): `P1` is in charge of the scans. `tau4`
//!   fails on `P0`, the failure point allocator; Search Upwards (on `P0`) finds that
//!   disconnecting `tau1` lets it fit; Search Downwards locates the point in `tau1`'s branch,
//!   which `P1` is in charge of, so `P0` asks `P1` to search downwards there; `P1` asks `P0`
//!   twice (`tau3` disconnected: allocation failed; `tau3` and `tau2`: allocation
//!   succeeded) and answers that the backjump point is `tau2`; `P0` then activates `P1`'s
//!   subtree search, which moves `tau2` to `P0`.
//! * `section_5_4_9_upwards.json` (`tau4` under a sequence `tau5` with `tau5.P = P1`): `tau4`
//!   fails on `P1`, the failure point allocator, whose only level has nothing to
//!   disconnect, so it reports the failure point to `P0` (allocation failed, with the
//!   failure point); `P0` runs Search Upwards and Downwards over its own levels, each
//!   question an activation of `P1` (four: `tau1`'s branch fits, and fits again as Search
//!   Downwards' first test, `tau3` alone does not, `tau3` and `tau2` do), and jumps back to
//!   `tau2` itself.
//!
//! Both end in the allocation the thesis narrates (`tau2` on `P0`, `tau3` on `P1`, `tau4` on
//! `P0`), the same as one search alone; every conversation passes the protocol monitor.

use std::collections::HashMap;
use std::sync::Arc;
use std::time::Duration;

use rade_acl::protocol::monitor::check_trace;
use rade_acl::{content, AclMessage, Performative as P};
use rade_agents::interface::approve_all;
use rade_agents::team::spawn_team;
use rade_allocate::{AuctionStrategy, Backtracking, Outcome, Search, Settings, Step};
use rade_ontology::{names, AllocateRequest, AllocationResult};
use rade_platforms::scenario::{Loaded, Scenario};
use rade_runtime::{Platform, PlatformConfig};

mod common;

fn load(file: &str) -> Loaded {
    let text = std::fs::read_to_string(format!(
        "{}/data/scenarios/{file}",
        env!("CARGO_MANIFEST_DIR")
    ))
    .expect("fixture");
    Scenario::load(&text).expect("loads")
}

fn settings(loaded: &Loaded) -> Settings {
    Settings {
        strategy: AuctionStrategy::MarginalCost,
        backtracking: Backtracking::SearchUpDown,
        bound: loaded.scenario.bound,
        steer: false,
        ..Default::default()
    }
}

/// Each node with its platform's id.
fn on_platforms(loaded: &Loaded, o: &Outcome) -> Vec<(String, String)> {
    let Outcome::Allocated { nodes, .. } = o else {
        panic!("allocated: {o:?}");
    };
    nodes
        .iter()
        .map(|n| {
            (
                n.node.clone(),
                loaded.scenario.platforms[n.platform].id.clone(),
            )
        })
        .collect()
}

const NARRATED: [(&str, &str); 3] = [("tau2", "P0"), ("tau3", "P1"), ("tau4", "P0")];

fn has_narrated(alloc: &[(String, String)]) -> bool {
    NARRATED
        .iter()
        .all(|(n, p)| alloc.iter().any(|(a, b)| a == n && b == p))
}

#[test]
fn distributed_in_one_thread_the_protocol_finds_the_searchs_own_backjump_point() {
    for (file, activations, downwards) in [
        ("section_5_4_9_downwards.json", 2, 1),
        ("section_5_4_9_upwards.json", 4, 0),
    ] {
        let loaded = load(file);
        let tst = loaded.tst.clone();
        let mut alone = Search::new(&loaded, &tst, settings(&loaded)).expect("searchable");
        let want = on_platforms(&loaded, &alone.run());
        assert!(has_narrated(&want), "{file}: {want:?}");

        // In charge, as the operator's search: every composite node is delegated and each
        // platform's search runs its levels, the questions passed between them.
        let mut s = Search::new(&loaded, &tst, settings(&loaded)).expect("searchable");
        s.in_charge(None);
        let got = on_platforms(&loaded, &s.run());
        assert_eq!(got, want, "{file}");
        let c = s.total_counters();
        assert_eq!(c.failure_point_activations, activations, "{file}: {c:?}");
        assert_eq!(c.downward_searches, downwards, "{file}: {c:?}");
    }
}

#[test]
fn a_search_not_paused_at_a_failure_point_answers_no_question() {
    let loaded = load("section_5_4_9_upwards.json");
    let tst = loaded.tst.clone();
    let mut s = Search::new(&loaded, &tst, settings(&loaded)).expect("searchable");
    assert_eq!(s.fits_for(4, &[]), None, "before it starts");
    let o = s.run();
    assert!(matches!(o, Outcome::Allocated { .. }));
    assert_eq!(s.fits_for(4, &[1, 2, 3]), None, "after it allocated");
    assert!(s.failure_point().is_none());
    // An answer to a question it never asked changes nothing.
    s.supply_fits(Some(true));
    s.supply_downwards(Some(2));
    assert!(matches!(s.step(), Step::Done(Outcome::Allocated { .. })));
}

async fn by_agents(loaded: &Loaded) -> (Platform, AllocationResult) {
    let p = Platform::start(PlatformConfig::named("backjump").sniffing());
    rade_df::start(&p).expect("df");
    let op = spawn_team(
        &p,
        Arc::new(loaded.clone()),
        Arc::new(rade_platforms::told::ScenarioKnowledge::new(loaded)),
        |_| approve_all(),
        "OP",
    )
    .expect("the agents start");
    common::registered(&p, rade_tst::PlatformModel::platforms(loaded)).await;
    let (r, _) = common::ask(&p, &op, &request_of(loaded), Duration::from_secs(10)).await;
    (p, r)
}

fn request_of(loaded: &Loaded) -> AllocateRequest {
    let mut req = AllocateRequest::new(rade_tst::print(&loaded.tst));
    req.strategy = Some(AuctionStrategy::MarginalCost);
    req.steer = false;
    req.backtracking = Backtracking::SearchUpDown;
    req.bound = loaded.scenario.bound;
    req
}

/// A request's act.
fn act(m: &AclMessage) -> Option<rade_acl::Expr> {
    content::read_request(m.content.as_deref().unwrap_or(""))
        .ok()
        .map(|(_, a)| a)
}

/// The value an `inform` answers with.
fn value(m: &AclMessage) -> Option<rade_acl::Expr> {
    let terms = content::terms(m.content.as_deref()?).ok()?;
    terms.first()?.as_list()?.last().cloned()
}

fn words(e: Option<&rade_acl::Expr>) -> Vec<String> {
    e.and_then(|e| e.as_list())
        .map(|l| {
            l.iter()
                .filter_map(|w| w.as_text().map(str::to_string))
                .collect()
        })
        .unwrap_or_default()
}

/// The protocol's requests in order: (from, to, head, a slot's words, the answer's head
/// and its `:node` if any).
fn protocol_requests(trace: &[AclMessage]) -> Vec<(String, String, String, Vec<String>, String)> {
    let answers: HashMap<String, &AclMessage> = trace
        .iter()
        .filter(|m| m.performative == P::Inform)
        .filter_map(|m| Some((m.conversation_id.clone()?, m)))
        .collect();
    let platform = |n: &str| names::platform_of(n).unwrap_or(n).to_string();
    trace
        .iter()
        .filter(|m| m.performative == P::Request)
        .filter_map(|m| {
            let a = act(m)?;
            let f = a.frame()?;
            let head = f.head.to_string();
            let slot = match head.as_str() {
                "activate-failure-point" | "search-downwards" => "disconnected",
                "activate" => "conflict",
                _ => return None,
            };
            // Only the first hop: the interface passes it on to its delegation agent.
            if !m.sender_name().contains("-delegation") {
                return None;
            }
            let answer = answers
                .get(m.conversation_id.as_deref()?)
                .and_then(|i| value(i))
                .map(|v| {
                    let f = v.frame().expect("an answer act");
                    let node = f
                        .slot("node")
                        .and_then(|n| n.as_text())
                        .map(|n| format!(" {n}"))
                        .unwrap_or_default();
                    format!("{}{node}", f.head)
                })
                .unwrap_or_default();
            Some((
                platform(m.sender_name()),
                platform(&m.receivers[0].name),
                head,
                words(f.slot(slot)),
                answer,
            ))
        })
        .collect()
}

fn row(
    from: &str,
    to: &str,
    head: &str,
    gone: &[&str],
    answer: &str,
) -> (String, String, String, Vec<String>, String) {
    (
        from.into(),
        to.into(),
        head.into(),
        gone.iter().map(|g| g.to_string()).collect(),
        answer.into(),
    )
}

#[actix::test]
async fn section_5_4_9s_example_replays_through_the_protocol_by_agents() {
    let downwards = vec![
        row("P0", "P1", "search-downwards", &[], "backjump-point tau2"),
        row(
            "P1",
            "P0",
            "activate-failure-point",
            &["tau3"],
            "allocation-failed",
        ),
        row(
            "P1",
            "P0",
            "activate-failure-point",
            &["tau3", "tau2"],
            "allocation-succeeded",
        ),
        // The point is in P1's part: its subtree search revises tau2.
        row("P0", "P1", "activate", &["tau2"], "allocation-succeeded"),
    ];
    let gone = ["tau1", "tau2", "tau3"];
    let upwards = vec![
        row(
            "P0",
            "P1",
            "activate-failure-point",
            &gone,
            "allocation-succeeded",
        ),
        row(
            "P0",
            "P1",
            "activate-failure-point",
            &gone,
            "allocation-succeeded",
        ),
        row(
            "P0",
            "P1",
            "activate-failure-point",
            &["tau3"],
            "allocation-failed",
        ),
        row(
            "P0",
            "P1",
            "activate-failure-point",
            &["tau3", "tau2"],
            "allocation-succeeded",
        ),
    ];
    for (file, want_requests) in [
        ("section_5_4_9_downwards.json", downwards),
        ("section_5_4_9_upwards.json", upwards),
    ] {
        let loaded = load(file);
        let tst = loaded.tst.clone();
        let mut alone = Search::new(&loaded, &tst, settings(&loaded)).expect("searchable");
        let want = on_platforms(&loaded, &alone.run());
        let (p, r) = by_agents(&loaded).await;
        assert!(r.allocated, "{file}: {r:?}");
        let got: Vec<(String, String)> = r
            .nodes
            .iter()
            .map(|e| (e.node.clone(), e.platform.clone()))
            .collect();
        assert_eq!(got, want, "{file}: the agents allocate as the search alone");
        let trace: Vec<AclMessage> = p.trace().into_iter().map(|e| e.msg).collect();
        for c in check_trace(&trace) {
            assert!(c.is_ok(), "{file}: {c}");
        }
        assert_eq!(protocol_requests(&trace), want_requests, "{file}");
        if file.contains("upwards") {
            // P1 reported the failure point to P0 in its answer to allocate-subtree.
            let reported = trace.iter().any(|m| {
                m.performative == P::Inform
                    && value(m).is_some_and(|v| {
                        v.frame().is_some_and(|f| {
                            f.is("allocation-failed")
                                && f.slot("failure-point").and_then(|n| n.as_text()) == Some("tau4")
                        })
                    })
            });
            assert!(reported, "{file}: the failure point was reported");
        }
        p.shutdown();
    }
}

#[actix::test]
async fn questions_a_platform_cannot_answer_are_refused_with_the_reason() {
    let loaded = load("section_5_4_9_upwards.json");
    let (p, r) = by_agents(&loaded).await;
    assert!(r.allocated);
    let to = rade_acl::AgentId::new(p.full_name(&names::delegation("P1")));
    let ask = |text: &str| {
        let act = content::terms(text).expect("parses").remove(0);
        AclMessage::new(P::Request)
            .with_receiver(to.clone())
            .with_protocol("fipa-request")
            .with_language(content::SL0)
            .with_ontology(rade_ontology::subtree::ALLOCATION_ONTOLOGY)
            .with_content(content::content_of([content::action(&to, act)]))
    };
    for (text, why) in [
        (
            "(activate-failure-point :handle 999 :failure-point tau4 :disconnected ())",
            "no allocation job 999",
        ),
        (
            "(activate-failure-point :handle 1 :disconnected ())",
            ":failure-point",
        ),
        // Kept subtree searches are released by now, or not the gateway's.
        (
            "(search-downwards :handle 1 :branch tau1 :failure-point tau4 :allocator P0 :allocator-handle 1 :disconnected ())",
            "subtree search 1",
        ),
    ] {
        let a = p
            .request(ask(text), Duration::from_secs(5))
            .await
            .expect("an answer");
        assert_eq!(a.performative, P::Refuse, "{text}: {}", a.to_fipa_string());
        let reason = a.content.unwrap_or_default();
        assert!(reason.contains(why), "{text}: {reason}");
    }
    // The agents go on working: the same mission again, on the same agent platform, is
    // searched to the end (the first one's bookings leave it no room within the bound).
    let op = rade_acl::AgentId::new(p.full_name(&names::delegation("OP")));
    let (again, _) = common::ask(&p, &op, &request_of(&loaded), Duration::from_secs(10)).await;
    assert!(!again.allocated && again.complete, "{again:?}");
    p.shutdown();
}
