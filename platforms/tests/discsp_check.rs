//! The DisCSP check runs on the platforms' own constraints and can say no (issue 12, item
//! 2): a booking the delegator does not know of (another mission's) makes the check reject
//! an allocation that needs the busy platform within the bound, and the search goes on to
//! one that does not; without a bound the allocation stands with the platforms' later
//! schedule.

mod common;

use std::time::Duration;

use rade_acl::Performative as P;
use rade_allocate::AuctionStrategy;
use rade_allocate::Entry;
use rade_ontology::resource::{book_act, request};
use rade_ontology::{AllocateRequest, AllocationResult, DisCspMode};
use rade_platforms::carrier::{canonical, Instance};

const WAIT: Duration = Duration::from_secs(20);

/// Two boxes loaded concurrently: each by P0 or P1; the root only by P0 (it coordinates).
const TST: &str =
    "root(TS, TE) = concurrent { a(TS1, TE1) = load-box(0, 0) ; b(TS2, TE2) = load-box(0, 1) }";

/// Another mission's task keeps P1 busy until this time.
const BUSY: i64 = 10_000;

fn platform_of<'a>(r: &'a AllocationResult, node: &str) -> &'a Entry {
    r.nodes.iter().find(|e| e.node == node).expect("the node")
}

/// A team for C1-P2 in which P1's resource agent has booked another mission's task until
/// [`BUSY`]; the delegator is not told.
async fn busy_team(name: &str) -> (rade_runtime::Platform, rade_acl::AgentId, Instance) {
    let mut instance = canonical(1, 2);
    // P0 starts far from the boxes, so that by its bids P1 (where its other mission leaves
    // it, at the carrier) is the cheaper for a box.
    instance.platforms[0].start = [400.0, 400.0];
    let (p, op) = common::team(name, &instance, |_| rade_agents::interface::approve_all()).await;
    let other = rade_tst::parse("elsewhere(TS, TE) = load-box(0, 3)").expect("a TST");
    let to = rade_acl::AgentId::new(p.full_name("P1-resource"));
    let booked = p
        .request(request(&to, book_act(&other, 0, BUSY)), WAIT)
        .await
        .expect("an answer");
    assert_eq!(
        booked.performative,
        P::Inform,
        "{}",
        booked.to_fipa_string()
    );
    (p, op, instance)
}

#[actix::test]
async fn a_private_booking_makes_the_check_reject_and_the_search_go_on() {
    let (p, op, instance) = busy_team("busy").await;
    // What P0 alone needs for both boxes: the bound, so that an allocation within it
    // exists (all on P0) and the faster ones the delegator prefers (one box each) use P1.
    let jobs = instance.jobs();
    let d_a = instance.duration(0, instance.platforms[0].start, &jobs[0]);
    let alone = d_a + instance.duration(0, jobs[0].to, &jobs[1]);
    let mut req = AllocateRequest::new(TST.to_string());
    req.strategy = Some(AuctionStrategy::MarginalCost);
    req.bound = Some(alone);
    req.discsp = DisCspMode::Final;
    let (r, _) = common::ask(&p, &op, &req, WAIT).await;
    assert!(r.allocated, "{r:?}");
    assert!(r.check_rejections >= 1, "the check never said no: {r:?}");
    // Rejected before they were offered: one delegation, of the allocation that stood.
    assert_eq!((r.delegations, r.refused), (1, 0), "{r:?}");
    assert!(!r.rescheduled);
    for node in ["a", "b"] {
        assert_eq!(platform_of(&r, node).platform, "P0", "{r:?}");
    }
    assert!(r.makespan.is_some_and(|m| m <= alone), "{r:?}");
    common::conforms(&p);
}

