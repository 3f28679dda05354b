//! Property test of AllocateTST's completeness on random small instances (random places,
//! speeds and capabilities, one pattern, two or three platforms): the proven tightest
//! makespan equals brute force over every assignment, with backjumping and with
//! chronological backtracking, and every allocation equals the independent recomputation.

use std::time::Duration;

mod common;

use common::brute_force;
use proptest::prelude::*;
use rade_agents::allocate::{tightest, Backtracking, Outcome, Settings};
use rade_platforms::carrier::{canonical, Instance, Model};

fn point() -> impl Strategy<Value = [f64; 2]> {
    (0i32..200, 0i32..200).prop_map(|(x, y)| [x as f64, y as f64])
}

fn instance() -> impl Strategy<Value = Instance> {
    (
        2usize..4,
        prop::collection::vec(
            (
                point(),
                3u8..15,
                2u8..8,
                3u8..10,
                prop::sample::subsequence(vec!["load-box", "fly-carrier", "unload-box"], 1..=3),
            ),
            3,
        ),
        point(),
        point(),
        prop::collection::vec(point(), 4),
        prop::collection::vec(point(), 4),
    )
        .prop_map(|(np, specs, carrier, destination, boxes, survivors)| {
            let mut inst = canonical(1, np);
            for (i, p) in inst.platforms.iter_mut().enumerate() {
                let (start, ve, vb, vc, caps) = &specs[i];
                p.start = *start;
                p.speed_empty = *ve as f64;
                p.speed_box = *vb as f64;
                p.speed_carrier = *vc as f64;
                p.capabilities = caps.iter().map(|c| c.to_string()).collect();
                if i == 0 {
                    p.capabilities.push("coordinate".into());
                }
            }
            // Every action needs someone: the coordinator can do what no one else can.
            for action in ["load-box", "fly-carrier", "unload-box"] {
                if !inst
                    .platforms
                    .iter()
                    .any(|p| p.capabilities.iter().any(|c| c == action))
                {
                    inst.platforms[0].capabilities.push(action.into());
                }
            }
            let pat = &mut inst.patterns[0];
            pat.carrier = carrier;
            pat.destination = destination;
            pat.boxes = boxes;
            pat.survivors = survivors;
            inst
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, .. ProptestConfig::default() })]

    #[test]
    fn proven_tightest_equals_brute_force(inst in instance()) {
        inst.validate().expect("a valid instance");
        let want = brute_force(&inst).expect("some assignment is capable");
        for backtracking in Backtracking::ALL {
            let model = Model::new(&inst);
            let t = tightest(&model, &inst.tst(), Settings { backtracking, time_limit: Duration::from_secs(120), ..Default::default() }).expect("searchable");
            prop_assert!(t.proven);
            let Outcome::Allocated { makespan, .. } = t.best else { panic!("allocates") };
            prop_assert_eq!(makespan, want, "{:?}", backtracking);
        }
    }
}
