//! Distributed constraint satisfaction across several nodes: AWCS on graph colouring and
//! n-queens, both strategies on random distributed temporal networks, unsatisfiable
//! problems reported as such, and every returned assignment re-verified by the
//! independent checker. Passes when verdicts match the centralized solvers.

use proptest::prelude::*;

use rade_constraints::discsp::{
    simulate, simulate_parts, simulate_with_schedule, verify, Awcs, Bounds, Malformed, Problem,
    Verdict,
};
use rade_constraints::model::{Cmp, Constraint, Linear, Var};
use rade_constraints::temporal::{Point, Stn, ORIGIN};
use rade_constraints::{Outcome, Solver};

const BUDGET: u64 = 2_000_000;

fn ne(a: Var, b: Var, k: i64) -> Constraint {
    // a - b != k
    Constraint::Linear {
        expr: Linear {
            terms: vec![(1, a), (-1, b)],
            constant: -k,
        },
        cmp: Cmp::Ne,
    }
}

fn colouring(n: usize, nodes: usize, colours: i64, edges: &[(usize, usize)]) -> Problem {
    let mut p = Problem::default();
    let v: Vec<Var> = (0..n)
        .map(|i| p.var(format!("x{i}"), i % nodes, 0, colours - 1))
        .collect();
    for &(a, b) in edges {
        p.constrain(ne(v[a], v[b], 0));
    }
    p
}

fn centralized(p: &Problem) -> bool {
    let mut s = Solver::new();
    for d in &p.vars {
        s.new_var(d.name.clone(), d.lo, d.hi);
    }
    for c in &p.constraints {
        s.add(c.clone());
    }
    matches!(s.check(), Outcome::Satisfiable(_))
}

#[test]
fn awcs_colours_a_ring_and_a_wheel() {
    // An even ring of 12 over 4 nodes: two colours suffice.
    let ring: Vec<(usize, usize)> = (0..12).map(|i| (i, (i + 1) % 12)).collect();
    let p = colouring(12, 4, 2, &ring);
    for seed in 1..6 {
        let r = simulate::<Awcs>(&p, seed, BUDGET).expect("finishes");
        let Verdict::Consistent(a) = &r.verdict else {
            panic!("a ring is 2-colourable: {r:?}")
        };
        verify(&p, a).expect("a valid colouring");
        assert!(r.messages.algorithm() > 0);
    }
    // A wheel with an odd rim needs 4 colours: with 3 it is unsatisfiable.
    let mut wheel: Vec<(usize, usize)> = (1..6).map(|i| (i, i % 5 + 1)).collect();
    wheel.extend((1..6).map(|i| (0, i)));
    let p3 = colouring(6, 3, 3, &wheel);
    assert!(!centralized(&p3));
    let r = simulate::<Awcs>(&p3, 7, BUDGET).expect("finishes");
    assert_eq!(r.verdict, Verdict::Inconsistent, "{r:?}");
    assert!(
        r.messages.by_kind.get("nogood").copied().unwrap_or(0) > 0,
        "unsatisfiability is proved with nogoods"
    );
    let p4 = colouring(6, 3, 4, &wheel);
    let r = simulate::<Awcs>(&p4, 7, BUDGET).expect("finishes");
    let Verdict::Consistent(a) = &r.verdict else {
        panic!("4 colours suffice")
    };
    verify(&p4, a).expect("valid");
}

