//! AllocateTST on the carrier benchmark. Passes when every schedule the search reports is
//! the one an independent recomputation gives for its platforms, when bounded searches are
//! complete (a proven tightest makespan equals the brute-force optimum over every
//! assignment), and when both backtracking modes agree.

use std::time::Duration;

mod common;

use common::brute_force;
use rade_allocate::{
    improve_by_windows, portfolio, tightest, AuctionStrategy, Backtracking, Counters, Outcome,
    Search, Settings, WindowWalk, Windows,
};
use rade_platforms::carrier::{canonical, job_index, recompute, Instance, Model};

fn run(inst: &Instance, settings: Settings) -> Outcome {
    let tst = inst.tst();
    let model = Model::new(inst);
    let mut s = Search::new(&model, &tst, settings).expect("searchable");
    s.run()
}

/// The leaves' platforms in depth-first order, checked against the recomputation.
fn check(inst: &Instance, outcome: &Outcome) -> i64 {
    let Outcome::Allocated { nodes, makespan } = outcome else {
        panic!("allocated: {outcome:?}")
    };
    let tst = inst.tst();
    let leaves: Vec<_> = tst.walk().into_iter().filter(|n| n.is_leaf()).collect();
    let assignment: Vec<usize> = leaves
        .iter()
        .map(|l| {
            nodes
                .iter()
                .find(|a| a.node == l.name)
                .expect("allocated")
                .platform
        })
        .collect();
    let (mk, times) = recompute(inst, &assignment).expect("capable platforms");
    assert_eq!(
        mk, *makespan,
        "{}: the search's makespan is the recomputed one",
        inst.name
    );
    for (l, (s, e)) in leaves.iter().zip(times) {
        let a = nodes.iter().find(|a| a.node == l.name).expect("allocated");
        assert_eq!((a.start, a.end), (s, e), "{}: {}", inst.name, l.name);
        assert!(job_index(l).is_some());
    }
    for n in nodes.iter().filter(|n| {
        !n.node.starts_with("load") && !n.node.starts_with("fly") && !n.node.starts_with("unload")
    }) {
        assert_eq!(n.platform, 0, "composites go to the coordinator");
    }
    mk
}

#[test]
fn unbounded_allocations_of_every_canonical_instance_are_valid() {
    for x in 1..=4 {
        for y in 1..=4 {
            let inst = canonical(x, y);
            for strategy in AuctionStrategy::ALL {
                let o = run(
                    &inst,
                    Settings {
                        strategy,
                        ..Default::default()
                    },
                );
                check(&inst, &o);
            }
        }
    }
}

#[test]
fn the_proven_tightest_equals_brute_force() {
    for (x, y) in [(1, 1), (1, 2), (1, 3)] {
        let inst = canonical(x, y);
        let want = brute_force(&inst).expect("capable");
        for backtracking in Backtracking::ALL {
            let t = tightest(
                &Model::new(&inst),
                &inst.tst(),
                Settings {
                    backtracking,
                    time_limit: Duration::from_secs(60),
                    ..Default::default()
                },
            )
            .expect("searchable");
            assert!(t.proven, "{}: {backtracking:?} proves it", inst.name);
            assert_eq!(
                check(&inst, &t.best),
                want,
                "{}: {backtracking:?}",
                inst.name
            );
        }
    }
}

#[test]
fn a_bound_is_met_exactly_at_the_tightest_and_refused_below_it() {
    let inst = canonical(1, 2);
    let want = brute_force(&inst).expect("capable");
    let at = run(
        &inst,
        Settings {
            bound: Some(want),
            ..Default::default()
        },
    );
    assert_eq!(check(&inst, &at), want);
    assert_eq!(
        run(
            &inst,
            Settings {
                bound: Some(want - 1),
                ..Default::default()
            }
        ),
        Outcome::Infeasible
    );
    let chrono = run(
        &inst,
        Settings {
            bound: Some(want - 1),
            backtracking: Backtracking::Chronological,
            ..Default::default()
        },
    );
    assert_eq!(chrono, Outcome::Infeasible);
}

