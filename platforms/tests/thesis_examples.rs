//! The thesis's worked examples, replayed.
//!
//! The thesis tells them as narratives over the TST of Figure 3.1 (`tau0` = sequence of
//! `tau1` = concurrent scans `tau2` of AreaA and `tau3` of AreaB, then `tau4` = flyto
//! Dest4), without numbers. The scenario files under `data/scenarios/` give numbers for
//! which the narrative happens (positions, speeds, scan coverage, a bound; derived in the
//! files' own terms, see the comments below), and these tests check that AllocateTST takes
//! exactly the narrated steps, alone and run by agents whose every conversation conforms.
//!
//! * Figures 4.5-4.6 (section 4.5.1, chronological backtracking): the delegator's auction
//!   puts `P1` first for `tau0`; `tau0`-`tau3` go to `P1` (Figure 4.5); `tau4` fits neither
//!   `P1` nor `P0` within the bound; backtracking to `tau3` and its next candidate `P0`
//!   makes `tau4` fit (Figure 4.6).
//! * Section 5.4.9 (backjumping by Search Upwards / Search Downwards): `P0` has `tau0`,
//!   `tau1`, `tau3` and `P1` has `tau2`; `tau4` fits no candidate. Disconnecting the left
//!   branch (`tau1`) lets it fit; reconnecting and disconnecting the sub-branches in reverse
//!   order, `tau3` has no effect and `tau2` does: the backjump point is `tau2`, whose next
//!   candidate `P0` is consistent, then `tau3` goes to `P1` and `tau4` to `P0`.
//! * Section 4.5's example distributed by who is in charge (`figures_4_5_4_6_in_charge.json`,
//!   the same numbers with `tau1` pre-assigned to `P0`, which the thesis does not do: it
//!   makes a second allocator, so that backtracking becomes an activation message): the operator allocates `tau0` to
//!   `P1`, which is then in charge of it and allocates the rest; `tau1` goes to `P0`, in
//!   charge of the scans; `tau4` fits nowhere within the bound, the failure depends on
//!   `tau3`, so `P1` sends `P0` an activation message, and `P0`'s next candidate for `tau3`
//!   makes `tau4` fit: the allocation of Figure 4.6, found by three allocators over ACL.
//! * Section 5.4's message sequence: capability lookup in the DF, the auction, then the
//!   Delegation Protocol's cfp, propose, accept-proposal and inform.
//! * Section 6.2.2 (`victim_search_6_2.json`): N0, N1 and N3 on P1, N2 and N4 on P2, the
//!   auctions' orders as narrated.
//! * Every shipped scenario (these two, Figure 3.1, and chapter 6's victim search and
//!   communication relay missions) allocates alike alone and by agents.

use std::sync::Arc;
use std::time::Duration;

use rade_acl::protocol::monitor::check_trace;
use rade_acl::{content, AclMessage, Performative as P};
use rade_agents::interface::approve_all;
use rade_agents::team::spawn_team;
use rade_allocate::{AuctionStrategy, Backtracking, Outcome, Prune, Search, Settings};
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
    // Goal nodes (the relay-chain scenario) are planned first, as `rade` does.
    Scenario::load_planned(&text).expect("loads")
}

/// The steps one search takes, as `rade allocate --explain` prints them.
fn steps(loaded: &Loaded, backtracking: Backtracking) -> (Vec<String>, Outcome) {
    let (steps, outcome, _) = steps_with(loaded, backtracking, Prune::All);
    (steps, outcome)
}

/// [`steps`] with `prune`, and the search's counters.
fn steps_with(
    loaded: &Loaded,
    backtracking: Backtracking,
    prune: Prune,
) -> (Vec<String>, Outcome, rade_allocate::Counters) {
    let tst = loaded.tst.clone();
    let mut s = Search::new(
        loaded,
        &tst,
        Settings {
            strategy: AuctionStrategy::MarginalCost,
            backtracking,
            bound: loaded.scenario.bound,
            // The thesis tries candidates in bid order.
            steer: false,
            prune,
            ..Default::default()
        },
    )
    .expect("searchable");
    s.record();
    let o = s.run();
    (
        s.events().iter().map(|e| e.to_string()).collect(),
        o,
        s.counters,
    )
}

