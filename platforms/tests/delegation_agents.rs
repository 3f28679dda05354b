//! AllocateTST run by agents: an operator's delegation agent allocates a carrier instance by
//! capability lookups in the DF, auctions among the platforms' resource agents and the
//! recursive Delegation Protocol through every platform's interface. The allocation equals
//! the one the same search finds alone, the platforms' resource databases and execution
//! agents hold exactly their tasks, and every conversation passes the conformance monitor.

use std::time::Duration;

use rade_acl::{AclMessage, AgentId, Performative as P};
use rade_agents::interface::{approve_all, only_from};
use rade_agents::team::MessageCounts;
use rade_allocate::{AuctionStrategy, Backtracking, Outcome, Search, Settings};
use rade_ontology::execution::tasks_act;
use rade_ontology::resource::request;
use rade_ontology::{names, AllocateRequest, AllocationResult};
use rade_platforms::carrier::{canonical, recompute, Instance, Model};
use rade_runtime::Platform;

mod common;

use common::{assignment_of, conforms};

const WAIT: Duration = Duration::from_secs(20);

struct Run {
    platform: Platform,
    result: AllocationResult,
    answer: AclMessage,
}

async fn allocate(
    instance: &Instance,
    req: AllocateRequest,
    approval: impl Fn(usize) -> rade_agents::interface::Approval,
) -> Run {
    let (p, op) = common::team("t", instance, approval).await;
    let (result, answer) = common::ask(&p, &op, &req, WAIT).await;
    Run {
        platform: p,
        result,
        answer,
    }
}

fn central(instance: &Instance, strategy: AuctionStrategy, bound: Option<i64>) -> Outcome {
    let model = Model::new(instance);
    let tst = instance.tst();
    let mut s = Search::new(
        &model,
        &tst,
        Settings {
            strategy,
            bound,
            ..Settings::default()
        },
    )
    .expect("search");
    s.run()
}

#[actix::test]
async fn agents_find_the_allocation_the_search_finds_alone() {
    for (x, y) in [(1, 2), (2, 3)] {
        let instance = canonical(x, y);
        for strategy in [
            AuctionStrategy::MarginalCost,
            AuctionStrategy::EarliestFinish,
            AuctionStrategy::Lookahead,
        ] {
            let mut req = AllocateRequest::new(rade_tst::print(&instance.tst()));
            req.strategy = Some(strategy);
            let run = allocate(&instance, req, |_| approve_all()).await;
            let Outcome::Allocated { nodes, makespan } = central(&instance, strategy, None) else {
                panic!("the central search allocates");
            };
            let r = &run.result;
            assert!(r.allocated && r.complete, "{}: {r:?}", instance.name);
            assert_eq!(
                r.makespan,
                Some(makespan),
                "{} {}",
                instance.name,
                strategy.name()
            );
            let got: Vec<(String, String, i64, i64)> = r
                .nodes
                .iter()
                .map(|e| (e.node.clone(), e.platform.clone(), e.start, e.end))
                .collect();
            let want: Vec<(String, String, i64, i64)> = nodes
                .iter()
                .map(|a| {
                    (
                        a.node.clone(),
                        instance.platforms[a.platform].id.clone(),
                        a.start,
                        a.end,
                    )
                })
                .collect();
            assert_eq!(got, want, "{} {}", instance.name, strategy.name());
            assert_eq!(r.delegations, 1);
            // The schedule is valid by the README's rules.
            let assignment = assignment_of(&instance, &r.nodes);
            let (mk, _) = recompute(&instance, &assignment).expect("valid");
            assert_eq!(Some(mk), r.makespan);

            // Every platform's execution agent holds exactly its leaves and composite nodes.
            for plat in &instance.platforms {
                let exec = AgentId::new(run.platform.full_name(&names::execution(&plat.id)));
                let a = run
                    .platform
                    .request(request(&exec, tasks_act()), WAIT)
                    .await
                    .expect("tasks");
                let text = a.content.unwrap_or_default();
                let mine = r.nodes.iter().filter(|e| e.platform == plat.id).count();
                assert_eq!(text.matches("(task ").count(), mine, "{}: {text}", plat.id);
            }
            let trace: Vec<AclMessage> = run.platform.trace().into_iter().map(|e| e.msg).collect();
            let counts = MessageCounts::of(&trace);
            assert!(counts.auction > 0 && counts.delegation > 0, "{counts:?}");
            assert!(counts.lookup > 0);
            // One distributed check of the allocation, by every platform's DisCSP node.
            assert_eq!(r.discsp_checks, 1);
            assert!(counts.constraint > 0, "{counts:?}");
            // A leaf-by-leaf delegation: a cfp, propose, accept and inform per sub-TST
            // handed to another platform, each relayed by the interface (counted once,
            // between the two platforms' agents); and the root's subtree asked of P0 and
            // released at the end (a request and its inform each).
            assert_eq!(counts.delegation % 4, 0, "{counts:?}");
            conforms(&run.platform);
            run.platform.shutdown();
        }
    }
}

