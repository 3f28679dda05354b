//! The carrier benchmark's instances: the generator reproduces the canonical files, any
//! valid instance is read, and bad ones get a clear error.

use rade_platforms::carrier::{canonical, travel, Instance};

fn data(name: &str) -> String {
    std::fs::read_to_string(format!(
        "{}/data/carrier/{name}",
        env!("CARGO_MANIFEST_DIR")
    ))
    .expect("shipped instance")
}

#[test]
fn the_generator_reproduces_every_canonical_instance() {
    for x in 1..=4 {
        for y in 1..=4 {
            let name = format!("C{x}-P{y}.json");
            let shipped = Instance::from_json(&data(&name)).expect("valid");
            assert_eq!(canonical(x, y), shipped, "{name}");
            // Byte for byte, as `json.dump(indent=1)` wrote them.
            let text: serde_json::Value = serde_json::from_str(&data(&name)).expect("json");
            let ours: serde_json::Value =
                serde_json::from_str(&canonical(x, y).to_json()).expect("json");
            assert_eq!(
                ours, text,
                "{name}: the same JSON values, integers as integers"
            );
            // The shipped copies equal the shared ones where those are present.
            if let Ok(shared) = std::fs::read_to_string(format!(
                "{}/../../shared/benchmarks/carrier/{name}",
                env!("CARGO_MANIFEST_DIR")
            )) {
                assert_eq!(Instance::from_json(&shared).expect("valid"), shipped);
            }
        }
    }
}

#[test]
fn the_tst_of_cx_has_12x_plus_1_nodes() {
    for x in [1, 2, 10, 100] {
        let t = canonical(x, 4).tst();
        assert_eq!(t.walk().len(), 12 * x + 1);
        let leaves = t.walk().into_iter().filter(|n| n.is_leaf()).count();
        assert_eq!(leaves, 9 * x);
        assert_eq!(
            canonical(x, 4).jobs().len(),
            9 * x,
            "jobs are the leaves in depth-first order"
        );
    }
    let t = canonical(1, 1).tst();
    let leaves: Vec<String> = t
        .walk()
        .into_iter()
        .filter(|n| n.is_leaf())
        .map(|n| n.kind().to_string())
        .collect();
    assert_eq!(
        leaves[..5],
        [
            "load-box",
            "load-box",
            "load-box",
            "load-box",
            "fly-carrier"
        ]
    );
    assert_eq!(
        rade_tst::parse(&rade_tst::print(&t)).expect("the TST prints and parses"),
        t
    );
}

#[test]
fn durations_follow_the_readme() {
    let i = canonical(1, 1);
    let jobs = i.jobs();
    // P0 from (0,-40) to box 0 at (0,0): 4 steps empty; load 3; box to carrier (90,10) at 5: ceil(90.55/5) = 19.
    assert_eq!(i.duration(0, i.platforms[0].start, &jobs[0]), 4 + 3 + 19);
    assert_eq!(
        travel([0.0, 0.0], [30.0, 40.0], 10.0),
        5,
        "exact distances are not rounded up"
    );
    // fly-carrier from the carrier itself: no empty leg, attach 5, (90,10)->(260,200) at 8.
    assert_eq!(
        i.duration(0, [90.0, 10.0], &jobs[4]),
        5 + travel([90.0, 10.0], [260.0, 200.0], 8.0)
    );
}

#[test]
fn bad_instances_are_rejected_with_context() {
    let good = data("C1-P2.json");
    let cases = [
        (
            good.replace("carrier-benchmark/1", "carrier-benchmark/2"),
            "format",
        ),
        (
            good.replace("\"speed_box\": 5", "\"speed_box\": 0"),
            "speed_box must be a positive number",
        ),
        (good.replace("\"P1\"", "\"P0\""), "used twice"),
        (good.replace("\"coordinate\"", "\"dance\""), "coordinate"),
        ("{".to_string(), "not JSON"),
        (
            good.replace("\"boxes\": [", "\"boxes\": [[1, 1],"),
            "5 boxes",
        ),
    ];
    for (text, want) in cases {
        let e = Instance::from_json(&text).expect_err(want);
        assert!(e.to_string().contains(want), "{e}");
    }
}
