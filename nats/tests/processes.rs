//! Two agent platforms joined over a real `nats-server` (started on a free loopback port,
//! one user per process): what a user of `rade node` relies on. Each platform stands for
//! one process; they share nothing but the server.

use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use rade_acl::{AclMessage, Performative as P, Protocol};
use rade_nats::server::{NatsServer, User};
use rade_nats::{NatsLink, NatsOptions, MAIN};
use rade_runtime::{
    Agent, AgentContext, InitiatorHandler, Platform, PlatformConfig, Reply, ResponderHandler,
};
use tokio::sync::mpsc::{unbounded_channel, UnboundedReceiver, UnboundedSender};

/// Answers a request: "ok" → agree, then inform; "hang" → agree, nothing more.
struct Worker;
struct Requests;
impl Agent for Worker {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        ctx.register_responder(Protocol::Request, Requests);
    }
}
impl ResponderHandler<Worker> for Requests {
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
        r: &AclMessage,
        _: &mut AgentContext<Worker>,
    ) -> Reply {
        match r.content.as_deref() {
            Some("hang") => Reply::Later,
            c => Reply::Inform(format!("(done {})", c.unwrap_or(""))),
        }
    }
}

/// Sends `n` requests to `to`, reporting every callback.
struct Client {
    to: String,
    contents: Vec<String>,
    tx: UnboundedSender<String>,
}
struct Events(UnboundedSender<String>);
impl Agent for Client {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        for c in &self.contents {
            let m = AclMessage::new(P::Request)
                .with_receiver(self.to.as_str())
                .with_content(c.clone());
            ctx.initiate(Protocol::Request, m, Events(self.tx.clone()))
                .expect("initiate");
        }
    }
}
impl InitiatorHandler<Client> for Events {
    fn handle_agree(&mut self, _: &mut Client, _: &AclMessage, _: &mut AgentContext<Client>) {
        let _ = self.0.send("agree".into());
    }
    fn handle_inform(&mut self, _: &mut Client, m: &AclMessage, _: &mut AgentContext<Client>) {
        let _ = self
            .0
            .send(format!("inform {}", m.content.clone().unwrap_or_default()));
    }
    fn handle_no_result(&mut self, _: &mut Client, why: &str, _: &mut AgentContext<Client>) {
        let _ = self.0.send(format!("no-result {why}"));
    }
}

async fn next(rx: &mut UnboundedReceiver<String>, within: Duration) -> String {
    actix::clock::timeout(within, rx.recv())
        .await
        .expect("an event in time")
        .expect("channel open")
}

struct Pair {
    server: NatsServer,
    users: Vec<User>,
    main: Platform,
    p0: Platform,
    main_link: NatsLink,
    p0_link: NatsLink,
}

fn pair(lease: Duration) -> Pair {
    pair_with(lease, lease)
}

fn pair_with(lease: Duration, p0_lease: Duration) -> Pair {
    let users = vec![User::new(MAIN), User::new("P0"), User::new("P1")];
    let server =
        NatsServer::start("rade", &users).expect("nats-server (apt-get install nats-server)");
    let main = Platform::start(PlatformConfig::named("rade").with_lease(lease));
    let mut p0_config = PlatformConfig::named("rade");
    // Beating as often as main expects, whatever lease it holds itself.
    p0_config.liveness = rade_runtime::LivenessConfig {
        lease: p0_lease,
        beat: lease / 4,
    };
    let p0 = Platform::start(p0_config);
    let join = |p: &Platform, u: &User| {
        NatsLink::join(
            p,
            NatsOptions::new(&server.url(), &u.process).with_credentials(&u.process, &u.password),
        )
        .expect("joins")
    };
    let main_link = join(&main, &users[0]);
    let p0_link = join(&p0, &users[1]);
    main_link
        .wait_for_peers(&["P0"], Duration::from_secs(5))
        .expect("main hears P0");
    p0_link
        .wait_for_peers(&[MAIN], Duration::from_secs(5))
        .expect("P0 hears main");
    Pair {
        server,
        users,
        main,
        p0,
        main_link,
        p0_link,
    }
}