#[test]
fn a_bound_below_what_the_structure_needs_fails_before_search() {
    let inst = canonical(1, 2);
    let tst = inst.tst();
    let model = Model::new(&inst);
    assert!(Search::new(
        &model,
        &tst,
        Settings {
            bound: Some(5),
            ..Default::default()
        }
    )
    .is_err());
}

#[test]
fn large_instances_allocate_unbounded() {
    let inst = canonical(20, 4);
    let o = run(&inst, Settings::default());
    check(&inst, &o);
}

#[test]
fn the_portfolio_is_never_worse_than_any_single_strategy() {
    for (x, y) in [(2, 2), (2, 3), (3, 4), (4, 2)] {
        let inst = canonical(x, y);
        let tst = inst.tst();
        let model = Model::new(&inst);
        let (best, _, _) =
            rade_allocate::portfolio(&model, &tst, Settings::default()).expect("searchable");
        let mk = check(&inst, &best);
        for strategy in AuctionStrategy::ALL {
            let Outcome::Allocated { makespan, .. } = run(
                &inst,
                Settings {
                    strategy,
                    ..Default::default()
                },
            ) else {
                panic!("allocates")
            };
            assert!(
                mk <= makespan,
                "{}: portfolio {mk} vs {} {makespan}",
                inst.name,
                strategy.name()
            );
        }
    }
}

#[test]
fn where_constraints_of_the_tst_bind_the_search() {
    let inst = canonical(1, 2);
    let mut tst = inst.tst();
    let model = Model::new(&inst);
    // The carrier must be under way by time 70: reachable only with both platforms loading.
    tst.find_mut("fly0").expect("fly0").constraints.push(
        rade_tst::parse("x = go() where fly0.TS <= 70")
            .expect("clause")
            .constraints
            .remove(0),
    );
    let mut s = Search::new(&model, &tst, Settings::default()).expect("searchable");
    match s.run() {
        Outcome::Allocated { nodes, .. } => {
            let fly = nodes.iter().find(|n| n.node == "fly0").expect("fly0");
            assert!(fly.start <= 70, "{fly:?}");
        }
        o => panic!("{o:?}"),
    }
    tst.find_mut("fly0").expect("fly0").constraints.push(
        rade_tst::parse("x = go() where fly0.TS <= 10")
            .expect("clause")
            .constraints
            .remove(0),
    );
    // Refuted by the lower bounds of the loads alone, before any search.
    assert!(matches!(
        Search::new(&model, &tst, Settings::default()),
        Err(rade_allocate::SearchError::Structure(_))
    ));
    let mut bad = inst.tst();
    bad.find_mut("fly0").expect("fly0").constraints.push(
        rade_tst::parse("x = go() where fly0.TS * fly0.TE <= 10")
            .expect("clause")
            .constraints
            .remove(0),
    );
    assert!(matches!(
        Search::new(&model, &bad, Settings::default()),
        Err(rade_allocate::SearchError::Constraint { .. })
    ));
}

/// The anytime improvement searches neighbourhoods of the best allocation: what it returns
/// is a valid allocation (by the recomputation) never worse than where it started, and on
/// C4-P4 a few windows of it beat the portfolio by far. Bounded by work (tries per window,
/// windows in all), not time, so that a loaded machine finds the same (issue 24: a 3 s
/// budget failed beside a build).
#[test]
fn neighbourhood_improvement_keeps_allocations_valid_and_never_worse() {
    const TRIES: u64 = 2_000;
    const WINDOWS: usize = 12;
    for (x, y) in [(2, 3), (3, 4), (4, 4)] {
        let inst = canonical(x, y);
        let model = Model::new(&inst);
        let tst = inst.tst();
        let settings = Settings::default();
        let (start, _, _) = portfolio(&model, &tst, settings).expect("searchable");
        let from = check(&inst, &start);
        let mut counters = Counters::default();
        let hour = Duration::from_secs(3600);
        let plan = Windows {
            slice: hour,
            tries: Some(TRIES),
            windows: Some(WINDOWS),
            ..Windows::default()
        };
        let better = improve_by_windows(&model, &tst, settings, start, hour, plan, &mut counters)
            .expect("searchable");
        let to = check(&inst, &better);
        assert!(to <= from, "{}: {to} after {from}", inst.name);
        assert!(counters.auctions > 0);
        if (x, y) == (4, 4) {
            assert!(to < from, "C4-P4: nothing better than {from}");
        }
    }
}