/// Each node with the id of its platform in the scenario file.
fn on_platforms(loaded: &Loaded, nodes: &[rade_allocate::Allocated]) -> Vec<(String, String)> {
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

fn pairs(v: &[(&str, &str)]) -> Vec<(String, String)> {
    v.iter()
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .collect()
}

fn platforms(o: &Outcome) -> Vec<(String, String)> {
    let Outcome::Allocated { nodes, .. } = o else {
        panic!("allocated: {o:?}");
    };
    nodes
        .iter()
        .map(|n| (n.node.clone(), ["P", &n.platform.to_string()].concat()))
        .collect()
}

#[test]
fn figures_4_5_and_4_6_chronological_backtracking() {
    // P1 is listed first, so it wins the tie of the composite nodes' bids (as the thesis
    // assumes for tau0). P1 starts at AreaA and scans it in 5. For AreaB its marginal cost
    // (travel 6 + scan 5 = 11, ending at 16) beats P0's (travel 10 + scan 5 = 15), so it
    // takes tau3 too; then tau1 ends at 16 and neither P1 (from AreaB, 16 more) nor P0
    // (from its start, 19 more) reaches Dest4 by the bound 30. With tau3 on P0 (ending at
    // 15), P0 from AreaB would need 16, but P1 flies from AreaA in 10: done by 25.
    let loaded = load("figures_4_5_4_6.json");
    let (steps, outcome) = steps(&loaded, Backtracking::Chronological);
    let want = [
        "auction tau0: P1 P0",
        "allocate tau0 to P1",
        "auction tau1: P1 P0",
        "allocate tau1 to P1",
        "auction tau2: P1 P0",
        "allocate tau2 to P1",
        "auction tau3: P1 P0",
        "allocate tau3 to P1",
        // Figure 4.5: tau0-tau3 on P1, tau4 remains.
        "auction tau4: P1 P0",
        "reject tau4 on P1: inconsistent",
        "reject tau4 on P0: inconsistent",
        "no candidate fits tau4: back to tau3",
        "undo tau3 on P1",
        "allocate tau3 to P0",
        "auction tau4: P0 P1",
        "reject tau4 on P0: inconsistent",
        "allocate tau4 to P1",
    ];
    assert_eq!(steps, want);
    let Outcome::Allocated { nodes, makespan } = &outcome else {
        panic!("allocated");
    };
    assert!(*makespan <= 30);
    // Figure 4.6: the complete allocation after backtracking (platform indices follow the
    // file's order: 0 is P1, 1 is P0).
    assert_eq!(
        on_platforms(&loaded, nodes),
        pairs(&[
            ("tau0", "P1"),
            ("tau1", "P1"),
            ("tau2", "P1"),
            ("tau3", "P0"),
            ("tau4", "P1")
        ])
    );
}

#[test]
fn section_5_4_9_backjumping_walk_through() {
    // P0 flies ten times as fast as P1 and scans twice as fast; P0 starts far east, P1 at
    // AreaB. P1 wins AreaA (102 against P0's 104), P0 wins AreaB (102 against P1's 118 from
    // AreaA), and Dest4, just west of AreaA, is out of reach by the bound 108 for both.
    // With tau3 alone disconnected nothing changes: tau2 on P1 still ends at 102, and from
    // wherever P0 or P1 could be, Dest4 is at least 12 away. With tau2 disconnected too,
    // P0 could have scanned AreaA and fly on to Dest4 in 2. So the backjump goes to tau2:
    // P0 scans AreaA (ending at 104), P1 AreaB (at 18), and P0 reaches Dest4 at 106.
    let loaded = load("section_5_4_9.json");
    let (taken, outcome) = steps(&loaded, Backtracking::SearchUpDown);
    let want = [
        "auction tau0: P0 P1",
        "allocate tau0 to P0",
        "auction tau1: P0 P1",
        "allocate tau1 to P0",
        "auction tau2: P1 P0",
        "allocate tau2 to P1",
        "auction tau3: P0 P1",
        "allocate tau3 to P0",
        "auction tau4: P0 P1",
        "reject tau4 on P0: inconsistent",
        "reject tau4 on P1: inconsistent",
        // Search Upwards: the failure point allocator tries tau4 as it stands, then with the
        // left branch (tau1 and below) disconnected.
        "test tau4 with [] disconnected: does not fit",
        "test tau4 with [tau1 tau2 tau3] disconnected: fits",
        // Search Downwards: the branch tau1, then its sub-branches in reverse order.
        "test tau4 with [tau1 tau2 tau3] disconnected: fits",
        "test tau4 with [tau3] disconnected: does not fit",
        "test tau4 with [tau2 tau3] disconnected: fits",
        "no candidate fits tau4: back to tau2",
        "undo tau3 on P0",
        "undo tau2 on P1",
        // tau2's next candidate, P0, itself.
        "allocate tau2 to P0",
        "auction tau3: P1 P0",
        "allocate tau3 to P1",
        "auction tau4: P0 P1",
        "allocate tau4 to P0",
    ];
    assert_eq!(taken, want);
    assert_eq!(
        platforms(&outcome),
        [
            ("tau0".to_string(), "P0".to_string()),
            ("tau1".into(), "P0".into()),
            ("tau2".into(), "P0".into()),
            ("tau3".into(), "P1".into()),
            ("tau4".into(), "P0".into()),
        ]
    );
    // Chronological backtracking reaches the same allocation, but only after trying tau3 on
    // P1 first: the backjump skipped that.
    let (chrono, same) = steps(&loaded, Backtracking::Chronological);
    assert!(chrono.contains(&"reject tau3 on P1: inconsistent".to_string()));
    assert_eq!(platforms(&same), platforms(&outcome));
}

#[test]
fn section_5_4_9_conflict_directed_backjumping_jumps_too() {
    // The same failure, explained: tau4 is rejected on P0 by the cycle "tau2 on P1 ends at
    // 102, tau1 ends after it, tau4 flies 12 after tau3, the bound is 108". tau4's 12
    // depends on P0's previous task (tau3), but from anywhere P0 could be Dest4 is at
    // least 12 away, so the rejection holds whatever tau3 does; on P1 it depends on tau2.
    // The conflict set is tau2 (and above), and the search jumps over tau3 to it, without
    // trying tau3 on P1 — with every pruning and with none (the thesis's search).
    let loaded = load("section_5_4_9.json");
    for prune in Prune::ALL {
        let run = |backtracking| steps_with(&loaded, backtracking, prune);
        let (steps, outcome, counters) = run(Backtracking::Backjumping);
        assert!(
            steps.contains(&"no candidate fits tau4: back to tau2".to_string()),
            "{prune:?}: {steps:#?}"
        );
        assert!(!steps.contains(&"reject tau3 on P1: inconsistent".to_string()));
        assert_eq!(counters.backjumps, 1, "{prune:?}");
        let (chrono, same, c) = run(Backtracking::Chronological);
        assert!(chrono.contains(&"no candidate fits tau4: back to tau3".to_string()));
        assert_eq!((c.backjumps, c.tries), (0, counters.tries + 1), "{prune:?}");
        assert_eq!(platforms(&same), platforms(&outcome));
    }
}

/// Runs a scenario by agents: every platform's four agents, an operator station `OP`.
/// Each node of an agents' allocation with its platform's id.
fn entry_platforms(r: &AllocationResult) -> Vec<(String, String)> {
    r.nodes
        .iter()
        .map(|e| (e.node.clone(), e.platform.clone()))
        .collect()
}

async fn by_agents(loaded: &Loaded, backtracking: Backtracking) -> (Platform, AllocationResult) {
    let p = Platform::start(PlatformConfig::named("thesis").sniffing());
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
    let mut req = AllocateRequest::new(rade_tst::print(&loaded.tst));
    req.strategy = Some(AuctionStrategy::MarginalCost);
    req.steer = false;
    req.backtracking = backtracking;
    req.bound = loaded.scenario.bound;
    let (r, _) = common::ask(&p, &op, &req, Duration::from_secs(10)).await;
    (p, r)
}

fn head(m: &AclMessage) -> Option<String> {
    content::read_request(m.content.as_deref().unwrap_or(""))
        .ok()
        .and_then(|(_, act)| act.frame().map(|f| f.head.to_string()))
}

#[actix::test]
async fn the_examples_replay_by_agents_with_section_5_4s_message_sequence() {
    for (file, backtracking) in [
        ("figures_4_5_4_6.json", Backtracking::Chronological),
        ("section_5_4_9.json", Backtracking::SearchUpDown),
    ] {
        let loaded = load(file);
        let (_, alone) = steps(&loaded, backtracking);
        let (p, r) = by_agents(&loaded, backtracking).await;
        assert!(r.allocated, "{file}: {r:?}");
        let by_agents = entry_platforms(&r);
        let Outcome::Allocated { nodes, .. } = &alone else {
            panic!("allocated");
        };
        let want: Vec<(String, String)> = nodes
            .iter()
            .map(|n| {
                (
                    n.node.clone(),
                    loaded.scenario.platforms[n.platform].id.clone(),
                )
            })
            .collect();
        assert_eq!(
            by_agents, want,
            "{file}: the agents allocate as the search alone"
        );

        let trace: Vec<AclMessage> = p.trace().into_iter().map(|e| e.msg).collect();
        for c in check_trace(&trace) {
            assert!(c.is_ok(), "{file}: {c}");
        }
        // Section 5.4: capability lookup, auction, cfp, propose, accept (and inform).
        let op = names::delegation("OP");
        let first = |what: &dyn Fn(&AclMessage) -> bool| trace.iter().position(what);
        let lookup = first(&|m| {
            m.sender_name().starts_with(&op)
                && m.receivers.iter().any(|r| r.name.starts_with("df@"))
                && head(m).as_deref() == Some("search")
        })
        .expect("a capability lookup");
        let bid = first(&|m| m.sender_name().starts_with(&op) && head(m).as_deref() == Some("bid"))
            .expect("an auction");
        let cfp = first(&|m| m.performative == P::Cfp && m.sender_name().starts_with(&op))
            .expect("a cfp");
        let propose = first(&|m| {
            m.performative == P::Propose && m.receivers.iter().any(|r| r.name.starts_with(&op))
        })
        .expect("a proposal");
        let accept =
            first(&|m| m.performative == P::AcceptProposal && m.sender_name().starts_with(&op))
                .expect("an acceptance");
        let inform = trace
            .iter()
            .enumerate()
            .skip(accept)
            .find(|(_, m)| {
                m.performative == P::Inform
                    && m.protocol.as_deref() == Some("fipa-contract-net")
                    && m.receivers.iter().any(|r| r.name.starts_with(&op))
            })
            .map(|(i, _)| i)
            .expect("the result");
        assert!(
            lookup < bid && bid < cfp && cfp < propose && propose < accept && accept < inform,
            "{file}: {lookup} {bid} {cfp} {propose} {accept} {inform}"
        );
        // The root's platform got the cfp through its interface.
        let root = &r.nodes[0].platform;
        assert!(trace[cfp]
            .receivers
            .iter()
            .any(|a| a.name.starts_with(&names::interface(root))));
        p.shutdown();
    }
}

#[actix::test]
async fn section_4_5s_example_distributed_with_an_activation_message() {
    let loaded = load("figures_4_5_4_6_in_charge.json");
    let (_, alone) = steps(&loaded, Backtracking::Backjumping);
    let Outcome::Allocated { nodes, .. } = &alone else {
        panic!("allocates")
    };
    let want = on_platforms(&loaded, nodes);
    // Figure 4.6's allocation: the scan of AreaB moved to P0, the flight on P1.
    assert_eq!(
        want,
        pairs(&[
            ("tau0", "P1"),
            ("tau1", "P0"),
            ("tau2", "P1"),
            ("tau3", "P0"),
            ("tau4", "P1")
        ])
    );
    let (p, r) = by_agents(&loaded, Backtracking::Backjumping).await;
    assert_eq!(entry_platforms(&r), want);
    // tau0's subtree to P1, tau1's to P0, and one activation of P0 by P1.
    assert_eq!(r.counters.subtree_delegations, 2, "{r:?}");
    assert_eq!(r.counters.activations, 1, "{r:?}");
    let trace: Vec<AclMessage> = p.trace().into_iter().map(|e| e.msg).collect();
    let asks = |head_is: &str, from: &str, to: &str| {
        trace.iter().any(|m| {
            m.performative == P::Request
                && head(m).as_deref() == Some(head_is)
                && m.sender_name().starts_with(&names::delegation(from))
                && m.receivers
                    .iter()
                    .any(|a| a.name.starts_with(&names::interface(to)))
        })
    };
    assert!(asks("allocate-subtree", "OP", "P1"), "the operator asks P1");
    assert!(asks("allocate-subtree", "P1", "P0"), "P1 asks P0 for tau1");
    assert!(asks("activate", "P1", "P0"), "P1 activates P0");
    for c in check_trace(&trace) {
        assert!(c.is_ok(), "{c}");
    }
    p.shutdown();
}

#[actix::test]
async fn every_shipped_scenario_allocates_alone_and_by_agents_alike() {
    // Chapter 6's missions (victim search with scan and flyto, a communication relay with
    // survey, send-data and relay) and the worked examples.
    let dir = format!("{}/data/scenarios", env!("CARGO_MANIFEST_DIR"));
    let mut files: Vec<String> = std::fs::read_dir(&dir)
        .expect("scenario directory")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".json"))
        // A platform there keeps a booking to itself, which the search alone cannot see and
        // the agents' DisCSP check refuses: they differ by design (tests/discsp_check.rs).
        .filter(|n| n != "private_bookings.json")
        .collect();
    files.sort();
    assert!(files.len() >= 5, "{files:?}");
    for file in files {
        let loaded = load(&file);
        let (_, alone) = steps(&loaded, Backtracking::Backjumping);
        let Outcome::Allocated { nodes, makespan } = &alone else {
            panic!("{file}: allocates");
        };
        if let Some(b) = loaded.scenario.bound {
            assert!(*makespan <= b, "{file}");
        }
        let (p, r) = by_agents(&loaded, Backtracking::Backjumping).await;
        let want: Vec<(String, String, i64, i64)> = nodes
            .iter()
            .map(|n| {
                (
                    n.node.clone(),
                    loaded.scenario.platforms[n.platform].id.clone(),
                    n.start,
                    n.end,
                )
            })
            .collect();
        let got: Vec<(String, String, i64, i64)> = r
            .nodes
            .iter()
            .map(|e| (e.node.clone(), e.platform.clone(), e.start, e.end))
            .collect();
        assert_eq!(got, want, "{file}");
        let trace: Vec<AclMessage> = p.trace().into_iter().map(|e| e.msg).collect();
        for c in check_trace(&trace) {
            assert!(c.is_ok(), "{file}: {c}");
        }
        p.shutdown();
    }
}

