//! Property tests of the temporal core and the local solver against independent oracles:
//! Floyd-Warshall for temporal networks, brute-force enumeration for small CSPs.

use proptest::prelude::*;

use rade_constraints::model::{Cmp, Constraint, Linear, Var};
use rade_constraints::temporal::{floyd_warshall, Edge, EdgeId, Point, Stn};
use rade_constraints::{Outcome, Solver};

#[derive(Debug, Clone)]
enum Op {
    Add(u32, u32, i64),
    RemoveLast,
    RemoveAny(prop::sample::Index),
}

fn ops(points: u32) -> impl Strategy<Value = Vec<Op>> {
    prop::collection::vec(
        prop_oneof![
            4 => (0..points, 0..points, -12i64..12).prop_map(|(a, b, g)| Op::Add(a, b, g)),
            1 => Just(Op::RemoveLast),
            1 => any::<prop::sample::Index>().prop_map(Op::RemoveAny),
        ],
        1..40,
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, .. ProptestConfig::default() })]

    #[test]
    fn stn_agrees_with_floyd_warshall(n in 2u32..8, ops in ops(8)) {
        let mut stn = Stn::new();
        for _ in 1..n {
            stn.add_point();
        }
        let mut live: Vec<(EdgeId, Edge)> = Vec::new();
        for op in ops {
            match op {
                Op::Add(a, b, gap) => {
                    let (a, b) = (Point(a % n), Point(b % n));
                    let e = Edge { from: a, to: b, gap };
                    let mut all: Vec<Edge> = live.iter().map(|(_, e)| *e).collect();
                    all.push(e);
                    let oracle = floyd_warshall(n as usize, &all);
                    let before = stn.schedule().to_vec();
                    match (stn.add(a, b, gap), oracle) {
                        (Ok(id), Some(sched)) => {
                            live.push((id, e));
                            prop_assert_eq!(stn.schedule(), sched.as_slice());
                        }
                        (Err(conflict), None) => {
                            prop_assert_eq!(stn.schedule(), before.as_slice(), "a rejected edge changes nothing");
                            // The explanation is a real positive cycle of live edges plus the rejected one.
                            let total: i64 = conflict.cycle.iter().map(|id| stn.edge(*id).expect("live edge").gap).sum::<i64>() + gap;
                            prop_assert!(total > 0, "cycle {:?} has total gap {}", conflict.cycle, total);
                        }
                        (got, want) => prop_assert!(false, "stn {:?} but oracle {:?}", got.is_ok(), want),
                    }
                }
                Op::RemoveLast => {
                    if let Some((id, _)) = live.pop() {
                        prop_assert!(stn.remove(id));
                    }
                }
                Op::RemoveAny(i) => {
                    if !live.is_empty() {
                        let (id, _) = live.remove(i.index(live.len()));
                        prop_assert!(stn.remove(id));
                    }
                }
            }
            let all: Vec<Edge> = live.iter().map(|(_, e)| *e).collect();
            let oracle = floyd_warshall(n as usize, &all).expect("live edges are consistent");
            prop_assert_eq!(stn.schedule(), oracle.as_slice());
        }
    }
}

fn small_constraint(nvars: u32) -> impl Strategy<Value = Constraint> {
    let var = (0..nvars).prop_map(Var);
    let cmp = prop::sample::select(vec![Cmp::Le, Cmp::Lt, Cmp::Eq, Cmp::Ne, Cmp::Ge, Cmp::Gt]);
    let lin = (
        prop::collection::vec((-2i64..=2, var.clone()), 1..=3),
        -4i64..=4,
    )
        .prop_map(|(terms, constant)| Linear::default().plus(1, &Linear { terms, constant }));
    let linear = (lin, cmp).prop_map(|(expr, cmp)| Constraint::Linear { expr, cmp });
    let quotient =
        (var.clone(), var.clone(), 1i64..9, var).prop_map(|(end, start, amount, speed)| {
            Constraint::Quotient {
                end,
                start,
                amount,
                speed,
            }
        });
    let leaf = prop_oneof![6 => linear, 1 => quotient];
    leaf.prop_recursive(2, 6, 3, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 1..3).prop_map(Constraint::Or),
            (inner.clone(), inner).prop_map(|(a, b)| Constraint::Implies(Box::new(a), Box::new(b))),
        ]
    })
}

fn brute_force(domains: &[(i64, i64)], cs: &[Constraint]) -> bool {
    let mut cur: Vec<i64> = domains.iter().map(|d| d.0).collect();
    loop {
        if cs.iter().all(|c| c.holds(&|x: Var| cur[x.0 as usize])) {
            return true;
        }
        let mut i = 0;
        loop {
            if i == cur.len() {
                return false;
            }
            if cur[i] < domains[i].1 {
                cur[i] += 1;
                break;
            }
            cur[i] = domains[i].0;
            i += 1;
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 600, .. ProptestConfig::default() })]

    #[test]
    fn solver_agrees_with_brute_force(
        domains in prop::collection::vec((-3i64..3, 0i64..4).prop_map(|(lo, w)| (lo, lo + w)), 1..5),
        raw in prop::collection::vec(small_constraint(4), 0..6),
    ) {
        let n = domains.len() as u32;
        let cs: Vec<Constraint> = raw.into_iter().filter(|c| c.vars().iter().all(|v| v.0 < n)).collect();
        let mut s = Solver::new();
        for (i, (lo, hi)) in domains.iter().enumerate() {
            s.new_var(format!("x{i}"), *lo, *hi);
        }
        for c in &cs {
            s.add(c.clone());
        }
        let want = brute_force(&domains, &cs);
        match s.check() {
            Outcome::Satisfiable(sol) => {
                prop_assert!(want, "solver found {:?} but brute force found none", sol);
                prop_assert!(cs.iter().all(|c| c.holds(&|x: Var| sol[x.0 as usize])));
                prop_assert!(sol.iter().zip(&domains).all(|(v, (lo, hi))| lo <= v && v <= hi));
            }
            Outcome::Unsatisfiable => prop_assert!(!want, "solver says unsatisfiable, brute force found a solution"),
            Outcome::Unknown => prop_assert!(false, "no node limit was set"),
        }
    }

    #[test]
    fn add_then_remove_is_as_if_never_added(
        domains in prop::collection::vec((0i64..3, 0i64..4).prop_map(|(lo, w)| (lo, lo + w)), 1..4),
        base in prop::collection::vec(small_constraint(3), 0..4),
        extra in small_constraint(3),
    ) {
        let n = domains.len() as u32;
        let ok = |c: &Constraint| c.vars().iter().all(|v| v.0 < n);
        let base: Vec<Constraint> = base.into_iter().filter(ok).collect();
        prop_assume!(ok(&extra));
        let build = || {
            let mut s = Solver::new();
            for (i, (lo, hi)) in domains.iter().enumerate() {
                s.new_var(format!("x{i}"), *lo, *hi);
            }
            for c in &base {
                s.add(c.clone());
            }
            s
        };
        let mut fresh = build();
        let mut edited = build();
        let id = edited.add(extra);
        let _ = edited.check();
        prop_assert!(edited.remove(id));
        prop_assert_eq!(edited.check(), fresh.check());
    }
}