/// The walk frees `width` consecutive leaves at a time, fixes the rest to the allocation,
/// slides by half a window and widens after a whole pass without success.
#[test]
fn the_window_walk_frees_consecutive_leaves_and_widens() {
    let inst = canonical(1, 2);
    let tst = inst.tst();
    let Outcome::Allocated { nodes, .. } = run(&inst, Settings::default()) else {
        panic!("allocates")
    };
    let order = tst.walk();
    let leaves: Vec<usize> = (0..order.len()).filter(|&j| order[j].is_leaf()).collect();
    let mut walk = WindowWalk::new(&tst, 4);
    let free = |fixed: &[Option<usize>]| -> Vec<usize> {
        leaves
            .iter()
            .copied()
            .filter(|&j| fixed[j].is_none())
            .collect()
    };
    let first = walk.next(&nodes).expect("leaves");
    assert_eq!(free(&first), leaves[0..4].to_vec());
    for (j, f) in first.iter().enumerate() {
        if let Some(p) = f {
            assert_eq!(*p, nodes[j].platform, "a fixed leaf keeps its platform");
        }
        if !order[j].is_leaf() {
            assert_eq!(*f, None, "composite nodes stay free");
        }
    }
    walk.found(&Outcome::Stopped);
    let second = walk.next(&nodes).expect("leaves");
    assert_eq!(free(&second), leaves[2..6].to_vec());
    // A pass over the 9 leaves without success widens the window to 6.
    for _ in 0..4 {
        walk.found(&Outcome::Stopped);
        walk.next(&nodes);
    }
    walk.found(&Outcome::Stopped);
    let wide = walk.next(&nodes).expect("leaves");
    assert_eq!(free(&wide).len(), 6);
    assert!(
        walk.next(&nodes[..3]).is_none(),
        "an allocation of another TST"
    );
}

/// The tightening plan bounded by work (issue 24): with a try budget on its probes and its
/// window searches, and slices and a time limit out of reach, two runs find the same
/// allocation with the same counts (on any machine, loaded or not), and prove it.
#[test]
fn the_tightening_plan_bounded_by_work_finds_the_same_with_the_same_counts() {
    let inst = canonical(2, 3);
    let model = Model::new(&inst);
    let tst = inst.tst();
    let hour = Duration::from_secs(3600);
    let plan = rade_allocate::TighteningPlan {
        slice: hour,
        windows: hour,
        window_search: Windows {
            slice: hour,
            tries: Some(300),
            windows: Some(6),
            ..Windows::default()
        },
        probe_tries: Some(2_000),
        ..rade_allocate::TighteningPlan::default()
    };
    let settings = Settings {
        time_limit: hour,
        ..Settings::default()
    };
    let run = || rade_allocate::tightest_with(&model, &tst, settings, None, plan).expect("runs");
    let (a, b) = (run(), run());
    let makespan = |o: &Outcome| match o {
        Outcome::Allocated { makespan, .. } => *makespan,
        other => panic!("C2-P3 allocates: {other:?}"),
    };
    assert!(a.proven, "C2-P3's tightest is proven");
    assert_eq!(
        check(&inst, &a.best),
        makespan(&a.best),
        "a valid allocation"
    );
    assert_eq!(
        (makespan(&a.best), a.proven, a.counters),
        (makespan(&b.best), b.proven, b.counters),
        "the same allocation, proof and counts"
    );
}
