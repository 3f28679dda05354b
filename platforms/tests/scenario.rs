//! Scenario files: the Figure 3.1 mission with two UAVs, pre-assigned platforms, compound
//! tasks, bounds, and clear errors for bad files.

use rade_allocate::{Outcome, Search, Settings};
use rade_platforms::scenario::Scenario;

fn fixture() -> String {
    std::fs::read_to_string(format!(
        "{}/data/scenarios/figure_3_1.json",
        env!("CARGO_MANIFEST_DIR")
    ))
    .expect("fixture")
}

fn allocate(text: &str, bound: Option<i64>) -> Outcome {
    let loaded = Scenario::load(text).expect("loads");
    let tst = loaded.tst.clone();
    match Search::new(
        &loaded,
        &tst,
        Settings {
            bound,
            ..Default::default()
        },
    ) {
        Ok(mut s) => s.run(),
        Err(_) => Outcome::Infeasible,
    }
}

fn platform_of(o: &Outcome, node: &str) -> usize {
    let Outcome::Allocated { nodes, .. } = o else {
        panic!("allocated: {o:?}")
    };
    nodes
        .iter()
        .find(|n| n.node == node)
        .expect("node")
        .platform
}

#[test]
fn the_figure_3_1_mission_allocates_with_durations_from_the_resource_models() {
    let o = allocate(&fixture(), None);
    let Outcome::Allocated { nodes, makespan } = &o else {
        panic!("{o:?}")
    };
    // P1 scans faster (coverage 20 at 15 m/s: 6000/300 = 20) and P0 needs 6000/100 = 60.
    let tau2 = nodes.iter().find(|n| n.node == "tau2").expect("tau2");
    let tau3 = nodes.iter().find(|n| n.node == "tau3").expect("tau3");
    let tau4 = nodes.iter().find(|n| n.node == "tau4").expect("tau4");
    assert!(
        tau4.start >= tau2.end.max(tau3.end),
        "flyto after both scans"
    );
    assert_eq!(*makespan, tau4.end);
    assert_eq!(platform_of(&o, "tau0"), 0, "composites need a coordinator");
    for n in nodes
        .iter()
        .filter(|n| n.node.starts_with("tau") && n.node != "tau0" && n.node != "tau1")
    {
        assert!(n.end > n.start, "{n:?}");
    }
}

#[test]
fn bounds_pre_assigned_platforms_and_compound_tasks_are_respected() {
    let free = allocate(&fixture(), None);
    let Outcome::Allocated { makespan, .. } = free else {
        panic!()
    };
    assert!(matches!(
        allocate(&fixture(), Some(makespan)),
        Outcome::Allocated { .. }
    ));
    assert_eq!(
        allocate(&fixture(), Some(makespan - 1)).clone(),
        allocate(&fixture(), Some(makespan - 1))
    );
    // The operator puts tau4 on P0.
    let text = fixture().replace(
        "flyto(TS4, TE4, Speed4, Dest4)",
        "flyto(TS4, TE4, Speed4, Dest4) where tau4.P = P0",
    );
    assert_eq!(platform_of(&allocate(&text, None), "tau4"), 0);
    // tau3 and tau4 form a compound task: one platform does both.
    let text = fixture().replace(
        "flyto(TS4, TE4, Speed4, Dest4)",
        "flyto(TS4, TE4, Speed4, Dest4) where tau4.P = tau3.P",
    );
    let o = allocate(&text, None);
    assert_eq!(platform_of(&o, "tau3"), platform_of(&o, "tau4"));
}

#[test]
fn bad_scenarios_are_rejected_with_context() {
    let f = fixture();
    let cases = [
        (f.replace("rade-scenario/1", "rade-scenario/9"), "format"),
        (
            f.replace("flyto(TS4", "hover(TS4"),
            "no resource model for capability `hover`",
        ),
        (
            f.replace(
                "\"duration\": \"travel(Dest)\"",
                "\"duration\": \"travel(Dest) +\"",
            ),
            "its duration",
        ),
        (
            f.replace(
                "\"duration\": \"travel(Dest)\"",
                "\"duration\": \"teleport(Dest)\"",
            ),
            "no state function teleport",
        ),
        (
            f.replace(
                "scan(TS2, TE2, Speed2, AreaA)",
                "scan(TS2, TE2, Speed2, Nowhere)",
            ),
            "unknown place `Nowhere`",
        ),
        (
            f.replace("tau0(TS0, TE0) = with", "tau0(TS0, TE0) with"),
            "the TST: line 1",
        ),
        (f.replace("\"coordinate\", ", ""), "coordinate"),
        ("[]".to_string(), "not JSON"),
    ];
    for (text, want) in cases {
        let e = Scenario::load(&text).expect_err(want);
        assert!(e.to_string().contains(want), "{want}: {e}");
    }
}

