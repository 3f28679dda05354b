//! Resource agents of the carrier platforms on a live rade platform: capability lookup in
//! the DF, the auction protocol, and the resource database's booking protocol. Passes when
//! bids equal the resource models' durations for the platform's state, bookings are
//! checked against the booking constraints, and every conversation conforms.

mod common;

use std::sync::Arc;
use std::time::Duration;

use rade_acl::protocol::monitor::check_trace;
use rade_acl::{AclMessage, AgentId, Expr, Performative as P};
use rade_agents::resource::ResourceAgent;
use rade_df::{client, df_aid, DfAgentDescription, ServiceDescription};
use rade_ontology::resource::{bid_act, book_act, read_bid, request};
use rade_platforms::carrier::{canonical, Instance, Model};
use rade_runtime::{Platform, PlatformConfig};

const WAIT: Duration = Duration::from_secs(3);

/// The node named `name` of `tst`.
fn node<'a>(tst: &'a rade_tst::Node, name: &str) -> &'a rade_tst::Node {
    tst.find(name).expect("a node of the TST")
}

/// A sniffing agent platform `name` with the DF and P0's resource agent of `instance`,
/// registered.
async fn one_resource_agent(name: &str, instance: &'static Instance) -> (Platform, AgentId) {
    let p = Platform::start(PlatformConfig::named(name).sniffing());
    rade_df::start(&p).expect("df");
    let agent = p
        .spawn(
            "P0-resource",
            ResourceAgent::new(Arc::new(Model::new(instance)), 0),
        )
        .expect("spawn");
    common::registered(&p, 1).await;
    (p, agent)
}

async fn ask(p: &Platform, to: &AgentId, act: Expr) -> AclMessage {
    p.request(request(to, act), WAIT).await.expect("an answer")
}

#[actix::test]
async fn capability_lookup_auction_and_bookings() {
    let instance: &'static Instance = Box::leak(Box::new(canonical(1, 3)));
    let model = Arc::new(Model::new(instance));
    let tst = Arc::new(instance.tst());
    let p = Platform::start(PlatformConfig::named("c").sniffing());
    rade_df::start(&p).expect("df");
    let agents: Vec<AgentId> = (0..3)
        .map(|i| {
            p.spawn(
                &format!("P{i}-resource"),
                ResourceAgent::new(model.clone(), i),
            )
            .expect("spawn")
        })
        .collect();
    common::registered(&p, 3).await;

    // Capability lookup: which platforms can load boxes, and which can coordinate.
    let of_type = |t: &str| DfAgentDescription {
        services: vec![ServiceDescription {
            service_type: Some(t.into()),
            ..Default::default()
        }],
        ..Default::default()
    };
    let found = p
        .request(
            client::search(&df_aid(&p), &of_type("load-box"), None),
            WAIT,
        )
        .await
        .expect("search");
    assert_eq!(
        client::read_descriptions(&found.content.expect("c"))
            .expect("d")
            .len(),
        3
    );
    let found = p
        .request(
            client::search(&df_aid(&p), &of_type("coordinate"), None),
            WAIT,
        )
        .await
        .expect("search");
    let coord = client::read_descriptions(&found.content.expect("c")).expect("d");
    assert_eq!(coord.len(), 1);
    assert_eq!(
        coord[0]
            .services
            .iter()
            .find(|s| s.service_type.as_deref() == Some("coordinate"))
            .map(|s| s.properties.clone()),
        Some(
            std::iter::once(("platform".to_string(), "P0".to_string()))
                .chain(rade_platforms::carrier::spec_properties(
                    &instance.platforms[0]
                ))
                .chain([("history-depth".to_string(), "1".to_string())])
                .collect()
        ),
        "the platform's name and the specification it publishes"
    );

    // The auction: each platform bids its marginal cost from where it is.
    let jobs = instance.jobs();
    for (i, a) in agents.iter().enumerate() {
        let r = ask(&p, a, bid_act(node(&tst, "load0_0"), 0)).await;
        assert_eq!(r.performative, P::Inform, "{:?}", r.content);
        let d = instance.duration(i, instance.platforms[i].start, &jobs[0]);
        assert_eq!(
            read_bid(r.content.as_deref().unwrap_or("")),
            Some((d, 0, d)),
            "P{i}"
        );
    }
    // Only the coordinator bids for a composite node.
    let r = ask(&p, &agents[1], bid_act(node(&tst, "root"), 0)).await;
    assert_eq!(r.performative, P::Refuse);
    assert!(r.content.expect("c").contains("unsupported-capability"));

    // Book load0_0 on P0; its next bid starts when it is free, from the carrier.
    let d0 = instance.duration(0, instance.platforms[0].start, &jobs[0]);
    assert_eq!(
        ask(&p, &agents[0], book_act(node(&tst, "load0_0"), 0, d0))
            .await
            .performative,
        P::Inform
    );
    let r = ask(&p, &agents[0], bid_act(node(&tst, "load0_1"), 0)).await;
    let d1 = instance.duration(0, jobs[0].to, &jobs[1]);
    assert_eq!(
        read_bid(r.content.as_deref().unwrap_or("")),
        Some((d1, d0, d0 + d1))
    );
    // Booking constraints: no overlap, no shorter than the minimum duration.
    let clash = ask(
        &p,
        &agents[0],
        book_act(node(&tst, "load0_1"), d0 - 1, d0 + d1),
    )
    .await;
    assert_eq!(clash.performative, P::Failure);
    assert!(clash.content.expect("c").contains("booking-conflict"));
    let short = ask(
        &p,
        &agents[0],
        book_act(node(&tst, "load0_1"), d0, d0 + d1 - 1),
    )
    .await;
    assert!(short.content.expect("c").contains("too-short"));
    // Times a peer sends are checked before any arithmetic: the repro
    // (`:start -9223372036854775808 :end 1`) used to overflow `end - start`.
    for (start, end) in [(i64::MIN, 1), (0, i64::MAX), (-1, 5)] {
        let r = ask(&p, &agents[0], book_act(node(&tst, "load0_1"), start, end)).await;
        assert_eq!(r.performative, P::Refuse, "{start}..{end}");
        assert!(r
            .content
            .expect("c")
            .contains("must be a whole number of time steps"));
    }
    let far = ask(&p, &agents[0], bid_act(node(&tst, "load0_1"), i64::MAX)).await;
    assert_eq!(far.performative, P::Refuse);
    assert!(far.content.expect("c").contains(":earliest must be"));
    assert_eq!(
        ask(&p, &agents[0], book_act(node(&tst, "load0_1"), d0, d0 + d1))
            .await
            .performative,
        P::Inform
    );
    let list = ask(&p, &agents[0], Expr::list([Expr::word("bookings")])).await;
    let text = list.content.expect("c");
    assert!(
        text.contains("load0_0") && text.contains("load0_1"),
        "{text}"
    );
    let un = ask(
        &p,
        &agents[0],
        Expr::list([
            Expr::word("unbook"),
            Expr::word(":node"),
            Expr::word("load0_1"),
        ]),
    )
    .await;
    assert_eq!(un.performative, P::Inform);
    let again = ask(
        &p,
        &agents[0],
        Expr::list([
            Expr::word("unbook"),
            Expr::word(":node"),
            Expr::word("load0_1"),
        ]),
    )
    .await;
    assert_eq!(again.performative, P::Failure);
    let nonsense = ask(&p, &agents[0], Expr::list([Expr::word("dance")])).await;
    assert_eq!(nonsense.performative, P::Refuse);

    // Every conversation followed its protocol.
    let trace: Vec<AclMessage> = p.trace().into_iter().map(|e| e.msg).collect();
    assert!(trace.len() > 20);
    for r in check_trace(&trace) {
        assert!(r.is_ok(), "{r}");
    }
}