#[actix::test]
async fn a_request_crosses_processes_and_each_message_is_acknowledged_once() {
    let t = pair(Duration::from_secs(1));
    t.p0.spawn_on("P0", "P0-worker", Worker).expect("worker");
    let (tx, mut rx) = unbounded_channel();
    let contents: Vec<String> = (0..50).map(|i| format!("job{i}")).collect();
    t.main
        .spawn_on(
            "operator",
            "operator-client",
            Client {
                to: "P0-worker".into(),
                contents,
                tx,
            },
        )
        .expect("client");
    let mut informs = 0;
    let mut agrees = 0;
    while informs < 50 {
        let ev = next(&mut rx, Duration::from_secs(10)).await;
        if ev == "agree" {
            agrees += 1;
        } else {
            assert!(ev.starts_with("inform (done job"), "{ev}");
            informs += 1;
        }
    }
    assert_eq!(agrees, 50);
    let c = t.main_link.counters();
    assert_eq!(c.sent.load(Ordering::Relaxed), 50);
    assert_eq!(t.p0_link.counters().sent.load(Ordering::Relaxed), 100);
    assert_eq!(t.p0_link.counters().received.load(Ordering::Relaxed), 50);
    assert_eq!(c.refused_senders.load(Ordering::Relaxed), 0);
    // Every message acknowledged.
    let until = Instant::now() + Duration::from_secs(5);
    while t.main_link.unacknowledged() + t.p0_link.unacknowledged() > 0 && Instant::now() < until {
        actix::clock::sleep(Duration::from_millis(10)).await;
    }
    assert_eq!(t.main_link.unacknowledged() + t.p0_link.unacknowledged(), 0);
    assert_eq!(c.acked.load(Ordering::Relaxed), 50);
}

#[actix::test]
async fn an_unknown_remote_agent_is_refused_with_the_ams_failure() {
    let t = pair(Duration::from_secs(1));
    let (tx, mut rx) = unbounded_channel();
    t.main
        .spawn_on(
            "operator",
            "operator-client",
            Client {
                to: "P0-nobody".into(),
                contents: vec!["x".into()],
                tx,
            },
        )
        .expect("client");
    let ev = next(&mut rx, Duration::from_secs(10)).await;
    assert!(
        ev.contains("no-result") && ev.contains("agent not found"),
        "{ev}"
    );
}

#[actix::test]
async fn a_killed_process_is_found_lost_within_its_lease_and_its_conversations_fail() {
    let mut t = pair(Duration::from_millis(500));
    t.p0.spawn_on("P0", "P0-worker", Worker).expect("worker");
    let (tx, mut rx) = unbounded_channel();
    t.main
        .spawn_on(
            "operator",
            "operator-client",
            Client {
                to: "P0-worker".into(),
                contents: vec!["hang".into()],
                tx,
            },
        )
        .expect("client");
    assert_eq!(next(&mut rx, Duration::from_secs(10)).await, "agree");
    // Alive and beating: the conversation stays open past several leases.
    actix::clock::sleep(Duration::from_millis(1500)).await;
    assert!(rx.try_recv().is_err());
    // The process goes away (its connection closes, its beats stop).
    let gone = Instant::now();
    t.p0_link.close();
    let ev = next(&mut rx, Duration::from_secs(10)).await;
    assert!(ev.contains("P0 lost: no heartbeat"), "{ev}");
    assert!(
        gone.elapsed() < Duration::from_secs(3),
        "{:?}",
        gone.elapsed()
    );
    assert!(t.main.liveness().is_lost("P0"));
}