#[actix::test]
async fn a_bound_no_allocation_meets_is_reported_after_a_complete_search() {
    let instance = canonical(1, 2);
    let Outcome::Allocated { makespan, .. } = central(&instance, AuctionStrategy::Lookahead, None)
    else {
        panic!("allocates");
    };
    let mut req = AllocateRequest::new(rade_tst::print(&instance.tst()));
    req.tightest = true;
    req.backtracking = Backtracking::Chronological;
    let run = allocate(&instance, req, |_| approve_all()).await;
    let tight = run.result.makespan.expect("allocated");
    assert!(tight <= makespan);
    assert_eq!(run.result.tightest_proven, Some(true));
    run.platform.shutdown();

    let mut below = AllocateRequest::new(rade_tst::print(&instance.tst()));
    below.bound = Some(tight - 1);
    let run = allocate(&instance, below, |_| approve_all()).await;
    assert!(
        !run.result.allocated && run.result.complete,
        "{:?}",
        run.result
    );
    assert!(run
        .answer
        .content
        .unwrap_or_default()
        .contains(":allocated false"));
    conforms(&run.platform);
    run.platform.shutdown();
}

#[actix::test]
async fn a_platform_whose_owner_refuses_is_left_out_of_the_auction() {
    // P1's owner admits only some other operator: it refuses every bid, so the allocation
    // uses the other platforms only and still succeeds.
    let instance = canonical(2, 3);
    let mut req = AllocateRequest::new(rade_tst::print(&instance.tst()));
    req.strategy = Some(AuctionStrategy::EarliestFinish);
    let run = allocate(&instance, req, |i| {
        if i == 1 {
            only_from(vec!["OP2-delegation@t".into()])
        } else {
            approve_all()
        }
    })
    .await;
    assert!(run.result.allocated);
    let p1 = &instance.platforms[1].id;
    assert!(
        run.result.nodes.iter().all(|e| &e.platform != p1),
        "{:?}",
        run.result.nodes
    );
    let trace: Vec<AclMessage> = run.platform.trace().into_iter().map(|e| e.msg).collect();
    assert!(
        trace
            .iter()
            .any(|m| m.performative == P::Refuse
                && m.sender_name().starts_with(&names::interface(p1)))
    );
    conforms(&run.platform);
    run.platform.shutdown();
}