/// Section 6.2.2: the victim search is allocated as the thesis narrates it. The composite
/// nodes N0 and N1 cost every platform the same, and P1 takes them; the auction for N2 (the
/// first scan) is won by P2, for N3 (the second scan) by P1, and N4 (the flight back to the
/// operator) is delegated to P2. The scenario's positions and speeds are chosen so that the
/// marginal-cost bids come out in that order (the thesis gives no numbers).
#[actix::test]
async fn section_6_2s_victim_search_allocation_alone_and_by_agents() {
    let loaded = load("victim_search_6_2.json");
    let want = pairs(&[
        ("tau0", "P1"),
        ("tau1", "P1"),
        ("tau2", "P2"),
        ("tau3", "P1"),
        ("tau4", "P2"),
    ]);
    let (steps, o) = steps(&loaded, Backtracking::Chronological);
    let Outcome::Allocated { nodes, .. } = &o else {
        panic!("allocated: {o:?}");
    };
    assert_eq!(on_platforms(&loaded, nodes), want, "{steps:?}");
    assert!(
        steps.contains(&"auction tau2: P2 P1".to_string()),
        "{steps:?}"
    );
    assert!(
        steps.contains(&"auction tau3: P1 P2".to_string()),
        "{steps:?}"
    );
    let (p, r) = by_agents(&loaded, Backtracking::Chronological).await;
    assert!(r.allocated, "{r:?}");
    assert_eq!(entry_platforms(&r), want);
    common::conforms(&p);
    p.shutdown();
}
