//! AllocateTST distributed over the agents by who is in charge (thesis section 4.5;
//! the activations are rade's subtree activations, not section 5.4.9's failure-point
//! protocol): the operator allocates the root to a coordinator and asks it, by the subtree
//! allocation protocol (`rade-allocation`), to allocate the subtree; a coordinator does the
//! same with composite children it allocates to others, and a failure that depends on a
//! subtree sends its allocator an activation. The verdicts equal the search alone's, every
//! conversation passes the conformance monitor, and bad protocol messages get clear
//! refusals while the agents go on working.

use std::time::Duration;

use rade_acl::{content, AclMessage, AgentId, Performative as P};
use rade_agents::interface::approve_all;
use rade_agents::team::MessageCounts;
use rade_allocate::{tightest, AuctionStrategy, Backtracking, Outcome, Search, Settings};
use rade_ontology::subtree::{activate_act, ALLOCATION_ONTOLOGY};
use rade_ontology::{names, AllocateRequest, AllocationResult};
use rade_platforms::carrier::{canonical, recompute, Instance, Model};
use rade_runtime::Platform;

mod common;

use common::{all_coordinate, assignment_of, conforms};

const WAIT: Duration = Duration::from_secs(30);

async fn team(instance: &Instance) -> (Platform, AgentId) {
    common::team("t", instance, |_| approve_all()).await
}

async fn ask(p: &Platform, op: &AgentId, req: &AllocateRequest) -> AllocationResult {
    common::ask(p, op, req, WAIT).await.0
}

#[actix::test]
async fn platforms_in_charge_of_subtrees_reach_the_verdicts_of_the_search_alone() {
    let instance = all_coordinate(canonical(2, 2));
    let settings = Settings {
        strategy: AuctionStrategy::EarliestFinish,
        time_limit: Duration::from_secs(60),
        ..Settings::default()
    };
    let t = tightest(&Model::new(&instance), &instance.tst(), settings).expect("searchable");
    assert!(t.proven);
    let Outcome::Allocated {
        makespan: tight, ..
    } = t.best
    else {
        panic!("allocates")
    };
    let (mut delegated, mut activated, mut activate_messages) = (0, 0, 0);
    for backtracking in [Backtracking::Chronological, Backtracking::Backjumping] {
        for bound in [tight, tight - 1] {
            let (p, op) = team(&instance).await;
            let mut req = AllocateRequest::new(rade_tst::print(&instance.tst()));
            req.strategy = Some(AuctionStrategy::EarliestFinish);
            req.backtracking = backtracking;
            req.bound = Some(bound);
            let r = ask(&p, &op, &req).await;
            // The same search alone, distributed in one thread.
            let model = Model::new(&instance);
            let tst = instance.tst();
            let mut alone = Search::new(
                &model,
                &tst,
                Settings {
                    backtracking,
                    bound: Some(bound),
                    ..settings
                },
            )
            .expect("searchable");
            alone.in_charge(None);
            let want = alone.run();
            assert!(r.complete, "{backtracking:?} {bound}: {r:?}");
            match want {
                Outcome::Allocated { makespan, .. } => {
                    assert!(r.allocated, "{backtracking:?} {bound}");
                    assert_eq!(r.makespan, Some(makespan), "{backtracking:?} {bound}");
                    let (mk, _) =
                        recompute(&instance, &assignment_of(&instance, &r.nodes)).expect("valid");
                    assert_eq!(Some(mk), r.makespan);
                }
                Outcome::Infeasible => assert!(!r.allocated, "{backtracking:?} {bound}"),
                Outcome::Stopped => panic!("stopped"),
            }
            // The agents did the work of the distributed search alone.
            let work = alone.total_counters();
            assert_eq!(
                r.counters.subtree_delegations, work.subtree_delegations,
                "{backtracking:?} {bound}"
            );
            assert_eq!(r.counters.activations, work.activations);
            delegated += r.counters.subtree_delegations;
            activated += r.counters.activations;
            let trace = conforms(&p);
            activate_messages += trace
                .iter()
                .filter(|m| {
                    m.performative == P::Request
                        && m.ontology.as_deref() == Some(ALLOCATION_ONTOLOGY)
                        && m.content
                            .as_deref()
                            .is_some_and(|c| c.contains("(activate "))
                })
                .count();
            let counts = MessageCounts::of(&trace);
            assert!(counts.delegation > 0, "{counts:?}");
            p.shutdown();
        }
    }
    assert!(delegated > 4, "{delegated} subtrees delegated in 4 runs");
    assert!(activated > 0, "no allocator was activated");
    // Each activation is a request over ACL, relayed by the allocator's interface.
    assert!(
        activate_messages as u64 >= 2 * activated,
        "{activate_messages} for {activated}"
    );
}