#[actix::test]
async fn messages_sent_while_the_server_restarts_are_delivered_once_after_it() {
    let mut t = pair(Duration::from_secs(1));
    t.p0.spawn_on("P0", "P0-worker", Worker).expect("worker");
    t.server.stop();
    actix::clock::sleep(Duration::from_millis(300)).await;
    let (tx, mut rx) = unbounded_channel();
    let contents: Vec<String> = (0..5).map(|i| format!("during{i}")).collect();
    t.main
        .spawn_on(
            "operator",
            "operator-client",
            Client {
                to: "P0-worker".into(),
                contents,
                tx,
            },
        )
        .expect("client");
    actix::clock::sleep(Duration::from_millis(1500)).await;
    t.server.restart().expect("restarts");
    let mut informs = 0;
    while informs < 5 {
        let ev = next(&mut rx, Duration::from_secs(20)).await;
        assert!(
            ev == "agree" || ev.starts_with("inform (done during"),
            "{ev}"
        );
        if ev.starts_with("inform") {
            informs += 1;
        }
    }
    // Nobody was found lost for the outage, and nothing was delivered twice.
    assert!(!t.main.liveness().is_lost("P0"));
    assert!(!t.p0.liveness().is_lost(MAIN));
    assert_eq!(t.p0_link.counters().received.load(Ordering::Relaxed), 5);
}

/// A process that publishes as another platform's agent: with its own credentials it may
/// only publish on subjects that name it, and a message on those that claims another
/// process's agent as `:sender` is refused and counted.
/// What a hand-made client (with process `me`'s credentials) hears back from process `to`
/// for `payload` on `subject`: it may hear acknowledgements only on its own inbox, and `to`
/// may publish them only on subjects ending in its own key. `None`: nothing within 500 ms.
async fn ask(
    client: &async_nats::Client,
    me: &str,
    to: &str,
    subject: &str,
    payload: String,
    n: u64,
) -> Option<String> {
    use futures_util::StreamExt;
    let inbox = format!("_INBOX.{me}.hand-made");
    let reply = format!("{inbox}.{n}.{to}");
    let mut sub = client.subscribe(reply.clone()).await.expect("subscribes");
    client
        .publish_with_reply(subject.to_string(), reply, payload.into())
        .await
        .expect("publishes");
    client.flush().await.expect("flush");
    let m = tokio::time::timeout(Duration::from_millis(500), sub.next())
        .await
        .ok()??;
    Some(String::from_utf8_lossy(&m.payload).to_string())
}