#[test]
fn awcs_solves_n_queens_with_several_queens_per_node() {
    for n in [4usize, 6, 8] {
        let mut p = Problem::default();
        let q: Vec<Var> = (0..n)
            .map(|i| p.var(format!("q{i}"), i % 3, 0, n as i64 - 1))
            .collect();
        for i in 0..n {
            for j in i + 1..n {
                let d = (j - i) as i64;
                p.constrain(ne(q[i], q[j], 0));
                p.constrain(ne(q[i], q[j], d));
                p.constrain(ne(q[i], q[j], -d));
            }
        }
        let r = simulate::<Awcs>(&p, n as u64, BUDGET).expect("finishes");
        let Verdict::Consistent(a) = &r.verdict else {
            panic!("{n}-queens has a solution")
        };
        verify(&p, a).expect("a valid placement");
    }
    // 3 queens cannot be placed.
    let mut p = Problem::default();
    let q: Vec<Var> = (0..3).map(|i| p.var(format!("q{i}"), i, 0, 2)).collect();
    for i in 0..3 {
        for j in i + 1..3 {
            let d = (j - i) as i64;
            p.constrain(ne(q[i], q[j], 0));
            p.constrain(ne(q[i], q[j], d));
            p.constrain(ne(q[i], q[j], -d));
        }
    }
    assert_eq!(
        simulate::<Awcs>(&p, 3, BUDGET).expect("finishes").verdict,
        Verdict::Inconsistent
    );
}

/// A random temporal network: points owned by nodes, gaps `t[b] ≥ t[a] + g`, a deadline.
fn temporal(
    points: usize,
    nodes: usize,
    gaps: &[(usize, usize, i64)],
    deadline: Option<(usize, i64)>,
    horizon: i64,
) -> Problem {
    let mut p = Problem::default();
    let v: Vec<Var> = (0..points)
        .map(|i| p.var(format!("t{i}"), i % nodes, 0, horizon))
        .collect();
    for &(a, b, g) in gaps {
        // t[b] ≥ t[a] + g  ⇔  t[a] - t[b] ≤ -g.
        p.constrain(Constraint::difference(v[a % points], v[b % points], -g));
    }
    if let Some((x, d)) = deadline {
        p.constrain(Constraint::cmp(
            Linear::var(v[x % points]),
            Cmp::Le,
            Linear::constant(d),
        ));
    }
    p
}

fn stn_of(p: &Problem) -> Option<Vec<i64>> {
    let mut s = Stn::new();
    let pts: Vec<Point> = p.vars.iter().map(|_| s.add_point()).collect();
    for d in &p.vars {
        let _ = d;
    }
    for (i, d) in p.vars.iter().enumerate() {
        s.add_upper(ORIGIN, pts[i], d.hi).ok()?;
    }
    for c in &p.constraints {
        let (x, y, k) = c.as_difference().expect("difference");
        let px = x.map(|v| pts[v.0 as usize]).unwrap_or(ORIGIN);
        let py = y.map(|v| pts[v.0 as usize]).unwrap_or(ORIGIN);
        s.add(px, py, -k).ok()?;
    }
    Some(pts.iter().map(|p| s.earliest(*p)).collect())
}

#[test]
fn both_strategies_agree_on_a_distributed_temporal_chain() {
    // Four nodes, a chain of tasks with durations, a deadline that fits, then one that does not.
    let gaps = [
        (0, 1, 5),
        (1, 2, 3),
        (2, 3, 4),
        (3, 4, 2),
        (4, 5, 6),
        (0, 3, 10),
    ];
    let ok = temporal(6, 4, &gaps, Some((5, 25)), 30);
    let want = stn_of(&ok).expect("consistent");
    let b = simulate::<Bounds>(&ok, 1, BUDGET).expect("finishes");
    assert_eq!(
        b.verdict,
        Verdict::Consistent(want.clone()),
        "bounds returns the earliest schedule"
    );
    let a = simulate::<Awcs>(&ok, 1, BUDGET).expect("finishes");
    let Verdict::Consistent(sol) = &a.verdict else {
        panic!("AWCS must agree: {a:?}")
    };
    verify(&ok, sol).expect("AWCS's schedule is valid");
    // With the schedule phase, AWCS's verdict comes with the earliest schedule too.
    let s = simulate_with_schedule::<Awcs>(&ok, 1, BUDGET).expect("finishes");
    assert_eq!(s.verdict, Verdict::Consistent(want.clone()));
    assert!(
        s.messages
            .by_kind
            .keys()
            .any(|k| k.starts_with("schedule:")),
        "{:?}",
        s.messages
    );
    let late = temporal(6, 4, &gaps, Some((5, 19)), 30);
    assert_eq!(
        simulate::<Bounds>(&late, 1, BUDGET)
            .expect("finishes")
            .verdict,
        Verdict::Inconsistent
    );
    assert_eq!(
        simulate::<Awcs>(&late, 1, BUDGET)
            .expect("finishes")
            .verdict,
        Verdict::Inconsistent
    );
    assert!(
        b.messages.algorithm() < a.messages.algorithm(),
        "bounds needs fewer messages: {} vs {}",
        b.messages.algorithm(),
        a.messages.algorithm()
    );
}

