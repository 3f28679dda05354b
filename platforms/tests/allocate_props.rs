//! Property tests of AllocateTST's completeness on random small instances (random places,
//! speeds and capabilities, two or three platforms): with one pattern the proven tightest
//! makespan equals brute force over every assignment, in every backtracking mode; with two,
//! dominance pruning proves the same tightest as the search without it.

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
    instance_of(1)
}

/// Random instances with `patterns` patterns (each with its own carrier, destination,
/// boxes and survivors) and two or three random platforms.
fn instance_of(patterns: usize) -> impl Strategy<Value = Instance> {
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
        prop::collection::vec(
            (
                point(),
                point(),
                prop::collection::vec(point(), 4),
                prop::collection::vec(point(), 4),
            ),
            patterns,
        ),
    )
        .prop_map(move |(np, specs, places)| {
            let mut inst = canonical(patterns, np);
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
            for (pat, (carrier, destination, boxes, survivors)) in
                inst.patterns.iter_mut().zip(places)
            {
                pat.carrier = carrier;
                pat.destination = destination;
                pat.boxes = boxes;
                pat.survivors = survivors;
            }
            inst
        })
}

/// The same model without state keys: the search cannot compare states, so it does no
/// dominance pruning (the oracle for it).
struct NoStates<'a>(Model<'a>);

impl rade_agents::allocate::PlatformModel for NoStates<'_> {
    fn platforms(&self) -> usize {
        self.0.platforms()
    }
    fn name(&self, p: usize) -> &str {
        self.0.name(p)
    }
    fn capabilities(&self, p: usize) -> Vec<String> {
        self.0.capabilities(p)
    }
    fn capable(&self, p: usize, node: &rade_tst::Node) -> bool {
        self.0.capable(p, node)
    }
    fn duration(&self, p: usize, history: &[&rade_tst::Node], node: &rade_tst::Node) -> i64 {
        self.0.duration(p, history, node)
    }
    fn min_duration(&self, node: &rade_tst::Node) -> i64 {
        self.0.min_duration(node)
    }
    fn exclusive(&self, node: &rade_tst::Node) -> bool {
        self.0.exclusive(node)
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 16, .. ProptestConfig::default() })]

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

    /// Two patterns are too many for brute force: the oracle is the same complete search
    /// without dominance pruning, which must prove the same tightest makespan.
    #[test]
    fn dominance_pruning_keeps_the_tightest(inst in instance_of(2)) {
        inst.validate().expect("a valid instance");
        let settings = Settings { time_limit: Duration::from_secs(120), ..Default::default() };
        let with = tightest(&Model::new(&inst), &inst.tst(), settings).expect("searchable");
        let without = tightest(&NoStates(Model::new(&inst)), &inst.tst(), settings).expect("searchable");
        prop_assert!(with.proven && without.proven);
        let mk = |o: &Outcome| match o { Outcome::Allocated { makespan, .. } => Some(*makespan), _ => None };
        prop_assert_eq!(mk(&with.best), mk(&without.best));
        prop_assert!(with.counters.dominance_cuts > 0 || with.counters.auctions <= without.counters.auctions);
    }
}
