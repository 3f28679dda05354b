//! The DF as users meet it: over ACL, with ownership, leases, subscriptions and many
//! concurrent registrants.

use std::time::Duration;

use rade_acl::{AclDateTime, AclMessage, AgentId, Performative as P, Protocol};
use rade_df::{client, df_aid, DfAgentDescription, ServiceDescription};
use rade_runtime::{Agent, AgentContext, InitiatorHandler, Platform, PlatformConfig};
use tokio::sync::mpsc::{unbounded_channel, UnboundedSender};

const WAIT: Duration = Duration::from_secs(3);

fn uav(name: &str, capability: &str) -> DfAgentDescription {
    DfAgentDescription::new(
        AgentId::new(name),
        vec![ServiceDescription::new(capability, capability)],
    )
}

fn of_type(t: &str) -> DfAgentDescription {
    DfAgentDescription {
        services: vec![ServiceDescription {
            service_type: Some(t.into()),
            ..Default::default()
        }],
        ..Default::default()
    }
}

/// The entries the DF holds for a service type, asked over ACL.
async fn search(p: &Platform, service_type: &str) -> Vec<DfAgentDescription> {
    let s = p
        .request(
            client::search(&df_aid(p), &of_type(service_type), None),
            WAIT,
        )
        .await
        .expect("reply");
    client::read_descriptions(&s.content.expect("content")).expect("descriptions")
}

async fn setup() -> Platform {
    let p = Platform::start(PlatformConfig::named("p"));
    rade_df::start(&p).expect("df");
    p
}

#[actix::test]
async fn register_search_and_ownership() {
    let p = setup().await;
    let df = df_aid(&p);
    let r = p
        .request(client::register(&df, &uav("uav1@p", "scan")), WAIT)
        .await
        .expect("reply");
    assert_eq!(r.performative, P::Inform, "{:?}", r.content);
    let again = p
        .request(client::register(&df, &uav("uav1@p", "scan")), WAIT)
        .await
        .expect("reply");
    assert_eq!(again.performative, P::Failure);
    assert!(again
        .content
        .expect("content")
        .contains("already-registered"));
    p.request(client::register(&df, &uav("uav2@p", "flyto")), WAIT)
        .await
        .expect("reply");
    let found = search(&p, "scan").await;
    assert_eq!(found, vec![uav("uav1@p", "scan")]);
    let all = p
        .request(
            client::search(&df, &DfAgentDescription::default(), Some(1)),
            WAIT,
        )
        .await
        .expect("reply");
    assert_eq!(
        client::read_descriptions(&all.content.expect("content"))
            .expect("d")
            .len(),
        1,
        "max-results"
    );
    // Each request comes from a different gateway agent, which does not own the entry.
    let d = p
        .request(client::deregister(&df, &AgentId::new("uav1@p")), WAIT)
        .await
        .expect("reply");
    assert_eq!(d.performative, P::Refuse);
    assert!(d.content.expect("content").contains("unauthorised"));
    let bad = p
        .request(
            AclMessage::new(P::Request)
                .with_receiver(df.clone())
                .with_protocol("fipa-request")
                .with_content("((action (agent-identifier :name df@p) (register (nonsense))))"),
            WAIT,
        )
        .await
        .expect("reply");
    assert_eq!(bad.performative, P::NotUnderstood);
}

#[actix::test]
async fn leases_expire() {
    let p = setup().await;
    let df = df_aid(&p);
    let mut d = uav("short@p", "scan");
    d.lease_time = Some(AclDateTime::relative(Duration::from_millis(150)));
    p.request(client::register(&df, &d), WAIT)
        .await
        .expect("reply");
    assert_eq!(search(&p, "scan").await.len(), 1);
    actix::clock::sleep(Duration::from_millis(300)).await;
    assert!(search(&p, "scan").await.is_empty());
}

/// Subscribes to scan services and forwards each notification's entries.
struct Watcher(UnboundedSender<Vec<DfAgentDescription>>);
struct WatcherEvents(UnboundedSender<Vec<DfAgentDescription>>);

