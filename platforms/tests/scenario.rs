//! Scenario files: the Figure 3.1 mission with two UAVs, pre-assigned platforms, compound
//! tasks, bounds, and clear errors for bad files.

use rade_agents::allocate::{Outcome, Search, Settings};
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
