//! What a delegator knows of other platforms is what they publish in the DF (issue 12,
//! item 1): with every specification published the agents find the same tightest
//! allocation as the search alone over the instance file; with one platform publishing only
//! its capabilities they still allocate soundly (every stated time is the platforms' own);
//! and a delegator that cannot hear from the DF refuses rather than guesses.

mod common;

use std::sync::Arc;
use std::time::Duration;

use rade_acl::Performative as P;
use rade_agents::interface::approve_all;
use rade_agents::resource::Publish;
use rade_ontology::{AllocateRequest, AllocationResult};
use rade_platforms::carrier::{canonical, recompute, Instance, Model};
use rade_platforms::told::CarrierKnowledge;
use rade_runtime::{Platform, PlatformConfig};

const WAIT: Duration = Duration::from_secs(120);

/// The tightest makespan by the search alone over the instance file (every platform's
/// exact model): lower the bound until no allocation meets it.
fn tightest_alone(instance: &Instance) -> i64 {
    use rade_allocate::{Outcome, Search, Settings};
    let model = Model::new(instance);
    let tst = instance.tst();
    let mut bound = None;
    let mut best = None;
    loop {
        let settings = Settings {
            bound,
            time_limit: Duration::from_secs(60),
            ..Settings::default()
        };
        match Search::new(&model, &tst, settings).expect("search").run() {
            Outcome::Allocated { makespan, .. } => {
                best = Some(makespan);
                bound = Some(makespan - 1);
            }
            Outcome::Infeasible => return best.expect("allocatable"),
            Outcome::Stopped => panic!("the search alone did not finish"),
        }
    }
}

/// Allocates `instance`'s TST by agents, platform `p` publishing `publish(p)`.
async fn by_agents(
    name: &str,
    instance: &Instance,
    req: AllocateRequest,
    publish: impl Fn(usize) -> Publish,
) -> (Platform, AllocationResult) {
    let p = Platform::start(PlatformConfig::named(name).sniffing());
    rade_df::start(&p).expect("df");
    let op = rade_agents::team::spawn_team_publishing(
        &p,
        Arc::new(Model::owned(instance.clone())),
        Arc::new(CarrierKnowledge::new(instance)),
        |_| approve_all(),
        publish,
        "OP",
    )
    .expect("the agents start");
    common::registered(&p, instance.platforms.len()).await;
    let (r, _) = common::ask(&p, &op, &req, WAIT).await;
    (p, r)
}

/// The stated schedule is the one the benchmark's rules give the assignment.
fn stated_is_real(instance: &Instance, r: &AllocationResult) -> i64 {
    let assignment = common::assignment_of(instance, &r.nodes);
    let (makespan, times) = recompute(instance, &assignment).expect("a valid allocation");
    let leaves: Vec<String> = instance
        .tst()
        .walk()
        .into_iter()
        .filter(|n| n.is_leaf())
        .map(|n| n.name.clone())
        .collect();
    for (leaf, (s, e)) in leaves.iter().zip(&times) {
        let entry = r.nodes.iter().find(|x| &x.node == leaf).expect("leaf");
        // Each leaf is stated to last at least what the rules say, and never to end
        // before it could.
        assert!(
            entry.end - entry.start >= e - s,
            "{leaf}: {entry:?} vs {s}..{e}"
        );
    }
    assert!(
        r.makespan.is_some_and(|m| m >= makespan),
        "{r:?} vs {makespan}"
    );
    makespan
}

#[actix::test]
async fn told_only_what_they_publish_the_agents_find_the_tightest_of_c2_p3() {
    let instance = canonical(2, 3);
    let tightest = tightest_alone(&instance);
    let mut req = AllocateRequest::new(rade_tst::print(&instance.tst()));
    req.tightest = true;
    req.time_limit = Duration::from_secs(60);
    let (p, r) = by_agents("told", &instance, req, |_| Publish::Specification).await;
    assert!(r.allocated, "{r:?}");
    assert_eq!(r.makespan, Some(tightest), "{r:?}");
    assert_eq!(r.tightest_proven, Some(true), "{r:?}");
    assert!(!r.rescheduled);
    assert_eq!(stated_is_real(&instance, &r), tightest);
    common::conforms(&p);
}

#[actix::test]
async fn a_platform_that_publishes_less_is_allocated_soundly() {
    let instance = canonical(2, 3);
    let tightest = tightest_alone(&instance);
    let mut req = AllocateRequest::new(rade_tst::print(&instance.tst()));
    req.tightest = true;
    req.time_limit = Duration::from_secs(60);
    // P2 publishes its capabilities only: the delegators know its durations as lower
    // bounds (its legs free), and its bids and own constraints give the rest.
    let publish = |p: usize| {
        if p == 2 {
            Publish::Capabilities
        } else {
            Publish::Specification
        }
    };
    let (p, r) = by_agents("less", &instance, req, publish).await;
    assert!(r.allocated, "{r:?}");
    assert!(stated_is_real(&instance, &r) >= tightest);
    // Weaker bounds, the same answer: a proof, when the time allowed one, is of the tightest.
    if r.tightest_proven == Some(true) {
        assert_eq!(r.makespan, Some(tightest), "{r:?}");
    }
    assert!(
        r.nodes.iter().any(|e| e.platform == "P2"),
        "P2 is still a candidate: {r:?}"
    );
    common::conforms(&p);
}

#[actix::test]
async fn a_delegator_that_cannot_hear_from_the_df_refuses() {
    // No DF on this agent platform: the delegator's subscription fails.
    let p = Platform::start(PlatformConfig::named("nodf"));
    let instance = canonical(1, 2);
    let op =
        rade_agents::team::spawn_operator(&p, "OP", Arc::new(CarrierKnowledge::new(&instance)))
            .expect("spawned");
    actix::clock::sleep(Duration::from_millis(100)).await;
    let req = AllocateRequest::new(rade_tst::print(&instance.tst()));
    let answer = p
        .request(
            rade_ontology::resource::request(&op, req.to_act()),
            Duration::from_secs(10),
        )
        .await
        .expect("an answer");
    assert_eq!(
        answer.performative,
        P::Refuse,
        "{}",
        answer.to_fipa_string()
    );
    assert!(answer
        .content
        .unwrap_or_default()
        .contains("the DF did not describe the team"));
}
