//! The interface agent in front of a platform's resource agent: approved requests reach it
//! and its answers come back from the interface; others are refused with the reason; every
//! conversation on both sides conforms.

mod common;

use std::sync::Arc;
use std::time::Duration;

use rade_acl::protocol::monitor::check_trace;
use rade_acl::{AclMessage, Performative as P};
use rade_agents::interface::{approve_all, InterfaceAgent, Routes};
use rade_agents::resource::ResourceAgent;
use rade_ontology::resource::{bid_act, read_bid, request, ONTOLOGY};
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
            ResourceAgent::new(Arc::new(Model::new(instance)), 0),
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
    common::registered(&p, 1).await;
    let tst = instance.tst();
    let load = tst.find("load0_0").expect("a leaf");

    let direct = p
        .request(request(&resource, bid_act(load, 0)), WAIT)
        .await
        .expect("answer");
    let via = p
        .request(request(&open, bid_act(load, 0)), WAIT)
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
        .request(request(&closed, bid_act(load, 0)), WAIT)
        .await
        .expect("answer");
    assert_eq!(refused.performative, P::Refuse);
    let why = refused.content.expect("a reason");
    assert!(
        why.contains("unauthorised") && why.contains("may not use this platform"),
        "{why}"
    );

    let mut other = request(&open, bid_act(load, 0));
    other.ontology = Some("weather".into());
    let unrouted = p.request(other, WAIT).await.expect("answer");
    assert_eq!(unrouted.performative, P::Refuse);
    assert!(unrouted.content.expect("reason").contains("no local agent"));

    let trace: Vec<AclMessage> = p.trace().into_iter().map(|e| e.msg).collect();
    for r in check_trace(&trace) {
        assert!(r.is_ok(), "{r}");
    }

    // Claiming to be the operator does not get a stranger past `only_from`: the transport
    // refuses the forged sender before the interface sees it (issue 10, item 5).
    let spoof = request(&closed, bid_act(load, 0)).with_sender("op1@i");
    let r = p.request(spoof, WAIT).await.expect("answer");
    assert_eq!((r.performative, r.sender_name()), (P::Failure, "ams@i"));
    assert_eq!(
        p.stats().forged.load(std::sync::atomic::Ordering::Relaxed),
        1
    );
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
        .request(
            request(
                &iface,
                bid_act(
                    &rade_tst::Node::new("x", rade_tst::Task::Sequence(Vec::new())),
                    0,
                ),
            ),
            Duration::from_secs(2),
        )
        .await
        .expect("an answer");
    assert_eq!(r.performative, P::Failure);
    assert!(r
        .content
        .expect("reason")
        .contains("did not answer in time"));
}

/// Proposes "((price 5))" to every cfp and informs on acceptance.
struct Bidder;
struct BidderCfps;
impl rade_runtime::Agent for Bidder {
    fn setup(&mut self, ctx: &mut rade_runtime::AgentContext<Self>) {
        ctx.register_responder(rade_acl::Protocol::ContractNet, BidderCfps);
    }
    fn handle_message(&mut self, _: AclMessage, _: &mut rade_runtime::AgentContext<Self>) {}
}
impl rade_runtime::ResponderHandler<Bidder> for BidderCfps {
    fn prepare_response(
        &mut self,
        _: &mut Bidder,
        _: &AclMessage,
        _: &mut rade_runtime::AgentContext<Bidder>,
    ) -> rade_runtime::Reply {
        rade_runtime::Reply::Propose("((price 5))".into())
    }
    fn handle_accept_proposal(
        &mut self,
        _: &mut Bidder,
        _: &AclMessage,
        _: &AclMessage,
        _: &mut rade_runtime::AgentContext<Bidder>,
    ) -> rade_runtime::Reply {
        rade_runtime::Reply::Inform("((done deliver))".into())
    }
}

/// Passes every message it gets to the test.
struct Recorder(tokio::sync::mpsc::UnboundedSender<AclMessage>);
impl rade_runtime::Agent for Recorder {
    fn handle_message(&mut self, m: AclMessage, _: &mut rade_runtime::AgentContext<Self>) {
        let _ = self.0.send(m);
    }
}

#[actix::test]
async fn a_proposal_nobody_decides_on_closes_its_relay_at_the_deadline() {
    let t = rade_acl::protocol::Timeouts {
        response: Duration::from_millis(40),
        decision: Duration::from_millis(40),
        ..Default::default()
    };
    let p = Platform::start(PlatformConfig::named("d").with_timeouts(t));
    let bidder = p.spawn("bidder", Bidder).expect("spawn");
    let iface = p
        .spawn(
            "iface",
            InterfaceAgent::new(
                approve_all(),
                Routes::default().route(ONTOLOGY, None, bidder),
            ),
        )
        .expect("spawn");
    let (tx, mut rx) = tokio::sync::mpsc::unbounded_channel();
    p.spawn("caller", Recorder(tx)).expect("spawn");
    let cfp = AclMessage::new(P::Cfp)
        .with_sender("caller")
        .with_receiver(iface.clone())
        .with_protocol("fipa-contract-net")
        .with_ontology(ONTOLOGY)
        .with_conversation_id("c1")
        .with_content("((action (agent-identifier :name iface@d) (deliver box)))");
    p.route(cfp.clone().with_reply_with("r1"));
    let proposal = next(&mut rx).await;
    assert_eq!(proposal.performative, P::Propose);
    // Nobody decides until well after the proposal's deadline: the relay is closed, and
    // the late acceptance is answered with a failure instead of vanishing.
    actix::clock::sleep(Duration::from_millis(300)).await;
    let mut late = proposal.reply(P::AcceptProposal);
    late.sender = Some(rade_acl::AgentId::new("caller@d"));
    p.route(late);
    let answer = next(&mut rx).await;
    assert_eq!(answer.performative, P::Failure, "{answer:?}");
    assert_eq!(answer.sender_name(), "iface@d");
    assert!(answer
        .content
        .expect("reason")
        .contains("no open conversation"));
    // A timely decision still goes through a relay of its own.
    p.route(cfp.with_conversation_id("c2").with_reply_with("r2"));
    let proposal = next(&mut rx).await;
    let mut accept = proposal.reply(P::AcceptProposal);
    accept.sender = Some(rade_acl::AgentId::new("caller@d"));
    p.route(accept);
    let done = next(&mut rx).await;
    assert_eq!(done.performative, P::Inform, "{done:?}");
}

async fn next(rx: &mut tokio::sync::mpsc::UnboundedReceiver<AclMessage>) -> AclMessage {
    actix::clock::timeout(Duration::from_secs(2), rx.recv())
        .await
        .expect("a message in time")
        .expect("open")
}
