//! Mixed initiative by agents (issue 14): the operator's judge sees each proposal before
//! it is executed; it rejects with a reason (the next consistent allocation follows), or
//! rejects and adds a deadline (section 6.3.2: the delegator allocates again under it);
//! every rejection reaches the platforms as `reject-proposal` with the reason.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use rade_acl::protocol::monitor::check_trace;
use rade_acl::Performative;
use rade_agents::delegation::operator::scripted;
use rade_agents::delegation::{Judge, Verdict};
use rade_agents::interface::approve_all;
use rade_allocate::AuctionStrategy;
use rade_ontology::AllocateRequest;
use rade_platforms::carrier::Instance;
use rade_runtime::{Platform, PlatformConfig};

mod common;

fn instance(name: &str) -> Instance {
    let path = format!("{}/data/carrier/{name}", env!("CARGO_MANIFEST_DIR"));
    Instance::from_json(&std::fs::read_to_string(path).expect("instance")).expect("loads")
}

/// `instance`'s team with an operator judging by `judge`, recording each proposal's
/// makespan in `seen`.
async fn team_judged(
    name: &str,
    inst: &Instance,
    judge: Judge,
    seen: Arc<Mutex<Vec<i64>>>,
) -> (Platform, rade_acl::AgentId) {
    let p = Platform::start(PlatformConfig::named(name).sniffing());
    rade_df::start(&p).expect("df");
    let model = Arc::new(rade_platforms::carrier::Model::owned(inst.clone()));
    let knowledge = Arc::new(rade_platforms::told::CarrierKnowledge::new(inst));
    for i in 0..inst.platforms.len() {
        rade_agents::team::spawn_platform(
            &p,
            model.clone(),
            knowledge.clone(),
            i,
            approve_all(),
            rade_agents::resource::Publish::Specification,
            Box::new(rade_agents::execution::AsPlanned),
        )
        .expect("a platform");
    }
    let mut judge = judge;
    let watching: Judge = Box::new(move |proposal| {
        seen.lock().expect("lock").push(proposal.makespan);
        judge(proposal)
    });
    let op = rade_agents::team::spawn_operator_with(&p, "OP", knowledge, watching)
        .expect("the operator");
    common::registered(&p, inst.platforms.len()).await;
    (p, op)
}

fn request(inst: &Instance) -> AllocateRequest {
    let mut req = AllocateRequest::new(rade_tst::print(&inst.tst()));
    req.strategy = Some(AuctionStrategy::MarginalCost);
    req.steer = false;
    req.improve = Duration::ZERO;
    req
}

#[actix::test]
async fn a_deadline_added_on_rejection_is_met_by_allocating_again() {
    let inst = instance("C2-P3.json");
    let seen = Arc::new(Mutex::new(Vec::new()));
    let judge = scripted([Verdict::Deadline {
        deadline: 200,
        reason: "the mission must end within 200".into(),
    }]);
    let (p, op) = team_judged("op-deadline", &inst, judge, seen.clone()).await;
    let (r, _) = common::ask(&p, &op, &request(&inst), Duration::from_secs(60)).await;
    let seen = seen.lock().expect("lock").clone();
    // Marginal-cost auctions give 223 unbounded; the operator asks for 200 at most.
    assert_eq!(seen.first(), Some(&223), "{seen:?}");
    assert!(r.allocated, "{r:?}");
    let m = r.makespan.expect("a makespan");
    assert!(m <= 200, "{m}");
    assert_eq!(seen.last(), Some(&m));
    assert_eq!(r.delegations, 2, "the first refused, the second taken");
    assert_eq!(r.refused, 1);
    // The platforms were told why.
    let trace = p.trace();
    let rejected: Vec<String> = trace
        .iter()
        .filter(|e| e.msg.performative == Performative::RejectProposal)
        .filter_map(|e| e.msg.content.clone())
        .collect();
    assert!(
        rejected.iter().any(|c| c.contains("within 200")),
        "{rejected:?}"
    );
    // The allocation keeps the benchmark's rules and the deadline.
    let assignment = common::assignment_of(&inst, &r.nodes);
    let (recomputed, _) =
        rade_platforms::carrier::recompute(&inst, &assignment).expect("a schedule");
    assert_eq!(Some(recomputed), r.makespan);
    let msgs: Vec<_> = trace.into_iter().map(|e| e.msg).collect();
    for c in check_trace(&msgs) {
        assert!(c.is_ok(), "{c}");
    }
    p.shutdown();
}

#[actix::test]
async fn a_rejection_takes_the_next_consistent_allocation_and_an_impossible_deadline_says_so() {
    let inst = instance("C2-P3.json");
    let seen = Arc::new(Mutex::new(Vec::new()));
    let judge = scripted([Verdict::Reject("not this one".into())]);
    let (p, op) = team_judged("op-next", &inst, judge, seen.clone()).await;
    let (r, _) = common::ask(&p, &op, &request(&inst), Duration::from_secs(60)).await;
    assert!(r.allocated);
    assert_eq!((r.delegations, r.refused), (2, 1));
    assert_eq!(seen.lock().expect("lock").len(), 2);
    p.shutdown();

    // 100 is below C2-P3's tightest (181): after the rejection nothing is allocated, and
    // the answer says the search was complete.
    let seen = Arc::new(Mutex::new(Vec::new()));
    let judge = scripted([Verdict::Deadline {
        deadline: 100,
        reason: "100 at most".into(),
    }]);
    let (p, op) = team_judged("op-impossible", &inst, judge, seen.clone()).await;
    let (r, _) = common::ask(&p, &op, &request(&inst), Duration::from_secs(60)).await;
    assert!(!r.allocated && r.complete, "{r:?}");
    assert_eq!(seen.lock().expect("lock").len(), 1);
    p.shutdown();
}
