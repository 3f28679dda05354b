//! FIPA Query: a client asks a UAV for its battery level with `query-ref` and the UAV
//! informs. Ends by itself:
//!
//!     cargo run -p rade --example query

use std::time::Duration;

use rade_runtime::prelude::*;

struct Uav {
    battery: u32,
}
struct Queries;

impl Agent for Uav {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        ctx.register_responder(Protocol::Query, Queries);
    }
}

impl ResponderHandler<Uav> for Queries {
    fn prepare_response(
        &mut self,
        uav: &mut Uav,
        q: &AclMessage,
        ctx: &mut AgentContext<Uav>,
    ) -> Reply {
        match q.content.as_deref() {
            Some("((iota ?b (battery ?b)))") => {
                Reply::Inform(format!("((= (iota ?b (battery ?b)) {}))", uav.battery))
            }
            _ => Reply::NotUnderstood(format!("(({} knows only (battery ?b)))", ctx.aid().name)),
        }
    }
}

#[actix::main]
async fn main() {
    let platform = Platform::start(PlatformConfig::named("demo"));
    platform
        .spawn("uav1", Uav { battery: 87 })
        .expect("spawned");
    // From outside: the gateway gives a query-ref the fipa-query protocol.
    let q = AclMessage::new(Performative::QueryRef)
        .with_receiver("uav1")
        .with_content("((iota ?b (battery ?b)))");
    let answer = platform
        .request(q, Duration::from_secs(1))
        .await
        .expect("answered");
    println!(
        "{}: {}",
        answer.performative,
        answer.content.unwrap_or_default()
    );
    platform
        .shutdown_and_wait(Duration::from_secs(1))
        .await
        .expect("every agent ended");
}