/// The victim search of section 6.2 (two UAVs that can both scan and fly) with extra
/// `where` clauses on the TST's root, searched with every backtracking mode.
fn victim_search_with(clauses: &str) -> Vec<Outcome> {
    let text = std::fs::read_to_string(format!(
        "{}/data/scenarios/victim_search_6_2.json",
        env!("CARGO_MANIFEST_DIR")
    ))
    .expect("fixture");
    let mut s: serde_json::Value = serde_json::from_str(&text).expect("json");
    let tst = s["tst"].as_str().expect("tst").to_string() + " and " + clauses;
    s["tst"] = serde_json::Value::String(tst);
    s["bound"] = serde_json::Value::Null;
    let loaded = Scenario::load(&s.to_string()).expect("loads");
    let tst = loaded.tst.clone();
    rade_allocate::Backtracking::ALL
        .iter()
        .map(|&backtracking| {
            Search::new(
                &loaded,
                &tst,
                Settings {
                    backtracking,
                    strategy: rade_allocate::AuctionStrategy::MarginalCost,
                    ..Default::default()
                },
            )
            .expect("searchable")
            .run()
        })
        .collect()
}

#[test]
fn platform_constraints_between_nodes_and_against_named_platforms_are_honoured() {
    // Section 3.3's example: two scans on different platforms, and the same one.
    for o in victim_search_with("tau2.P != tau3.P") {
        assert_ne!(platform_of(&o, "tau2"), platform_of(&o, "tau3"), "{o:?}");
    }
    for o in victim_search_with("tau2.P = tau3.P") {
        assert_eq!(platform_of(&o, "tau2"), platform_of(&o, "tau3"), "{o:?}");
    }
    // Against a named platform (P1 is index 0, P2 index 1).
    for o in victim_search_with("tau2.P != P1 and tau4.P = P2") {
        assert_eq!(platform_of(&o, "tau2"), 1, "{o:?}");
        assert_eq!(platform_of(&o, "tau4"), 1, "{o:?}");
    }
    // tau3 may only be on P1 and must differ from tau2, which comes first: whatever tau2's
    // auction prefers, the search must come back to it when tau3 has no candidate (the
    // failure depends on tau2's decision, which backjumping must not skip).
    for clauses in [
        "tau3.P = P1 and tau2.P != tau3.P",
        "tau3.P = P2 and tau2.P != tau3.P",
    ] {
        for o in victim_search_with(clauses) {
            let p3 = platform_of(&o, "tau3");
            assert_eq!(
                p3,
                usize::from(clauses.starts_with("tau3.P = P2")),
                "{clauses}: {o:?}"
            );
            assert_ne!(platform_of(&o, "tau2"), p3, "{clauses}: {o:?}");
        }
    }
}

#[test]
fn contradictory_platform_constraints_are_refuted_by_a_complete_search() {
    // Three nodes pairwise on different platforms, with two platforms: none exists.
    for o in victim_search_with("tau2.P != tau3.P and tau3.P != tau4.P and tau2.P != tau4.P") {
        assert_eq!(o, Outcome::Infeasible);
    }
    for o in victim_search_with("tau2.P != tau2.P") {
        assert_eq!(o, Outcome::Infeasible);
    }
    for o in victim_search_with("tau2.P = P1 and tau2.P != P1") {
        assert_eq!(o, Outcome::Infeasible);
    }
    // A constraint naming no node of the TST is an error, not a silent no-op.
    let text = std::fs::read_to_string(format!(
        "{}/data/scenarios/victim_search_6_2.json",
        env!("CARGO_MANIFEST_DIR")
    ))
    .expect("fixture");
    let mut s: serde_json::Value = serde_json::from_str(&text).expect("json");
    let tst = s["tst"].as_str().expect("tst").to_string() + " and tau9.P != tau2.P";
    s["tst"] = serde_json::Value::String(tst);
    let loaded = Scenario::load(&s.to_string()).expect("loads");
    let err = Search::new(&loaded, &loaded.tst, Settings::default()).expect_err("no tau9");
    assert!(err.to_string().contains("no node named tau9"), "{err}");
}