#[actix::test]
async fn a_refused_delegation_makes_the_delegator_take_the_next_allocation() {
    // The owner of the platform the root goes to turns down the first delegation it sees
    // (bids pass): the delegator must offer the next consistent allocation, which it takes.
    let instance = canonical(1, 2);
    let Outcome::Allocated { nodes, .. } = central(&instance, AuctionStrategy::MarginalCost, None)
    else {
        panic!("allocates");
    };
    let root_platform = nodes[0].platform;
    let mut req = AllocateRequest::new(rade_tst::print(&instance.tst()));
    req.strategy = Some(AuctionStrategy::MarginalCost);
    let run = allocate(&instance, req, |i| {
        if i != root_platform {
            return approve_all();
        }
        let seen = std::cell::Cell::new(false);
        Box::new(move |m: &AclMessage| {
            if m.performative == P::Cfp && !seen.replace(true) {
                Err("busy with another mission".into())
            } else {
                Ok(())
            }
        })
    })
    .await;
    let r = &run.result;
    assert!(r.allocated, "{r:?}");
    assert_eq!(r.delegations, 2, "{r:?}");
    assert_eq!((r.refused, r.capped), (1, false), "{r:?}");
    let trace: Vec<AclMessage> = run.platform.trace().into_iter().map(|e| e.msg).collect();
    assert!(trace.iter().any(|m| m.performative == P::Refuse
        && m.content
            .as_deref()
            .unwrap_or("")
            .contains("busy with another mission")));
    // The accepted allocation is the search's next one: it differs from the first.
    let first: Vec<(String, usize)> = nodes.iter().map(|a| (a.node.clone(), a.platform)).collect();
    let taken: Vec<(String, usize)> =
        rade_agents::delegation::allocated_of(&Model::new(&instance), &r.nodes)
            .into_iter()
            .map(|a| (a.node, a.platform))
            .collect();
    assert_ne!(first, taken);
    conforms(&run.platform);
    run.platform.shutdown();
}

#[actix::test]
async fn every_canonical_instance_allocates_by_agents_with_a_valid_schedule() {
    for x in 1..=4 {
        for y in 1..=4 {
            let instance = canonical(x, y);
            let mut req = AllocateRequest::new(rade_tst::print(&instance.tst()));
            req.strategy = Some(AuctionStrategy::EarliestFinish);
            let run = allocate(&instance, req, |_| approve_all()).await;
            let r = &run.result;
            assert!(r.allocated, "{}: {r:?}", instance.name);
            let tst = instance.tst();
            let assignment = assignment_of(&instance, &r.nodes);
            let (mk, schedule) = recompute(&instance, &assignment).expect("valid");
            assert_eq!(Some(mk), r.makespan, "{}", instance.name);
            let leaves: Vec<&rade_allocate::Entry> = tst
                .walk()
                .into_iter()
                .filter(|n| n.is_leaf())
                .filter_map(|leaf| r.nodes.iter().find(|e| e.node == leaf.name))
                .collect();
            for (e, (s, t)) in leaves.iter().zip(&schedule) {
                assert_eq!((e.start, e.end), (*s, *t), "{}: {}", instance.name, e.node);
            }
            conforms(&run.platform);
            run.platform.shutdown();
        }
    }
}

#[actix::test]
async fn with_a_bound_the_agents_allocate_at_the_tightest_and_prove_none_below() {
    for (x, y) in [(1, 1), (1, 2), (1, 3), (1, 4), (2, 2)] {
        let instance = canonical(x, y);
        let t =
            rade_allocate::tightest(&Model::new(&instance), &instance.tst(), Settings::default())
                .expect("searchable");
        assert!(t.proven);
        let Outcome::Allocated { makespan, .. } = t.best else {
            panic!("allocates");
        };
        for (bound, feasible) in [(makespan, true), (makespan - 1, false)] {
            let mut req = AllocateRequest::new(rade_tst::print(&instance.tst()));
            req.bound = Some(bound);
            let run = allocate(&instance, req, |_| approve_all()).await;
            let r = &run.result;
            assert_eq!(
                r.allocated, feasible,
                "{} bound {bound}: {r:?}",
                instance.name
            );
            assert!(r.complete);
            if feasible {
                assert!(r.makespan.is_some_and(|m| m <= bound));
            }
            run.platform.shutdown();
        }
    }
}