#[actix::test]
async fn a_process_that_publishes_as_another_platforms_agent_is_refused() {
    let t = pair(Duration::from_secs(1));
    t.p0.spawn_on("P0", "P0-worker", Worker).expect("worker");
    let p1 = &t.users[2];
    let intruder =
        async_nats::ConnectOptions::with_user_and_password(p1.process.clone(), p1.password.clone())
            .connect(t.server.url())
            .await
            .expect("P1 connects");
    let forged = AclMessage::new(P::Request)
        .with_sender("operator-client@rade")
        .with_receiver("P0-worker@rade")
        .with_protocol("fipa-request")
        .with_conversation_id("forged-1")
        .with_content("steal");
    // On its own subject, claiming the operator's agent: refused by the receiver.
    let text = ask(
        &intruder,
        "P1",
        "P0",
        "rade.rade.P0.P0-worker.P1",
        forged.to_fipa_string(),
        1,
    )
    .await
    .expect("an answer");
    assert!(
        text.starts_with("refused: the sender operator-client is not an agent of process P1"),
        "{text}"
    );
    assert_eq!(
        t.p0_link.counters().refused_senders.load(Ordering::Relaxed),
        1
    );
    // On the operator's subject: the server does not let it publish there at all.
    let r = ask(
        &intruder,
        "P1",
        "P0",
        "rade.rade.P0.P0-worker.main",
        forged.to_fipa_string(),
        2,
    )
    .await;
    assert!(r.is_none(), "the server let P1 publish as main: {r:?}");
    assert_eq!(t.p0_link.counters().received.load(Ordering::Relaxed), 0);
    // Nor fence P0, which only the main process may (P0 would stop its agents).
    intruder
        .publish("rade.rade.fence.P0", Vec::new().into())
        .await
        .expect("publishes");
    intruder.flush().await.expect("flush");
    // Nor hear the acknowledgements that go to the main process (the next test of the
    // subscription is a message main sends P0: the intruder must not see its ack).
    {
        use futures_util::StreamExt;
        let mut eavesdrop = intruder
            .subscribe("_INBOX.main.>")
            .await
            .expect("the client sends the subscription");
        intruder.flush().await.expect("flush");
        let m = AclMessage::new(P::Inform)
            .with_sender("operator-client@rade")
            .with_receiver("P0-worker@rade")
            .with_content("heard?");
        t.main.route(m);
        let heard = tokio::time::timeout(Duration::from_millis(500), eavesdrop.next()).await;
        assert!(heard.is_err(), "P1 heard main's acks: {heard:?}");
    }
    actix::clock::sleep(Duration::from_millis(200)).await;
    assert!(!t.p0_link.fenced(), "P1 fenced P0");
    // As itself, P1's agent is heard.
    let honest = AclMessage::new(P::Request)
        .with_sender("P1-delegation@rade")
        .with_receiver("P0-worker@rade")
        .with_protocol("fipa-request")
        .with_conversation_id("honest-1")
        .with_content("ok");
    // P0 knows P1's agents once it hears P1 beat.
    intruder
        .publish("rade.rade.beat.P1", Vec::new().into())
        .await
        .expect("beats");
    intruder.flush().await.expect("flush");
    t.p0_link
        .wait_for_peers(&["P1"], Duration::from_secs(5))
        .expect("P0 hears P1");
    let text = ask(
        &intruder,
        "P1",
        "P0",
        "rade.rade.P0.P0-worker.P1",
        honest.to_fipa_string(),
        3,
    )
    .await
    .expect("an answer");
    assert_eq!(text, "ok");
    // One from P1, one from main (the inform above).
    assert_eq!(t.p0_link.counters().received.load(Ordering::Relaxed), 2);
}

/// A process that stops beating (paused, say) is found lost; when it beats again it is told
/// so and stops its agents, so that it does not go on with work repaired around.
#[actix::test]
async fn a_process_found_lost_that_beats_again_is_fenced_and_stops_its_agents() {
    // P0's own keeper holds a long lease: its silence stands for a stopped process, which
    // does not see itself stop.
    let t = pair_with(Duration::from_millis(400), Duration::from_secs(30));
    t.p0.spawn_on("P0", "P0-worker", Worker).expect("worker");
    t.p0.liveness().silence("P0");
    let until = Instant::now() + Duration::from_secs(5);
    while !t.main.liveness().is_lost("P0") && Instant::now() < until {
        actix::clock::sleep(Duration::from_millis(10)).await;
    }
    assert!(t.main.liveness().is_lost("P0"));
    assert!(!t.p0_link.fenced());
    // It comes back.
    t.p0.liveness().resume("P0");

    let until = Instant::now() + Duration::from_secs(5);
    while !t.p0_link.fenced() && Instant::now() < until {
        actix::clock::sleep(Duration::from_millis(10)).await;
    }
    assert!(t.p0_link.fenced(), "told it was found lost");
    let until = Instant::now() + Duration::from_secs(5);
    while t.p0.state_of("P0-worker").is_some() && Instant::now() < until {
        actix::clock::sleep(Duration::from_millis(10)).await;
    }
    assert_eq!(t.p0.state_of("P0-worker"), None, "its agents stopped");
    // And the main process still holds it lost: nothing it sends is taken back.
    assert!(t.main.liveness().is_lost("P0"));
}
