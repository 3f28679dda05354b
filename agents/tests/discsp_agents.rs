//! Distributed checks among real agents on a rade platform, exchanging ACL messages. Passes
//! when each verdict equals the sans-IO simulator's and the centralized solver's, and the
//! messages really travelled through the transport.

use std::sync::atomic::Ordering;
use std::time::Duration;

use rade_agents::discsp::check;
use rade_constraints::discsp::{simulate, verify, Awcs, Bounds, Problem, Verdict};
use rade_constraints::model::{Cmp, Constraint, Linear, Var};
use rade_runtime::{Platform, PlatformConfig};

fn chain(deadline: i64) -> Problem {
    let mut p = Problem::default();
    let v: Vec<Var> = (0..8)
        .map(|i| p.var(format!("t{i}"), i % 4, 0, 60))
        .collect();
    for i in 0..7 {
        p.constrain(Constraint::difference(v[i], v[i + 1], -(3 + i as i64)));
    }
    p.constrain(Constraint::cmp(
        Linear::var(v[7]),
        Cmp::Le,
        Linear::constant(deadline),
    ));
    p
}

#[actix::test]
async fn four_node_agents_check_a_temporal_network_with_both_strategies() {
    let platform = Platform::start(PlatformConfig::named("d"));
    let ok = chain(45);
    let want = simulate::<Bounds>(&ok, 1, 1_000_000)
        .expect("simulated")
        .verdict;
    let Verdict::Consistent(earliest) = &want else {
        panic!("consistent")
    };
    assert_eq!(earliest[7], 3 + 4 + 5 + 6 + 7 + 8 + 9);
    let before = platform.stats().routed.load(Ordering::Relaxed);
    let r = check::<Bounds>(&platform, ok.clone(), "b", Duration::from_secs(5))
        .await
        .expect("verdict");
    assert_eq!(
        r.verdict, want,
        "agents and simulator agree, and give the earliest schedule"
    );
    let routed = platform.stats().routed.load(Ordering::Relaxed) - before;
    assert!(
        routed >= r.messages.algorithm() + r.messages.detection,
        "{routed} routed, {:?}",
        r.messages
    );
    let a = check::<Awcs>(&platform, ok.clone(), "a", Duration::from_secs(10))
        .await
        .expect("verdict");
    let Verdict::Consistent(sol) = &a.verdict else {
        panic!("AWCS agrees it is consistent: {a:?}")
    };
    verify(&ok, sol).expect("valid");
    let late = chain(41);
    assert_eq!(
        check::<Bounds>(&platform, late.clone(), "c", Duration::from_secs(5))
            .await
            .expect("verdict")
            .verdict,
        Verdict::Inconsistent
    );
    assert_eq!(
        check::<Awcs>(&platform, late, "e", Duration::from_secs(10))
            .await
            .expect("verdict")
            .verdict,
        Verdict::Inconsistent
    );
    assert_eq!(platform.stats().lost.load(Ordering::Relaxed), 0);
}

#[actix::test]
async fn awcs_agents_colour_a_graph() {
    let platform = Platform::start(PlatformConfig::named("g"));
    let mut p = Problem::default();
    let v: Vec<Var> = (0..9)
        .map(|i| p.var(format!("x{i}"), i % 3, 0, 2))
        .collect();
    for (a, b) in [
        (0, 1),
        (1, 2),
        (2, 0),
        (3, 4),
        (4, 5),
        (5, 3),
        (0, 3),
        (1, 4),
        (2, 5),
        (6, 0),
        (7, 1),
        (8, 2),
    ] {
        p.constrain(Constraint::Linear {
            expr: Linear {
                terms: vec![(1, v[a]), (-1, v[b])],
                constant: 0,
            },
            cmp: Cmp::Ne,
        });
    }
    let r = check::<Awcs>(&platform, p.clone(), "n", Duration::from_secs(10))
        .await
        .expect("verdict");
    let Verdict::Consistent(a) = &r.verdict else {
        panic!("3-colourable: {r:?}")
    };
    verify(&p, a).expect("valid colouring");
    assert!(r.messages.by_kind.get("ok?").copied().unwrap_or(0) > 0);
}

#[actix::test]
async fn problems_a_strategy_cannot_take_are_errors_not_hangs() {
    let platform = Platform::start(PlatformConfig::named("h"));
    let mut p = Problem::default();
    let x = p.var("x", 0, 0, 3);
    let y = p.var("y", 1, 0, 3);
    p.constrain(Constraint::Linear {
        expr: Linear {
            terms: vec![(2, x), (1, y)],
            constant: -3,
        },
        cmp: Cmp::Eq,
    });
    let e = check::<Bounds>(&platform, p, "z", Duration::from_secs(2))
        .await
        .expect_err("not temporal");
    assert!(e.to_string().contains("difference constraint"), "{e}");
}