#[actix::test]
async fn the_platforms_discsp_nodes_can_check_every_allocation_step() {
    // With each-step checks (as the thesis does), every step's network is checked by the
    // platforms' DisCSP nodes and must agree with the delegator's (a disagreement fails the
    // job); the allocation is the same.
    let instance = canonical(2, 3);
    let mut req = AllocateRequest::new(rade_tst::print(&instance.tst()));
    req.strategy = Some(AuctionStrategy::MarginalCost);
    req.discsp = rade_ontology::DisCspMode::EachStep;
    let run = allocate(&instance, req, |_| approve_all()).await;
    let r = &run.result;
    let Outcome::Allocated { makespan, .. } =
        central(&instance, AuctionStrategy::MarginalCost, None)
    else {
        panic!("allocates");
    };
    assert_eq!(r.makespan, Some(makespan));
    // One check per node after the root, and the final one.
    let nodes = instance.tst().walk().len() as u64;
    assert_eq!(r.discsp_checks, nodes, "{r:?}");
    conforms(&run.platform);
    run.platform.shutdown();
}

#[actix::test]
async fn the_discsp_check_can_run_awcs_on_a_small_network() {
    // AWCS, the thesis's algorithm, finds some solution (not the earliest schedule), which
    // node 0 verifies; the allocation is the search's.
    let instance = canonical(1, 2);
    let mut req = AllocateRequest::new(rade_tst::print(&instance.tst()));
    req.strategy = Some(AuctionStrategy::EarliestFinish);
    req.awcs = true;
    let run = allocate(&instance, req, |_| approve_all()).await;
    let r = &run.result;
    assert_eq!(r.awcs_invocations, 1, "{r:?}");
    let Outcome::Allocated { makespan, .. } =
        central(&instance, AuctionStrategy::EarliestFinish, None)
    else {
        panic!("allocates");
    };
    assert_eq!(r.makespan, Some(makespan));
    let trace: Vec<AclMessage> = run.platform.trace().into_iter().map(|e| e.msg).collect();
    assert!(MessageCounts::of(&trace).constraint > 0);
    conforms(&run.platform);
    run.platform.shutdown();
}

#[actix::test]
async fn bad_requests_get_clear_answers_and_the_agents_keep_working() {
    let instance = canonical(1, 2);
    let (p, op) = common::team("bad", &instance, |_| approve_all()).await;
    let ask = |text: &str| {
        let mut m = request(&op, rade_acl::Expr::word("x"));
        m.content = Some(text.to_string());
        m
    };
    // Not SL at all; an unknown act; a TST that does not parse; an unknown strategy.
    for (content, want) in [
        ("((action", P::NotUnderstood),
        ("((action (agent-identifier :name OP-delegation@bad) (dance)))", P::Refuse),
        (
            "((action (agent-identifier :name OP-delegation@bad) (allocate :tst \"root(TS, TE) = sequence\")))",
            P::Refuse,
        ),
        (
            "((action (agent-identifier :name OP-delegation@bad) (allocate :tst \"x\" :strategy vibes)))",
            P::Refuse,
        ),
    ] {
        let a = p.request(ask(content), WAIT).await.expect("an answer");
        assert_eq!(a.performative, want, "{content}: {}", a.to_fipa_string());
        assert!(a.content.is_some_and(|c| !c.is_empty()), "{content}: a reason");
    }
    // A cfp for a node the platform is not allocated, straight to a delegation agent.
    let p0 = AgentId::new(p.full_name(&names::delegation(&instance.platforms[0].id)));
    let act = rade_acl::Expr::list([
        rade_acl::Expr::word("delegate"),
        rade_acl::Expr::word(":tst"),
        rade_acl::Expr::string(rade_tst::print(&instance.tst())),
        rade_acl::Expr::word(":allocation"),
        rade_acl::Expr::list([rade_acl::Expr::word("sequence")]),
    ]);
    let cfp = AclMessage::new(P::Cfp)
        .with_receiver(p0.clone())
        .with_protocol("fipa-contract-net")
        .with_ontology(rade_ontology::resource::ONTOLOGY)
        .with_content(rade_acl::content::content_of([rade_acl::content::action(
            &p0, act,
        )]));
    let a = p.request(cfp, WAIT).await.expect("an answer");
    assert_eq!(a.performative, P::Refuse, "{}", a.to_fipa_string());
    assert!(a.content.unwrap_or_default().contains("no entry for root"));
    // And a good request still works afterwards.
    let mut req = AllocateRequest::new(rade_tst::print(&instance.tst()));
    req.strategy = Some(AuctionStrategy::EarliestFinish);
    let a = p
        .request(request(&op, req.to_act()), WAIT)
        .await
        .expect("an answer");
    assert_eq!(a.performative, P::Inform);
    conforms(&p);
    p.shutdown();
}

