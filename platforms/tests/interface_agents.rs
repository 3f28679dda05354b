//! The interface agent in front of a platform's resource agent: approved requests reach it
//! and its answers come back from the interface; others are refused with the reason; every
//! conversation on both sides conforms.

use std::sync::Arc;
use std::time::Duration;

use rade_acl::protocol::monitor::check_trace;
use rade_acl::{AclMessage, Performative as P};
use rade_agents::interface::{approve_all, InterfaceAgent, Routes};
use rade_agents::resource::{bid_act, read_bid, request, ResourceAgent, ONTOLOGY};
use rade_platforms::carrier::{canonical, Instance, Model};
use rade_runtime::{Platform, PlatformConfig};

const WAIT: Duration = Duration::from_secs(3);

#[actix::test]
async fn requests_pass_the_clearinghouse_or_are_refused() {
    let instance: &'static Instance = Box::leak(Box::new(canonical(1, 1)));
    let p = Platform::start(PlatformConfig::named("i").sniffing());
    rade_df::start(&p).expect("df");
    let resource = p
        .spawn(
            "P0-resource",
            ResourceAgent::new(Arc::new(Model::new(instance)), 0, Arc::new(instance.tst())),
        )
        .expect("spawn");
    let open = p
        .spawn(
            "P0-interface",
            InterfaceAgent::new(
                approve_all(),
                Routes::default().route(ONTOLOGY, Some(P::Request), resource.clone()),
            ),
        )
        .expect("spawn");
    // This one admits only the operator, who is not asking.
    let closed = p
        .spawn(
            "P0-guarded",
            InterfaceAgent::new(
                rade_agents::interface::only_from(vec!["op1@i".into()]),
                Routes::default().route(ONTOLOGY, None, resource.clone()),
            ),
        )
        .expect("spawn");
    actix::clock::sleep(Duration::from_millis(30)).await;

    let direct = p
        .request(request(&resource, bid_act("load0_0", 0)), WAIT)
        .await
        .expect("answer");
    let via = p
        .request(request(&open, bid_act("load0_0", 0)), WAIT)
        .await
        .expect("answer");
    assert_eq!(via.performative, P::Inform);
    assert_eq!(
        via.sender_name(),
        "P0-interface@i",
        "the answer comes from the interface"
    );
    assert_eq!(
        read_bid(via.content.as_deref().unwrap_or("")),
        read_bid(direct.content.as_deref().unwrap_or(""))
    );

    let refused = p
        .request(request(&closed, bid_act("load0_0", 0)), WAIT)
        .await
        .expect("answer");
    assert_eq!(refused.performative, P::Refuse);
    let why = refused.content.expect("a reason");
    assert!(
        why.contains("unauthorised") && why.contains("may not use this platform"),
        "{why}"
    );

    let mut other = request(&open, bid_act("load0_0", 0));
    other.ontology = Some("weather".into());
    let unrouted = p.request(other, WAIT).await.expect("answer");
    assert_eq!(unrouted.performative, P::Refuse);
    assert!(unrouted.content.expect("reason").contains("no local agent"));

    let trace: Vec<AclMessage> = p.trace().into_iter().map(|e| e.msg).collect();
    for r in check_trace(&trace) {
        assert!(r.is_ok(), "{r}");
    }
}

struct Silent;
impl rade_runtime::Agent for Silent {
    fn handle_message(&mut self, _: AclMessage, _: &mut rade_runtime::AgentContext<Self>) {}
}

#[actix::test]
async fn a_silent_local_agent_gives_the_caller_a_failure_not_a_hang() {
    let t = rade_acl::protocol::Timeouts {
        response: Duration::from_millis(50),
        result: Duration::from_millis(50),
        ..Default::default()
    };
    let p = Platform::start(PlatformConfig::named("s").with_timeouts(t));
    let mute = p.spawn("mute", Silent).expect("spawn");
    let iface = p
        .spawn(
            "iface",
            InterfaceAgent::new(approve_all(), Routes::default().route(ONTOLOGY, None, mute)),
        )
        .expect("spawn");
    let r = p
        .request(request(&iface, bid_act("x", 0)), Duration::from_secs(2))
        .await
        .expect("an answer");
    assert_eq!(r.performative, P::Failure);
    assert!(r
        .content
        .expect("reason")
        .contains("did not answer in time"));
}
