//! AllocateTST on the carrier benchmark. Passes when every schedule the search reports is
//! the one an independent recomputation gives for its platforms, when bounded searches are
//! complete (a proven tightest makespan equals the brute-force optimum over every
//! assignment), and when both backtracking modes agree.

use std::time::Duration;

mod common;

use common::brute_force;
use rade_agents::allocate::{tightest, AuctionStrategy, Backtracking, Outcome, Search, Settings};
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
        let (best, _, _) = rade_agents::allocate::portfolio(&model, &tst, Settings::default())
            .expect("searchable");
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
        Err(rade_agents::allocate::SearchError::Structure(_))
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
        Err(rade_agents::allocate::SearchError::Constraint { .. })
    ));
}