#[actix::test]
async fn hostile_allocate_requests_are_refused_and_the_delegation_agent_lives_on() {
    let instance = canonical(1, 2);
    let (p, op) = common::team("h", &instance, |_| approve_all()).await;
    let tst = rade_tst::print(&instance.tst());
    // Issue 10's repro: a where-clause whose arithmetic overflows used to panic the
    // delegation agent; a bound beyond the limits; a TST nested past the parser's limit.
    let overflow =
        tst.clone() + " where root.TE <= (0 - 9223372036854775807 - 9223372036854775807) / (0 - 1)";
    let mut nested = String::new();
    for i in 0..200 {
        nested.push_str(&format!("n{i} = sequence "));
    }
    nested.push_str("leaf = load-box(0, 0)");
    let mut huge_bound = AllocateRequest::new(tst.clone()).to_act().to_string();
    huge_bound.insert_str(huge_bound.len() - 1, " :bound 9223372036854775807");
    let acts = [
        (
            AllocateRequest::new(overflow).to_act().to_string(),
            "overflows",
        ),
        (
            AllocateRequest::new(nested).to_act().to_string(),
            "levels of nested nodes",
        ),
        (huge_bound, ":bound 9223372036854775807 is not from 0"),
    ];
    for (act, why) in acts {
        let content = rade_acl::content::content_of([rade_acl::content::action(
            &op,
            rade_acl::Expr::parse(&act).expect("act"),
        )]);
        let mut m = request(&op, rade_acl::Expr::list([rade_acl::Expr::word("x")]));
        m.content = Some(content);
        let r = p.request(m, WAIT).await.expect("an answer");
        assert!(
            matches!(r.performative, P::Refuse | P::Failure | P::NotUnderstood)
                && r.content.as_deref().is_some_and(|c| c.contains(why)),
            "{why}: {}",
            r.to_fipa_string()
        );
    }
    // Content nested past the ACL parser's limit is not understood.
    let mut deep = request(&op, rade_acl::Expr::list([rade_acl::Expr::word("x")]));
    deep.content = Some(format!("{}{}", "(".repeat(50_000), ")".repeat(50_000)));
    let r = p.request(deep, WAIT).await.expect("an answer");
    assert_ne!(r.performative, P::Inform, "{}", r.to_fipa_string());
    // The agent is still there and allocates.
    let (result, _) = common::ask(&p, &op, &AllocateRequest::new(tst), WAIT).await;
    assert!(result.allocated);
    assert_eq!(
        p.stats().panics.load(std::sync::atomic::Ordering::Relaxed),
        0
    );
}

/// An owner who refuses every delegation.
fn refuse_all() -> rade_agents::interface::Approval {
    Box::new(|m: &AclMessage| {
        if m.performative == P::Cfp {
            Err("no missions today".into())
        } else {
            Ok(())
        }
    })
}

#[actix::test]
async fn refused_allocations_are_retried_until_none_is_left_and_the_report_says_so() {
    // Section 4.2, step 2: after every refusal the next consistent allocation, until none is
    // left. With one platform there is one allocation: refused, the search runs out, and
    // the report says that none was taken (complete, one refused), not that none exists.
    let one = canonical(1, 1);
    let run = allocate(
        &one,
        AllocateRequest::new(rade_tst::print(&one.tst())),
        |_| refuse_all(),
    )
    .await;
    let r = &run.result;
    assert!(!r.allocated && r.complete, "{r:?}");
    assert_eq!((r.delegations, r.refused, r.capped), (1, 1, false), "{r:?}");
    conforms(&run.platform);
    run.platform.shutdown();
    // A cap on the offers stops earlier, and says so: not complete, capped.
    let two = canonical(1, 2);
    let mut req = AllocateRequest::new(rade_tst::print(&two.tst()));
    req.attempts = Some(3);
    req.strategy = Some(AuctionStrategy::MarginalCost);
    let run = allocate(&two, req, |_| refuse_all()).await;
    let r = &run.result;
    assert!(!r.allocated && !r.complete, "{r:?}");
    assert_eq!((r.delegations, r.refused, r.capped), (3, 3, true), "{r:?}");
    run.platform.shutdown();
}

