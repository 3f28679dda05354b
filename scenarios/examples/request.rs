//! FIPA Request: a client agent asks a worker, which agrees and then informs; the client
//! finishes with the result, which `main` awaits through the client's handle. Ends by
//! itself:
//!
//!     cargo run -p rade --example request

use std::time::Duration;

use rade_runtime::prelude::*;

struct Worker;
struct Jobs;

impl Agent for Worker {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        ctx.register_responder(Protocol::Request, Jobs);
    }
}

impl ResponderHandler<Worker> for Jobs {
    fn prepare_response(
        &mut self,
        _: &mut Worker,
        _: &AclMessage,
        _: &mut AgentContext<Worker>,
    ) -> Reply {
        Reply::Agree
    }
    fn prepare_result(
        &mut self,
        _: &mut Worker,
        req: &AclMessage,
        _: &mut AgentContext<Worker>,
    ) -> Reply {
        Reply::Inform(format!("((done {}))", req.content.as_deref().unwrap_or("")))
    }
}

struct Client {
    result: String,
}
struct Asking;

impl Agent for Client {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        let req = AclMessage::new(Performative::Request)
            .with_receiver("worker")
            .with_content("(scan area-1)");
        if let Err(e) = ctx.initiate(Protocol::Request, req, Asking) {
            ctx.finish(format!("could not ask: {e}"));
        }
    }
}

impl InitiatorHandler<Client> for Asking {
    fn handle_agree(&mut self, _: &mut Client, m: &AclMessage, _: &mut AgentContext<Client>) {
        println!("{} agreed", m.sender_name());
    }
    fn handle_inform(&mut self, c: &mut Client, m: &AclMessage, _: &mut AgentContext<Client>) {
        c.result = m.content.clone().unwrap_or_default();
    }
    fn handle_no_result(&mut self, c: &mut Client, why: &str, _: &mut AgentContext<Client>) {
        c.result = format!("no result: {why}");
    }
    fn handle_finished(&mut self, c: &mut Client, ctx: &mut AgentContext<Client>) {
        ctx.finish(std::mem::take(&mut c.result));
    }
}

#[actix::main]
async fn main() {
    let platform = Platform::start(PlatformConfig::named("demo"));
    platform.spawn("worker", Worker).expect("spawned");
    let client = platform
        .spawn_with_handle(
            "client",
            Client {
                result: String::new(),
            },
        )
        .expect("spawned");
    let result: Option<String> = client.join(Duration::from_secs(5)).await.expect("finished");
    println!("result: {}", result.unwrap_or_default());
    platform
        .shutdown_and_wait(Duration::from_secs(1))
        .await
        .expect("every agent ended");
}
