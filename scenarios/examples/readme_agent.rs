//! The README's "Writing an agent" program, kept identical to the README's code block (the
//! test `scenarios/tests/readme.rs` compares the two and runs it to completion).

use std::time::Duration;

use rade_runtime::prelude::*;

struct Uav;
struct Requests;

impl Agent for Uav {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        ctx.register_responder(Protocol::Request, Requests);
    }
}

impl ResponderHandler<Uav> for Requests {
    fn prepare_response(
        &mut self,
        _: &mut Uav,
        req: &AclMessage,
        _: &mut AgentContext<Uav>,
    ) -> Reply {
        match req.content.as_deref() {
            Some("((action scan))") => Reply::Inform("((done scan))".into()),
            _ => Reply::Refuse("((unsupported-act))".into()),
        }
    }
}

#[actix::main]
async fn main() {
    let platform = Platform::start(PlatformConfig::named("base"));
    platform.spawn("uav1", Uav).expect("spawned");
    // Ask it from outside, as the operator's program would.
    let ask = AclMessage::new(Performative::Request)
        .with_receiver("uav1")
        .with_content("((action scan))");
    let answer = platform
        .request(ask, Duration::from_secs(1))
        .await
        .expect("an answer within a second");
    println!(
        "{}: {}",
        answer.performative,
        answer.content.unwrap_or_default()
    );
    // Delete every agent and wait for their takedowns: then the program may end.
    platform
        .shutdown_and_wait(Duration::from_secs(1))
        .await
        .expect("every agent ended");
}
