//! Resource agents of the carrier platforms on a live rade platform: capability lookup in
//! the DF, the auction protocol, and the resource database's booking protocol. Passes when
//! bids equal the resource models' durations for the platform's state, bookings are
//! checked against the booking constraints, and every conversation conforms.

use std::sync::Arc;
use std::time::Duration;

use rade_acl::protocol::monitor::check_trace;
use rade_acl::{AclMessage, AgentId, Expr, Performative as P};
use rade_agents::resource::{bid_act, book_act, read_bid, request, ResourceAgent};
use rade_df::{client, df_aid, DfAgentDescription, ServiceDescription};
use rade_platforms::carrier::{canonical, Instance, Model};
use rade_runtime::{Platform, PlatformConfig};

const WAIT: Duration = Duration::from_secs(3);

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
                ResourceAgent::new(model.clone(), i, tst.clone()),
            )
            .expect("spawn")
        })
        .collect();
    actix::clock::sleep(Duration::from_millis(50)).await;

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
        Some(vec![("platform".to_string(), "P0".to_string())])
    );

    // The auction: each platform bids its marginal cost from where it is.
    let jobs = instance.jobs();
    for (i, a) in agents.iter().enumerate() {
        let r = ask(&p, a, bid_act("load0_0", 0)).await;
        assert_eq!(r.performative, P::Inform, "{:?}", r.content);
        let d = instance.duration(i, instance.platforms[i].start, &jobs[0]);
        assert_eq!(
            read_bid(r.content.as_deref().unwrap_or("")),
            Some((d, 0, d)),
            "P{i}"
        );
    }
    // Only the coordinator bids for a composite node.
    let r = ask(&p, &agents[1], bid_act("root", 0)).await;
    assert_eq!(r.performative, P::Refuse);
    assert!(r.content.expect("c").contains("unsupported-capability"));

    // Book load0_0 on P0; its next bid starts when it is free, from the carrier.
    let d0 = instance.duration(0, instance.platforms[0].start, &jobs[0]);
    assert_eq!(
        ask(&p, &agents[0], book_act("load0_0", 0, d0))
            .await
            .performative,
        P::Inform
    );
    let r = ask(&p, &agents[0], bid_act("load0_1", 0)).await;
    let d1 = instance.duration(0, jobs[0].to, &jobs[1]);
    assert_eq!(
        read_bid(r.content.as_deref().unwrap_or("")),
        Some((d1, d0, d0 + d1))
    );
    // Booking constraints: no overlap, no shorter than the minimum duration.
    let clash = ask(&p, &agents[0], book_act("load0_1", d0 - 1, d0 + d1)).await;
    assert_eq!(clash.performative, P::Failure);
    assert!(clash.content.expect("c").contains("booking-conflict"));
    let short = ask(&p, &agents[0], book_act("load0_1", d0, d0 + d1 - 1)).await;
    assert!(short.content.expect("c").contains("too-short"));
    // Times a peer sends are checked before any arithmetic: the repro
    // (`:start -9223372036854775808 :end 1`) used to overflow `end - start`.
    for (start, end) in [(i64::MIN, 1), (0, i64::MAX), (-1, 5)] {
        let r = ask(&p, &agents[0], book_act("load0_1", start, end)).await;
        assert_eq!(r.performative, P::Refuse, "{start}..{end}");
        assert!(r
            .content
            .expect("c")
            .contains("must be a whole number of time steps"));
    }
    let far = ask(&p, &agents[0], bid_act("load0_1", i64::MAX)).await;
    assert_eq!(far.performative, P::Refuse);
    assert!(far.content.expect("c").contains(":earliest must be"));
    assert_eq!(
        ask(&p, &agents[0], book_act("load0_1", d0, d0 + d1))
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