#[actix::test]
async fn in_charge_and_one_delegator_find_the_same_allocation() {
    let instance = canonical(2, 3);
    let mut got = Vec::new();
    for in_charge in [true, false] {
        let (p, op) = team(&instance).await;
        let mut req = AllocateRequest::new(rade_tst::print(&instance.tst()));
        req.strategy = Some(AuctionStrategy::Lookahead);
        req.in_charge = in_charge;
        let r = ask(&p, &op, &req).await;
        assert!(r.allocated && r.complete);
        // Only P0 coordinates: in charge, the operator delegates the root's subtree once.
        assert_eq!(
            r.counters.subtree_delegations,
            u64::from(in_charge),
            "{r:?}"
        );
        conforms(&p);
        got.push(r.nodes);
        p.shutdown();
    }
    assert_eq!(got[0], got[1]);
}

#[actix::test]
async fn bad_subtree_protocol_messages_are_refused_and_the_agents_keep_working() {
    let instance = canonical(1, 2);
    let (p, op) = team(&instance).await;
    let iface = AgentId::new(p.full_name(&names::interface("P0")));
    let send = |act: rade_acl::Expr| {
        AclMessage::new(P::Request)
            .with_receiver(iface.clone())
            .with_protocol("fipa-request")
            .with_language(content::SL0)
            .with_ontology(ALLOCATION_ONTOLOGY)
            .with_content(content::content_of([content::action(&iface, act)]))
    };
    let parse = |s: &str| content::terms(s).expect("parses").remove(0);
    let cases = [
        (activate_act(99, &[]), "no subtree search 99"),
        (parse("(release :handle 5)"), "no subtree search 5"),
        (parse("(allocate-subtree :root tau0)"), ":request"),
        (parse("(activate :handle x)"), ":handle"),
    ];
    for (act, says) in cases {
        let a = p.request(send(act), WAIT).await.expect("an answer");
        assert_eq!(a.performative, P::Refuse, "{}", a.to_fipa_string());
        assert!(
            a.content.as_deref().unwrap_or("").contains(says),
            "{says}: {}",
            a.to_fipa_string()
        );
    }
    // A subtree request whose allocation does not match the TST.
    let mut req = AllocateRequest::new(rade_tst::print(&instance.tst()));
    req.strategy = Some(AuctionStrategy::Lookahead);
    let wrong = rade_ontology::subtree::SubtreeRequest {
        request: req.clone(),
        root: "no-such-node".into(),
        given: Vec::new(),
        discrepancies: None,
        keep: Duration::from_secs(1),
        job: "test#1".into(),
        fixed: Vec::new(),
    };
    let a = p
        .request(send(wrong.to_act()), WAIT)
        .await
        .expect("an answer");
    assert_eq!(a.performative, P::Refuse);
    assert!(a
        .content
        .unwrap_or_default()
        .contains("no node no-such-node"));
    // The team still allocates.
    let r = ask(&p, &op, &req).await;
    assert!(r.allocated);
    conforms(&p);
    p.shutdown();
}

/// The anytime improvement by agents searches neighbourhoods of the best allocation (in
/// charge: P0 searches each with the other leaves fixed, `:fixed` in its subtree request):
/// valid, and never worse than the portfolio alone.
#[actix::test]
async fn the_improvement_by_agents_is_valid_and_never_worse() {
    let instance = canonical(3, 4);
    let mut req = AllocateRequest::new(rade_tst::print(&instance.tst()));
    let mut results = Vec::new();
    // A fresh team each time: the first allocation's bookings stay on the platforms.
    for improve in [Duration::ZERO, Duration::from_millis(500)] {
        let (p, op) = team(&instance).await;
        req.improve = improve;
        let r = ask(&p, &op, &req).await;
        let (mk, _) = recompute(&instance, &assignment_of(&instance, &r.nodes)).expect("valid");
        assert_eq!(Some(mk), r.makespan);
        conforms(&p);
        p.shutdown();
        results.push(r);
    }
    let (portfolio, improved) = (&results[0], &results[1]);
    assert!(improved.makespan <= portfolio.makespan);
    assert!(
        improved.counters.subtree_delegations > portfolio.counters.subtree_delegations,
        "each neighbourhood is a subtree search of P0"
    );
}