impl Agent for Watcher {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        let df = df_aid(ctx.platform());
        ctx.initiate(
            Protocol::Subscribe,
            client::subscribe(&df, &of_type("scan")),
            WatcherEvents(self.0.clone()),
        )
        .expect("subscribe");
    }
    fn handle_message(&mut self, _: AclMessage, _: &mut AgentContext<Self>) {}
}

impl InitiatorHandler<Watcher> for WatcherEvents {
    fn handle_inform(&mut self, _: &mut Watcher, m: &AclMessage, _: &mut AgentContext<Watcher>) {
        let _ = self.0.send(
            client::read_descriptions(m.content.as_deref().unwrap_or("")).expect("notification"),
        );
    }
}

/// Registers itself, then deregisters itself when told (by any message but the DF's
/// replies).
struct SelfRegistrar;
impl Agent for SelfRegistrar {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        let df = df_aid(ctx.platform());
        let me = ctx.aid().clone();
        ctx.send(
            client::register(
                &df,
                &DfAgentDescription::new(me, vec![ServiceDescription::new("scan", "scan")]),
            )
            .with_conversation_id("reg"),
        );
    }
    fn handle_message(&mut self, m: AclMessage, ctx: &mut AgentContext<Self>) {
        if m.content.as_deref() == Some("leave") {
            let df = df_aid(ctx.platform());
            let me = ctx.aid().clone();
            ctx.send(client::deregister(&df, &me).with_conversation_id("dereg"));
        }
    }
}

/// Tells a [`SelfRegistrar`] to deregister.
fn leave(p: &Platform, name: &str) {
    p.route(
        AclMessage::new(P::Inform)
            .with_receiver(AgentId::new(p.full_name(name)))
            .with_content("leave"),
    );
}

/// Asks the DF for `service_type` until `done` holds of the answer or [`WAIT`] passes;
/// gives the last answer.
async fn search_until(
    p: &Platform,
    service_type: &str,
    done: impl Fn(&[DfAgentDescription]) -> bool,
) -> Vec<DfAgentDescription> {
    let deadline = std::time::Instant::now() + WAIT;
    loop {
        let found = search(p, service_type).await;
        if done(&found) || std::time::Instant::now() > deadline {
            return found;
        }
        actix::clock::sleep(Duration::from_millis(10)).await;
    }
}

async fn recv(
    rx: &mut tokio::sync::mpsc::UnboundedReceiver<Vec<DfAgentDescription>>,
) -> Vec<DfAgentDescription> {
    actix::clock::timeout(WAIT, rx.recv())
        .await
        .expect("a notification")
        .expect("open")
}

#[actix::test]
async fn subscribers_hear_of_new_and_removed_entries() {
    let p = setup().await;
    let df = df_aid(&p);
    p.request(client::register(&df, &uav("old@p", "scan")), WAIT)
        .await
        .expect("reply");
    let (tx, mut rx) = unbounded_channel();
    p.spawn("watcher", Watcher(tx)).expect("spawn");
    assert_eq!(
        recv(&mut rx).await,
        vec![uav("old@p", "scan")],
        "the current matches come first"
    );
    p.request(client::register(&df, &uav("other@p", "flyto")), WAIT)
        .await
        .expect("reply");
    p.spawn("r1", SelfRegistrar).expect("spawn");
    let n = recv(&mut rx).await;
    assert_eq!(n[0].name.as_ref().map(|a| a.name.as_str()), Some("r1@p"));
    assert_eq!(n[0].services.len(), 1);
    leave(&p, "r1");
    let n = recv(&mut rx).await;
    assert_eq!(n[0].name.as_ref().map(|a| a.name.as_str()), Some("r1@p"));
    assert!(
        n[0].services.is_empty(),
        "a removal is notified without services"
    );
}

#[actix::test]
async fn many_agents_register_concurrently() {
    let p = setup().await;
    for i in 0..300 {
        p.spawn(&format!("r{i}"), SelfRegistrar).expect("spawn");
    }
    assert_eq!(
        search_until(&p, "scan", |f| f.len() == 300).await.len(),
        300
    );
    for i in 0..300 {
        leave(&p, &format!("r{i}"));
    }
    assert!(
        search_until(&p, "scan", <[_]>::is_empty).await.is_empty(),
        "all deregistered themselves"
    );
}