#[test]
fn a_positive_cycle_across_nodes_is_inconsistent_without_any_deadline() {
    let p = temporal(
        3,
        3,
        &[(0, 1, 2), (1, 2, 2), (2, 0, -3)],
        None,
        i64::MAX / 8,
    );
    assert_eq!(
        simulate::<Bounds>(&p, 5, BUDGET).expect("finishes").verdict,
        Verdict::Inconsistent
    );
}

#[test]
fn the_bounds_strategy_refuses_non_temporal_problems() {
    let p = colouring(3, 2, 2, &[(0, 1)]);
    assert!(simulate::<Bounds>(&p, 1, BUDGET).is_err());
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 120, .. ProptestConfig::default() })]

    #[test]
    fn random_temporal_networks_get_the_centralized_verdict(
        points in 2usize..7,
        nodes in 1usize..5,
        gaps in prop::collection::vec((0usize..7, 0usize..7, -4i64..6), 1..10),
        deadline in prop::option::of((0usize..7, 0i64..14)),
        seed in 1u64..1000,
    ) {
        let p = temporal(points, nodes, &gaps, deadline, 14);
        let want = stn_of(&p);
        let b = simulate::<Bounds>(&p, seed, BUDGET).expect("bounds finishes");
        match (&b.verdict, &want) {
            (Verdict::Consistent(got), Some(w)) => {
                prop_assert_eq!(got, w);
                prop_assert!(verify(&p, got).is_ok());
            }
            (Verdict::Inconsistent, None) => {}
            (got, w) => prop_assert!(false, "bounds {:?}, centralized {:?}", got, w),
        }
        let a = simulate::<Awcs>(&p, seed, BUDGET).expect("awcs finishes");
        match (&a.verdict, &want) {
            (Verdict::Consistent(got), Some(_)) => prop_assert!(verify(&p, got).is_ok(), "{:?}", verify(&p, got)),
            (Verdict::Inconsistent, None) => {}
            (got, w) => prop_assert!(false, "awcs {:?}, centralized {:?}", got, w),
        }
    }

    #[test]
    fn random_colourings_get_the_centralized_verdict(
        n in 2usize..7,
        nodes in 1usize..4,
        colours in 1i64..4,
        edges in prop::collection::vec((0usize..7, 0usize..7), 0..12),
        seed in 1u64..1000,
    ) {
        let edges: Vec<(usize, usize)> = edges.into_iter().map(|(a, b)| (a % n, b % n)).filter(|(a, b)| a != b).collect();
        let p = colouring(n, nodes, colours, &edges);
        let want = centralized(&p);
        let r = simulate::<Awcs>(&p, seed, BUDGET).expect("finishes");
        match &r.verdict {
            Verdict::Consistent(a) => {
                prop_assert!(want, "AWCS found {:?} but the centralized solver found none", a);
                prop_assert!(verify(&p, a).is_ok());
            }
            Verdict::Inconsistent => prop_assert!(!want, "AWCS says inconsistent, the centralized solver found a colouring"),
        }
    }

    /// What a check spread over processes relies on: each node built from its own part
    /// (its variables' domains, the constraints touching them, the whole problem's
    /// horizon) runs exactly as when built from the whole problem: same verdict, same
    /// messages of every kind.
    #[test]
    fn nodes_built_from_their_parts_run_as_from_the_whole(
        points in 2usize..7,
        nodes in 1usize..5,
        gaps in prop::collection::vec((0usize..7, 0usize..7, -4i64..6), 1..10),
        deadline in prop::option::of((0usize..7, 0i64..14)),
        seed in 1u64..1000,
    ) {
        let p = temporal(points, nodes, &gaps, deadline, 14);
        let whole = simulate::<Bounds>(&p, seed, BUDGET).expect("bounds finishes");
        let parts = simulate_parts::<Bounds>(&p, seed, BUDGET).expect("bounds finishes");
        prop_assert_eq!(&whole.verdict, &parts.verdict);
        prop_assert_eq!(&whole.messages, &parts.messages);
        let whole = simulate::<Awcs>(&p, seed, BUDGET).expect("awcs finishes");
        let parts = simulate_parts::<Awcs>(&p, seed, BUDGET).expect("awcs finishes");
        prop_assert_eq!(&whole.verdict, &parts.verdict);
        prop_assert_eq!(&whole.messages, &parts.messages);
    }
}