/// A resource agent is given no TST: every request describes its tasks, so it prices a
/// node of a mission written after it started (here a hand-written TST, not the
/// instance's), answers for its own constraints, and refuses a task its model does not
/// know rather than pricing it at zero.
#[actix::test]
async fn resource_agents_price_any_tst_and_state_their_own_constraints() {
    let instance: &'static Instance = Box::leak(Box::new(canonical(2, 1)));
    let (p, agent) = one_resource_agent("any", instance).await;
    // Another mission over the same map: pattern 1's carrier flight, then a box of it.
    let tst = rade_tst::parse(
        "m(TS, TE) = sequence { f(TS1, TE1) = fly-carrier(1, 0) ; u(TS2, TE2) = unload-box(1, 2) }",
    )
    .expect("a TST");
    let (f, u) = (node(&tst, "f"), node(&tst, "u"));
    let jobs = instance.jobs();
    let (jf, ju) = (&jobs[9 + 4], &jobs[9 + 5 + 2]);
    let df = instance.duration(0, instance.platforms[0].start, jf);
    let du = instance.duration(0, jf.to, ju);
    let r = ask(&p, &agent, bid_act(f, 4)).await;
    assert_eq!(
        read_bid(r.content.as_deref().unwrap_or("")),
        Some((4 + df, 4, 4 + df))
    );
    // What-if: after the flight (told, not booked), the box starts from the destination.
    let r = ask(
        &p,
        &agent,
        rade_ontology::resource::what_if_bid_act(u, 0, df, &[f]),
    )
    .await;
    assert_eq!(
        read_bid(r.content.as_deref().unwrap_or("")),
        Some((du, df, df + du))
    );
    // The head of a compound task, priced by the compound's work: both, one after the
    // other, after its tentative flight (`:compound`, the relay scenario's way).
    let compound = rade_tst::parse(
        "c(TS, TE) = sequence { g(TS1, TE1) = fly-carrier(1, 0) where g.P = c.P ; v(TS2, TE2) = unload-box(1, 2) where v.P = c.P }",
    )
    .expect("a TST");
    let work = compound.compound_leaves();
    assert_eq!(work.len(), 2);
    let df_again = instance.duration(0, jf.to, jf);
    let r = ask(
        &p,
        &agent,
        rade_ontology::resource::compound_bid_act(&compound, 0, df, &[f], &work),
    )
    .await;
    assert_eq!(
        read_bid(r.content.as_deref().unwrap_or("")),
        Some((df_again + du, df, df + df_again + du)),
        "{:?}",
        r.content
    );
    // A `:compound` that is not a list of tasks is refused, saying what it expected.
    let mut garbled = rade_ontology::resource::what_if_bid_act(&compound, 0, 0, &[]);
    if let Expr::List(v) = &mut garbled {
        v.extend([Expr::word(":compound"), Expr::Num("5".into())]);
    }
    let r = ask(&p, &agent, garbled).await;
    assert_eq!(r.performative, P::Refuse);
    let why = r.content.expect("c");
    assert!(
        why.contains("unrecognised-value") && why.contains("expected a list"),
        "{why}"
    );
    // A compound with work the platform cannot do is refused, naming what.
    let stray = rade_tst::parse(
        "c(TS, TE) = sequence { g(TS1, TE1) = fly-carrier(1, 0) where g.P = c.P ; x(TS2, TE2) = scan(A) where x.P = c.P }",
    )
    .expect("a TST");
    let r = ask(
        &p,
        &agent,
        rade_ontology::resource::compound_bid_act(&stray, 0, 0, &[], &stray.compound_leaves()),
    )
    .await;
    assert_eq!(r.performative, P::Refuse);
    let why = r.content.expect("c");
    assert!(
        why.contains("unsupported-capability") && why.contains("scan"),
        "{why}"
    );
    // Its own constraints on an allocation giving it both, in order, after a booking.
    let other = rade_tst::parse("o(TS, TE) = load-box(0, 0)").expect("a TST");
    let dl = instance.duration(0, instance.platforms[0].start, &jobs[0]);
    assert_eq!(
        ask(&p, &agent, book_act(&other, 0, dl)).await.performative,
        P::Inform
    );
    let r = ask(
        &p,
        &agent,
        rade_ontology::resource::constraints_act(&[f, u]),
    )
    .await;
    assert_eq!(r.performative, P::Inform, "{:?}", r.content);
    let own = rade_ontology::resource::read_constraints(r.content.as_deref().unwrap_or(""))
        .expect("an answer");
    let df_after = instance.duration(0, jobs[0].to, jf);
    assert_eq!(own.free, dl);
    assert_eq!(
        own.least,
        vec![("f".to_string(), df_after), ("u".to_string(), du)]
    );
    // A task that is no job of this map is refused, not priced.
    let stray = rade_tst::parse("x(TS, TE) = load-box(7, 0)").expect("a TST");
    let r = ask(&p, &agent, bid_act(&stray, 0)).await;
    assert_eq!(r.performative, P::Refuse);
    assert!(r.content.expect("c").contains("unsupported-capability"));
    // A bid that names a node without saying what it is cannot be priced.
    let bare = Expr::list([Expr::word("bid"), Expr::word(":node"), Expr::word("f")]);
    let r = ask(&p, &agent, bare).await;
    assert_eq!(r.performative, P::Refuse);
    assert!(r.content.expect("c").contains("missing-argument"));
    let trace: Vec<AclMessage> = p.trace().into_iter().map(|e| e.msg).collect();
    for r in check_trace(&trace) {
        assert!(r.is_ok(), "{r}");
    }
}

/// A request that describes more tasks than any mission has is refused with the limit, and
/// the agent answers the next request.
#[actix::test]
async fn an_overlong_task_list_is_refused() {
    let instance: &'static Instance = Box::leak(Box::new(canonical(1, 1)));
    let (p, agent) = one_resource_agent("long", instance).await;
    let tst = instance.tst();
    let leaf = node(&tst, "load0_0");
    let many: Vec<&rade_tst::Node> = vec![leaf; rade_agents::resource::MAX_TASKS + 1];
    let r = ask(&p, &agent, rade_ontology::resource::constraints_act(&many)).await;
    assert_eq!(r.performative, P::Refuse);
    assert!(r.content.expect("c").contains("at most 10000"));
    let r = ask(
        &p,
        &agent,
        rade_ontology::resource::what_if_bid_act(leaf, 0, 0, &many),
    )
    .await;
    assert_eq!(r.performative, P::Refuse);
    let r = ask(&p, &agent, bid_act(leaf, 0)).await;
    assert_eq!(r.performative, P::Inform);
}
