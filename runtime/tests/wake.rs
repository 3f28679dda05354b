//! `AgentContext::wake`: "after what is queued", decided by the mailbox alone. An agent
//! that asks to be woken and then sends itself a message is woken first (a zero timer
//! would come after the message: its turn waits for the clock's next tick).

use std::time::Duration;

use rade_acl::{AclMessage, AgentId, Performative as P};
use rade_runtime::{Agent, AgentContext, Platform, PlatformConfig};
use tokio::sync::mpsc::{unbounded_channel, UnboundedSender};

struct Sleepy(UnboundedSender<String>);

impl Agent for Sleepy {
    fn handle_message(&mut self, msg: AclMessage, ctx: &mut AgentContext<Self>) {
        let text = msg.content.clone().unwrap_or_default();
        let _ = self.0.send(text.clone());
        if text == "first" {
            ctx.wake(1);
            let me = ctx.aid().clone();
            ctx.send(
                AclMessage::new(P::Inform)
                    .with_receiver(me)
                    .with_content("second"),
            );
        }
    }
    fn handle_timer(&mut self, tag: u64, _ctx: &mut AgentContext<Self>) {
        let _ = self.0.send(format!("woken {tag}"));
    }
}

#[actix::test]
async fn a_wake_comes_after_what_was_queued_before_it_and_before_what_came_after() {
    let p = Platform::start(PlatformConfig::named("w"));
    let (tx, mut rx) = unbounded_channel();
    p.spawn("sleepy", Sleepy(tx)).expect("spawns");
    p.route(
        AclMessage::new(P::Inform)
            .with_sender(AgentId::new(p.full_name("outside")))
            .with_receiver(AgentId::new(p.full_name("sleepy")))
            .with_content("first"),
    );
    let mut seen = Vec::new();
    for _ in 0..3 {
        let e = tokio::time::timeout(Duration::from_secs(5), rx.recv())
            .await
            .expect("in time")
            .expect("open");
        seen.push(e);
    }
    assert_eq!(seen, ["first", "woken 1", "second"]);
}