#[test]
fn a_part_holds_only_what_its_node_needs() {
    // Node 1 has a private lower bound (its domain starts at 7) and a private duration.
    let mut p = Problem::default();
    let a = p.var("a", 0, 0, 20);
    let b = p.var("b", 1, 7, 20);
    let c = p.var("c", 1, 0, 20);
    p.constrain(Constraint::difference(a, b, -2)); // shared: b ≥ a + 2
    p.constrain(Constraint::difference(b, c, -5)); // node 1's own: c ≥ b + 5
    let part = p.part(0);
    assert_eq!(
        part.constraints.len(),
        1,
        "node 0 does not see node 1's own constraint"
    );
    assert_eq!(
        (part.vars[1].lo, part.vars[1].hi),
        (0, 20),
        "nor node 1's bound"
    );
    assert_eq!((part.vars[0].lo, part.vars[0].hi), (0, 20));
    assert_eq!(p.part(1).constraints.len(), 2);
    // The whole problem's horizon, not one computed from the part: 2 + 5 + 7.
    assert_eq!(part.horizon, Some(14));
    assert_eq!(
        simulate_parts::<Bounds>(&p, 1, BUDGET)
            .expect("finishes")
            .verdict,
        Verdict::Consistent(vec![0, 7, 12])
    );
}

#[test]
fn a_malformed_problem_from_a_peer_is_refused_with_what_is_wrong() {
    let mut p = Problem::default();
    let a = p.var("a", 0, 0, 20);
    let b = p.var("b", 1, 0, 20);
    p.constrain(Constraint::difference(a, b, -2));
    assert_eq!(p.check(1), Ok(()));
    assert_eq!(p.check(2), Err(Malformed::Node { node: 2, nodes: 2 }));
    let mut bad = p.clone();
    bad.constrain(Constraint::difference(a, Var(9), 0));
    assert!(matches!(
        bad.check(0),
        Err(Malformed::UnknownVar {
            index: 1,
            var: 9,
            ..
        })
    ));
    let mut bad = p.clone();
    bad.vars[1].owner = 1 << 40;
    assert!(matches!(bad.check(0), Err(Malformed::Owner { var: 1, .. })));
    let mut bad = p.clone();
    bad.vars[0].hi = i64::MAX;
    assert!(matches!(
        bad.check(0),
        Err(Malformed::Domain { var: 0, .. })
    ));
    let mut bad = p.clone();
    bad.constrain(Constraint::difference(a, b, i64::MIN / 2));
    assert!(matches!(
        bad.check(0),
        Err(Malformed::Number { index: 1, .. })
    ));
    let mut deep = Constraint::difference(a, b, 0);
    for _ in 0..40 {
        deep = Constraint::Or(vec![deep]);
    }
    let mut bad = p.clone();
    bad.constrain(deep);
    assert_eq!(bad.check(0), Err(Malformed::Nesting { index: 1 }));
    // Every message names what is wrong.
    let text = bad.check(0).expect_err("refused").to_string();
    assert!(
        text.contains("constraint 1") && text.contains("32"),
        "{text}"
    );
}