#[actix::test]
async fn a_node_with_a_single_candidate_is_delegated_without_an_auction() {
    // Section 7.1: "Nodes with only one possible candidate are not auctioned out, but
    // delegated to the candidate directly." With one platform every node has one candidate:
    // no bid request crosses between platforms, and the allocation is the search's alone.
    let one = canonical(1, 1);
    let run = allocate(
        &one,
        AllocateRequest::new(rade_tst::print(&one.tst())),
        |_| approve_all(),
    )
    .await;
    assert!(run.result.allocated, "{:?}", run.result);
    let trace = conforms(&run.platform);
    assert_eq!(MessageCounts::of(&trace).auction, 0);
    assert!(
        !trace
            .iter()
            .any(|m| m.content.as_deref().is_some_and(|c| c.contains("(bid "))),
        "no bid request at all"
    );
    // With two platforms the composite nodes (only P0 coordinates) are still not auctioned,
    // while the leaves (two candidates each) are.
    let two = canonical(1, 2);
    let run = allocate(
        &two,
        AllocateRequest::new(rade_tst::print(&two.tst())),
        |_| approve_all(),
    )
    .await;
    let trace = conforms(&run.platform);
    let bid_nodes: std::collections::BTreeSet<String> = trace
        .iter()
        .filter_map(|m| m.content.as_deref())
        .filter(|c| c.contains("(bid "))
        .filter_map(|c| c.split(":node ").nth(1))
        .filter_map(|rest| rest.split([' ', ')']).next().map(str::to_string))
        .collect();
    assert!(!bid_nodes.is_empty());
    assert!(
        bid_nodes
            .iter()
            .all(|n| n.starts_with("load") || n.starts_with("fly") || n.starts_with("unload")),
        "{bid_nodes:?}"
    );
    run.platform.shutdown();
}

/// A platform the request leaves out (`:exclude`, as a repair leaves out a lost one) takes
/// no part in the search's model, not only in the auctions: the allocation is the one a
/// team without it finds, whether or not the DF still lists it. (Before, the platforms'
/// lookahead still counted on it until the DF's word of its loss arrived, so a repair
/// across processes on a loaded machine could plan otherwise than in one process.)
#[actix::test]
async fn a_platform_the_request_leaves_out_is_no_part_of_the_search() {
    for (file, out) in [("C2-P3", "P2"), ("C3-P4", "P1"), ("C3-P4", "P3")] {
        let instance = canonical_instance(file);
        let tst = rade_tst::print(&instance.tst());
        let mut req = AllocateRequest::new(tst.clone());
        req.strategy = Some(AuctionStrategy::Lookahead);
        req.exclude = vec![out.to_string()];
        let with = allocate(&instance, req, |_| approve_all()).await;
        let mut fewer = instance.clone();
        fewer.platforms.retain(|q| q.id != out);
        let mut req = AllocateRequest::new(tst);
        req.strategy = Some(AuctionStrategy::Lookahead);
        let without = allocate(&fewer, req, |_| approve_all()).await;
        let on = |r: &Run| -> Vec<(String, String, i64)> {
            r.result
                .nodes
                .iter()
                .map(|e| (e.node.clone(), e.platform.clone(), e.start))
                .collect()
        };
        assert!(with.result.allocated, "{file} without {out}");
        assert!(!on(&with).iter().any(|(_, p, _)| p == out), "{file}");
        assert_eq!(on(&with), on(&without), "{file} without {out}");
    }
}

fn canonical_instance(name: &str) -> Instance {
    let path = format!(
        "{}/../../shared/benchmarks/carrier/{name}.json",
        env!("CARGO_MANIFEST_DIR")
    );
    Instance::from_json(&std::fs::read_to_string(&path).expect("instance")).expect("reads")
}
