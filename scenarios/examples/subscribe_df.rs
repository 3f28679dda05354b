//! FIPA Subscribe with the Directory Facilitator: a watcher subscribes to the services of type
//! `scan`; once subscribed it starts a UAV that registers such a service, and the DF tells
//! the watcher. The watcher finishes with the names it was told of. Ends by itself:
//!
//!     cargo run -p rade --example subscribe_df

use std::time::Duration;

use rade_df::{client, df_aid, DfAgentDescription, ServiceDescription};
use rade_runtime::prelude::*;

fn scan_services() -> DfAgentDescription {
    DfAgentDescription {
        services: vec![ServiceDescription {
            service_type: Some("scan".into()),
            ..Default::default()
        }],
        ..Default::default()
    }
}

/// Registers a `scan` service for itself with the DF.
struct Uav;
struct Registered;

impl Agent for Uav {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        let mut d = scan_services();
        d.name = Some(ctx.aid().clone());
        let df = df_aid(ctx.platform());
        if let Err(e) = ctx.initiate(Protocol::Request, client::register(&df, &d), Registered) {
            eprintln!("register: {e}");
        }
    }
}

impl InitiatorHandler<Uav> for Registered {}

struct Watcher {
    seen: Vec<String>,
}
struct Changes;

impl Agent for Watcher {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        let df = df_aid(ctx.platform());
        if let Err(e) = ctx.initiate(
            Protocol::Subscribe,
            client::subscribe(&df, &scan_services()),
            Changes,
        ) {
            ctx.finish(vec![format!("could not subscribe: {e}")]);
        }
    }
}

impl InitiatorHandler<Watcher> for Changes {
    fn handle_agree(&mut self, _: &mut Watcher, _: &AclMessage, ctx: &mut AgentContext<Watcher>) {
        println!("subscribed");
        // Only now the UAV registers, so that its entry is a change the DF reports.
        if let Err(e) = ctx.platform().spawn("uav1", Uav) {
            eprintln!("uav1: {e}");
        }
    }
    fn handle_inform(&mut self, w: &mut Watcher, m: &AclMessage, ctx: &mut AgentContext<Watcher>) {
        let entries =
            client::read_descriptions(m.content.as_deref().unwrap_or("")).unwrap_or_default();
        let names: Vec<String> = entries
            .iter()
            .filter_map(|d| d.name.as_ref())
            .map(|a| a.name.clone())
            .collect();
        if !names.is_empty() {
            println!("the DF reports: {}", names.join(", "));
            w.seen.extend(names);
            ctx.finish(std::mem::take(&mut w.seen));
        }
    }
    fn handle_no_result(&mut self, w: &mut Watcher, why: &str, ctx: &mut AgentContext<Watcher>) {
        w.seen.push(format!("no notification: {why}"));
        ctx.finish(std::mem::take(&mut w.seen));
    }
}

#[actix::main]
async fn main() {
    let platform = Platform::start(PlatformConfig::named("demo"));
    rade_df::start(&platform).expect("the DF starts");
    let watcher = platform
        .spawn_with_handle("watcher", Watcher { seen: Vec::new() })
        .expect("spawned");
    let seen: Option<Vec<String>> = watcher
        .join(Duration::from_secs(5))
        .await
        .expect("finished");
    println!("seen: {}", seen.unwrap_or_default().join(", "));
    platform
        .shutdown_and_wait(Duration::from_secs(1))
        .await
        .expect("every agent ended");
}