#[actix::test]
async fn without_a_bound_the_platforms_later_schedule_stands() {
    let (p, op, _) = busy_team("later").await;
    let mut req = AllocateRequest::new(TST.to_string());
    req.strategy = Some(AuctionStrategy::MarginalCost);
    req.discsp = DisCspMode::Final;
    // Marginal cost ranks by the bids' costs, which do not say when P1 is free: a box goes
    // to P1, whose own constraints then move it after its other mission.
    let (r, _) = common::ask(&p, &op, &req, WAIT).await;
    assert!(r.allocated, "{r:?}");
    let on_p1: Vec<&Entry> = r.nodes.iter().filter(|e| e.platform == "P1").collect();
    assert!(!on_p1.is_empty(), "{r:?}");
    assert!(r.rescheduled, "{r:?}");
    for e in &on_p1 {
        assert!(e.start >= BUSY, "{e:?} starts while P1 is busy");
    }
    assert!(r.makespan.is_some_and(|m| m > BUSY), "{r:?}");
    assert_eq!(r.makespan, Some(platform_of(&r, "root").end));
    // What P1 booked is the platforms' schedule, not the delegator's.
    let to = rade_acl::AgentId::new(p.full_name("P1-resource"));
    let list = p
        .request(
            request(
                &to,
                rade_acl::Expr::list([rade_acl::Expr::word("bookings")]),
            ),
            WAIT,
        )
        .await
        .expect("an answer");
    let text = list.content.unwrap_or_default();
    for e in &on_p1 {
        assert!(
            text.contains(&format!(":node {} :start {}", e.node, e.start)),
            "{text}"
        );
    }
    common::conforms(&p);
}

/// `private_bookings.json`: P0, the fastest for AreaA, is busy until 120 with a booking it
/// honours and does not publish; the bound is 60. The search alone (which sees only what
/// is published) puts AreaA on P0; by agents, the platforms' DisCSP check says no, each
/// step (the step fails and the search backtracks) or before delegating (the next
/// allocation), and the allocation that stands keeps every platform's own constraints.
#[actix::test]
async fn private_bookings_are_rejected_by_the_check_then_allocated_around() {
    use rade_agents::resource::Publish;
    use rade_allocate::{Outcome, Search, Settings};
    use std::sync::Arc;
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/data/scenarios/private_bookings.json"
    ))
    .expect("reads");
    let loaded = rade_platforms::scenario::Scenario::load(&text).expect("loads");
    assert_eq!(
        rade_tst::PlatformModel::private_bookings(&loaded, 0),
        vec![(0, 120)]
    );
    let settings = Settings {
        strategy: AuctionStrategy::MarginalCost,
        steer: false,
        bound: loaded.scenario.bound,
        ..Settings::default()
    };
    let tst = loaded.tst.clone();
    let Outcome::Allocated { nodes, .. } = Search::new(&loaded, &tst, settings)
        .expect("searchable")
        .run()
    else {
        panic!("the search alone allocates")
    };
    assert_eq!(nodes[1].platform, 0, "alone, AreaA goes to P0: {nodes:?}");
    for (mode, publish, awcs) in [
        (DisCspMode::Final, Publish::Specification, false),
        (DisCspMode::EachStep, Publish::Specification, false),
        (DisCspMode::EachStep, Publish::Capabilities, true),
    ] {
        let p = rade_runtime::Platform::start(rade_runtime::PlatformConfig::named("private"));
        rade_df::start(&p).expect("df");
        let op = rade_agents::team::spawn_team_publishing(
            &p,
            Arc::new(loaded.clone()),
            Arc::new(rade_platforms::told::ScenarioKnowledge::new(&loaded)),
            |_| rade_agents::interface::approve_all(),
            |_| publish,
            "OP",
        )
        .expect("the agents start");
        common::registered(&p, 3).await;
        let mut req = AllocateRequest::new(rade_tst::print(&loaded.tst));
        req.strategy = Some(AuctionStrategy::MarginalCost);
        req.steer = false;
        req.bound = loaded.scenario.bound;
        req.discsp = mode;
        req.awcs = awcs;
        let (r, _) = common::ask(&p, &op, &req, WAIT).await;
        let what = format!("{mode:?} {publish:?}");
        assert!(r.allocated, "{what}: {r:?}");
        assert!(r.check_rejections >= 1, "{what}: the check never said no");
        let a = platform_of(&r, "tau1");
        assert_ne!(a.platform, "P0", "{what}: {r:?}");
        // Every leaf on P0 starts after its private booking; every one ends by the bound.
        for e in r.nodes.iter().filter(|e| e.node != "tau0") {
            assert!(e.platform != "P0" || e.start >= 120, "{what}: {e:?}");
            assert!(e.end <= 60, "{what}: {e:?}");
        }
        assert!(!r.rescheduled, "{what}");
        if awcs {
            assert!(r.awcs_invocations >= 2, "{what}: {r:?}");
        }
        common::conforms(&p);
        let _ = p.shutdown_and_wait(Duration::from_secs(5)).await;
    }
}
