//! The agent platform end to end: real actors exchanging real ACL messages. Each test says
//! what a user relies on; it passes when the observed messages and states are exactly so.

use std::time::Duration;

use rade_acl::protocol::monitor::check_trace;
use rade_acl::protocol::Performatives;
use rade_acl::{AclMessage, Performative as P, Protocol};
use rade_runtime::{
    Agent, AgentContext, AgentState, InitiatorHandler, Platform, PlatformConfig, Reply,
    ResponderHandler,
};
use tokio::sync::mpsc::{unbounded_channel, UnboundedReceiver, UnboundedSender};

type Tx = UnboundedSender<String>;

async fn next(rx: &mut UnboundedReceiver<String>) -> String {
    actix::clock::timeout(Duration::from_secs(5), rx.recv())
        .await
        .expect("an event within 5 s")
        .expect("channel open")
}

/// Waits until `done` holds, polling, for at most 5 s; the assertion that follows says what
/// was expected.
async fn until(done: impl Fn() -> bool) {
    let deadline = std::time::Instant::now() + Duration::from_secs(5);
    while !done() && std::time::Instant::now() < deadline {
        actix::clock::sleep(Duration::from_millis(2)).await;
    }
}

/// Answers fipa-request: "ok" → agree then inform; "no" → refuse; "later" → agree, inform
/// after 20 ms; "boom" → panics.
struct Worker;
struct WorkerRequests;

impl Agent for Worker {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        ctx.register_responder(Protocol::Request, WorkerRequests);
    }
    fn handle_message(&mut self, _msg: AclMessage, _ctx: &mut AgentContext<Self>) {}
    fn handle_timer(&mut self, tag: u64, ctx: &mut AgentContext<Self>) {
        for (cid, ini) in ctx.responder_sessions(Protocol::Request) {
            let _ = ctx.respond(&cid, &ini, Reply::Inform(format!("late {tag}")));
        }
    }
}

impl ResponderHandler<Worker> for WorkerRequests {
    fn prepare_response(
        &mut self,
        _: &mut Worker,
        req: &AclMessage,
        ctx: &mut AgentContext<Worker>,
    ) -> Reply {
        match req.content.as_deref() {
            Some("no") => Reply::Refuse("(busy)".into()),
            Some("boom") => panic!("worker exploded"),
            Some("hang") => Reply::Agree,
            Some("later") => {
                ctx.schedule(Duration::from_millis(20), 7);
                Reply::Agree
            }
            _ => Reply::Agree,
        }
    }
    fn prepare_result(
        &mut self,
        _: &mut Worker,
        req: &AclMessage,
        _: &mut AgentContext<Worker>,
    ) -> Reply {
        match req.content.as_deref() {
            Some("later") | Some("hang") => Reply::Later,
            _ => Reply::Inform("(done)".into()),
        }
    }
}

/// Sends one request to `to` with `content` and reports every callback on `tx`.
struct Client {
    to: String,
    content: String,
    tx: Tx,
}
struct ClientEvents(Tx);

impl Agent for Client {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        let m = AclMessage::new(P::Request)
            .with_receiver(self.to.as_str())
            .with_content(self.content.clone());
        ctx.initiate(Protocol::Request, m, ClientEvents(self.tx.clone()))
            .expect("initiate");
    }
    fn handle_message(&mut self, msg: AclMessage, _: &mut AgentContext<Self>) {
        let _ = self.tx.send(format!("stray {}", msg.performative));
    }
}

impl InitiatorHandler<Client> for ClientEvents {
    fn handle_agree(&mut self, _: &mut Client, _: &AclMessage, _: &mut AgentContext<Client>) {
        let _ = self.0.send("agree".into());
    }
    fn handle_refuse(&mut self, _: &mut Client, m: &AclMessage, _: &mut AgentContext<Client>) {
        let _ = self
            .0
            .send(format!("refuse {}", m.content.clone().unwrap_or_default()));
    }
    fn handle_inform(&mut self, _: &mut Client, m: &AclMessage, _: &mut AgentContext<Client>) {
        let _ = self
            .0
            .send(format!("inform {}", m.content.clone().unwrap_or_default()));
    }
    fn handle_failure(&mut self, _: &mut Client, m: &AclMessage, _: &mut AgentContext<Client>) {
        let _ = self
            .0
            .send(format!("failure {}", m.content.clone().unwrap_or_default()));
    }
    fn handle_undeliverable(
        &mut self,
        _: &mut Client,
        r: &str,
        reason: &str,
        _: &mut AgentContext<Client>,
    ) {
        let _ = self.0.send(format!("undeliverable {r}: {reason}"));
    }
    fn handle_timeout(
        &mut self,
        _: &mut Client,
        r: &str,
        e: &Performatives,
        _: &mut AgentContext<Client>,
    ) {
        let _ = self.0.send(format!("timeout {r} expecting {e}"));
    }
    fn handle_finished(&mut self, _: &mut Client, _: &mut AgentContext<Client>) {
        let _ = self.0.send("finished".into());
    }
}

fn client(p: &Platform, name: &str, to: &str, content: &str) -> UnboundedReceiver<String> {
    let (tx, rx) = unbounded_channel();
    p.spawn(
        name,
        Client {
            to: to.into(),
            content: content.into(),
            tx,
        },
    )
    .expect("spawn client");
    rx
}

#[actix::test]
async fn request_round_trip_through_handlers_and_the_trace_conforms() {
    let p = Platform::start(PlatformConfig::named("t").sniffing());
    p.spawn("worker", Worker).expect("spawn");
    let mut rx = client(&p, "client", "worker", "ok");
    assert_eq!(next(&mut rx).await, "agree");
    assert_eq!(next(&mut rx).await, "inform (done)");
    assert_eq!(next(&mut rx).await, "finished");
    let trace: Vec<AclMessage> = p.trace().into_iter().map(|e| e.msg).collect();
    assert_eq!(trace.len(), 3);
    assert_eq!(trace[0].sender_name(), "client@t");
    for r in check_trace(&trace) {
        assert!(r.is_ok(), "{r}");
    }
}

#[actix::test]
async fn refusal_and_deferred_results() {
    let p = Platform::start(PlatformConfig::named("t"));
    p.spawn("worker", Worker).expect("spawn");
    let mut rx = client(&p, "c1", "worker", "no");
    assert_eq!(next(&mut rx).await, "refuse (busy)");
    assert_eq!(next(&mut rx).await, "finished");
    let mut rx = client(&p, "c2", "worker", "later");
    assert_eq!(next(&mut rx).await, "agree");
    assert_eq!(next(&mut rx).await, "inform late 7");
    assert_eq!(next(&mut rx).await, "finished");
}

#[actix::test]
async fn messages_to_unknown_or_deleted_agents_come_back_as_ams_failures() {
    let p = Platform::start(PlatformConfig::named("t"));
    let mut rx = client(&p, "c1", "nobody", "ok");
    assert_eq!(next(&mut rx).await, "undeliverable nobody@t: ((MTS-error (agent-identifier :name nobody@t) \"agent not found: nobody@t\"))");
    assert_eq!(next(&mut rx).await, "finished");
    p.spawn("worker", Worker).expect("spawn");
    p.kill("worker").expect("kill");
    assert_eq!(p.state_of("worker"), None);
    let mut rx = client(&p, "c2", "worker", "ok");
    assert!(next(&mut rx).await.starts_with("undeliverable worker@t"));
    assert!(
        p.stats()
            .undeliverable
            .load(std::sync::atomic::Ordering::Relaxed)
            >= 2
    );
}

#[actix::test]
async fn silent_responders_time_out() {
    struct Mute;
    impl Agent for Mute {
        fn handle_message(&mut self, _: AclMessage, _: &mut AgentContext<Self>) {}
    }
    let t = rade_acl::protocol::Timeouts {
        response: Duration::from_millis(50),
        ..Default::default()
    };
    let p = Platform::start(PlatformConfig::named("t").with_timeouts(t));
    p.spawn("mute", Mute).expect("spawn");
    let mut rx = client(&p, "c", "mute", "ok");
    assert_eq!(
        next(&mut rx).await,
        "timeout mute@t expecting agree, failure, inform, not-understood, refuse"
    );
    assert_eq!(next(&mut rx).await, "finished");
}

#[actix::test]
async fn suspended_agents_keep_their_messages_until_resumed() {
    let p = Platform::start(PlatformConfig::named("t"));
    p.spawn("worker", Worker).expect("spawn");
    until(|| p.state_of("worker") == Some(AgentState::Active)).await;
    assert_eq!(p.state_of("worker"), Some(AgentState::Active));
    p.suspend("worker").expect("suspend");
    assert_eq!(p.state_of("worker"), Some(AgentState::Suspended));
    assert!(
        p.suspend("worker").is_err(),
        "suspending twice is an illegal transition"
    );
    let mut rx = client(&p, "c", "worker", "ok");
    assert!(
        actix::clock::timeout(Duration::from_millis(100), rx.recv())
            .await
            .is_err(),
        "no answer while suspended"
    );
    p.resume("worker").expect("resume");
    assert_eq!(next(&mut rx).await, "agree");
    assert_eq!(next(&mut rx).await, "inform (done)");
}

#[actix::test]
async fn a_panicking_handler_is_contained_and_the_platform_keeps_running() {
    let p = Platform::start(PlatformConfig::named("t"));
    // Not supervised: deregistered, and its open session is answered with failure.
    p.spawn("fragile", Worker).expect("spawn");
    let mut rx = client(&p, "c1", "fragile", "boom");
    assert!(
        next(&mut rx).await.starts_with("failure"),
        "the crash answers the open request"
    );
    until(|| p.state_of("fragile").is_none()).await;
    assert_eq!(p.state_of("fragile"), None);
    // Supervised: rebuilt, set up again, and serving.
    p.spawn_supervised("sturdy", || Worker, 3).expect("spawn");
    let mut rx = client(&p, "c2", "sturdy", "boom");
    assert!(next(&mut rx).await.starts_with("failure"));
    let mut rx = client(&p, "c3", "sturdy", "ok");
    assert_eq!(next(&mut rx).await, "agree");
    assert_eq!(next(&mut rx).await, "inform (done)");
    assert_eq!(
        p.stats()
            .restarts
            .load(std::sync::atomic::Ordering::Relaxed),
        1
    );
    assert!(p.stats().panics.load(std::sync::atomic::Ordering::Relaxed) >= 2);
}

#[actix::test]
async fn ams_answers_fipa_requests_over_acl() {
    let p = Platform::start(PlatformConfig::named("t"));
    p.spawn("worker", Worker).expect("spawn");
    until(|| p.state_of("worker") == Some(AgentState::Active)).await;
    let q = AclMessage::new(P::Request)
        .with_receiver(p.ams())
        .with_protocol("fipa-request")
        .with_language("fipa-sl0")
        .with_ontology("FIPA-Agent-Management")
        .with_content("((action (agent-identifier :name ams@t) (search (ams-agent-description :state active) (search-constraints :max-results -1))))");
    let r = p.request(q, Duration::from_secs(2)).await.expect("reply");
    assert_eq!(r.performative, P::Inform);
    let c = r.content.expect("content");
    assert!(c.contains("worker@t") && c.contains("ams@t"), "{c}");
    // Only the agent itself may deregister itself.
    let d = AclMessage::new(P::Request)
        .with_receiver(p.ams())
        .with_protocol("fipa-request")
        .with_content("((action (agent-identifier :name ams@t) (deregister (ams-agent-description :name (agent-identifier :name worker@t)))))");
    let r = p
        .request(d.clone(), Duration::from_secs(2))
        .await
        .expect("reply");
    assert_eq!(r.performative, P::Refuse);
    assert!(r.content.expect("content").contains("unauthorised"));
    // Nor can another agent speak as it: the transport stamps the sender, and a message
    // claiming to come from worker@t (the spoof of the deregistration check) is
    // refused with a failure from the AMS, counted, and never reaches the AMS.
    let forged = d.clone().with_sender("worker");
    let r = p
        .request(forged, Duration::from_secs(2))
        .await
        .expect("reply");
    assert_eq!(r.performative, P::Failure);
    assert_eq!(r.sender_name(), "ams@t");
    assert!(r.content.expect("content").contains("not worker@t"));
    assert_eq!(
        p.stats().forged.load(std::sync::atomic::Ordering::Relaxed),
        1
    );
    assert_eq!(p.state_of("worker"), Some(AgentState::Active));
    let bad = AclMessage::new(P::Request)
        .with_receiver(p.ams())
        .with_protocol("fipa-request")
        .with_content("((nonsense");
    let r = p.request(bad, Duration::from_secs(2)).await.expect("reply");
    assert_eq!(r.performative, P::NotUnderstood);
}

#[actix::test]
async fn many_agents_register_concurrently() {
    let p = Platform::start(PlatformConfig::named("t"));
    // Spawn from several tasks at once; names collide on purpose.
    let mut tasks = Vec::new();
    for t in 0..4 {
        let p = p.clone();
        tasks.push(actix::spawn(async move {
            let mut ok = 0;
            for i in 0..300 {
                if p.spawn(&format!("a{}", (t * 250 + i) % 1000), Worker)
                    .is_ok()
                {
                    ok += 1;
                }
                if i % 50 == 0 {
                    actix::clock::sleep(Duration::from_millis(0)).await;
                }
            }
            ok
        }));
    }
    let mut total = 0;
    for t in tasks {
        total += t.await.expect("task");
    }
    assert_eq!(total, 1000, "each distinct name registered exactly once");
    until(|| {
        let agents = p.agents();
        agents.len() == 1001 && agents.iter().all(|a| a.state == AgentState::Active)
    })
    .await;
    let agents = p.agents();
    assert_eq!(agents.len(), 1001, "1000 workers and the AMS");
    assert!(agents.iter().all(|a| a.state == AgentState::Active));
    assert!(p.spawn("a1", Worker).is_err());
    assert!(p.spawn("bad name", Worker).is_err());
}

/// Waits after setup; a message must wake it (FIPA Wait / Wake Up).
struct Sleeper(Tx);
impl Agent for Sleeper {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        ctx.wait();
    }
    fn handle_message(&mut self, msg: AclMessage, _: &mut AgentContext<Self>) {
        let _ = self.0.send(msg.content.unwrap_or_default());
    }
}

#[actix::test]
async fn a_waiting_agent_is_woken_by_a_message() {
    let p = Platform::start(PlatformConfig::named("t"));
    let (tx, mut rx) = unbounded_channel();
    p.spawn("sleeper", Sleeper(tx)).expect("spawn");
    until(|| p.state_of("sleeper") == Some(AgentState::Waiting)).await;
    assert_eq!(p.state_of("sleeper"), Some(AgentState::Waiting));
    p.route(
        AclMessage::new(P::Inform)
            .with_sender("x")
            .with_receiver("sleeper")
            .with_content("wake"),
    );
    assert_eq!(next(&mut rx).await, "wake");
    assert_eq!(p.state_of("sleeper"), Some(AgentState::Active));
}

/// Agrees to a request and never finishes it; answers cancel with inform.
struct Slow;
struct SlowRequests;
impl Agent for Slow {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        ctx.register_responder(Protocol::Request, SlowRequests);
    }
    fn handle_message(&mut self, _: AclMessage, _: &mut AgentContext<Self>) {}
}
impl ResponderHandler<Slow> for SlowRequests {
    fn prepare_response(
        &mut self,
        _: &mut Slow,
        _: &AclMessage,
        _: &mut AgentContext<Slow>,
    ) -> Reply {
        Reply::Agree
    }
    fn handle_cancel(
        &mut self,
        _: &mut Slow,
        _: &AclMessage,
        _: &AclMessage,
        _: &mut AgentContext<Slow>,
    ) -> Reply {
        Reply::Inform("((done cancelled))".into())
    }
}

/// Requests, and cancels as soon as the responder agrees.
struct Canceller(Tx);
struct CancellerEvents(Tx);
impl Agent for Canceller {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        let m = AclMessage::new(P::Request)
            .with_receiver("slow")
            .with_content("(work)");
        ctx.initiate(Protocol::Request, m, CancellerEvents(self.0.clone()))
            .expect("initiate");
    }
    fn handle_message(&mut self, m: AclMessage, _: &mut AgentContext<Self>) {
        let _ = self.0.send(format!("stray {}", m.performative));
    }
    fn handle_protocol_error(
        &mut self,
        m: AclMessage,
        e: rade_acl::ProtocolError,
        _: &mut AgentContext<Self>,
    ) {
        let _ = self.0.send(format!("error {} {e}", m.performative));
    }
}
impl InitiatorHandler<Canceller> for CancellerEvents {
    fn handle_agree(
        &mut self,
        _: &mut Canceller,
        m: &AclMessage,
        ctx: &mut AgentContext<Canceller>,
    ) {
        let cid = m.conversation_id.clone().expect("conversation id");
        ctx.cancel(&cid, None, Some("(work)".into()))
            .expect("cancel");
        let _ = self.0.send("agree, cancelling".into());
    }
    fn handle_cancel_answered(
        &mut self,
        _: &mut Canceller,
        r: &str,
        cancelled: bool,
        _: &mut AgentContext<Canceller>,
    ) {
        let _ = self.0.send(format!("cancel answered by {r}: {cancelled}"));
    }
    fn handle_finished(&mut self, _: &mut Canceller, _: &mut AgentContext<Canceller>) {
        let _ = self.0.send("finished".into());
    }
}

#[actix::test]
async fn cancel_meta_protocol_through_the_runtime_and_late_messages_are_typed_errors() {
    let p = Platform::start(PlatformConfig::named("t").sniffing());
    p.spawn("slow", Slow).expect("spawn");
    let (tx, mut rx) = unbounded_channel();
    p.spawn("canceller", Canceller(tx)).expect("spawn");
    assert_eq!(next(&mut rx).await, "agree, cancelling");
    assert_eq!(next(&mut rx).await, "cancel answered by slow@t: true");
    assert_eq!(next(&mut rx).await, "finished");
    let trace: Vec<AclMessage> = p.trace().into_iter().map(|e| e.msg).collect();
    assert_eq!(
        trace.iter().map(|m| m.performative).collect::<Vec<_>>(),
        [P::Request, P::Agree, P::Cancel, P::Inform]
    );
    for r in check_trace(&trace) {
        assert!(r.is_ok(), "{r}");
    }
    // A reply in the ended conversation reaches the agent as a typed error, not a stray.
    let mut late = trace[1].clone();
    late.receivers = vec!["canceller@t".into()];
    p.route(late);
    let e = next(&mut rx).await;
    assert!(
        e.starts_with("error agree conversation") && e.contains("has ended"),
        "{e}"
    );
}

/// Sends three messages to `sink` in setup: with its own local name as sender, with its
/// qualified name, and claiming to be `worker`; reports what comes back.
struct Talker(Tx);
impl Agent for Talker {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        for (sender, text) in [
            ("talker", "local"),
            ("talker@t", "qualified"),
            ("worker", "forged"),
        ] {
            ctx.send(
                AclMessage::new(P::Inform)
                    .with_sender(sender)
                    .with_receiver("sink")
                    .with_content(text),
            );
        }
    }
    fn handle_message(&mut self, msg: AclMessage, _ctx: &mut AgentContext<Self>) {
        let _ = self
            .0
            .send(format!("{} from {}", msg.performative, msg.sender_name()));
    }
}

/// Reports each message as `content from sender`.
struct Sink(Tx);
impl Agent for Sink {
    fn handle_message(&mut self, msg: AclMessage, _ctx: &mut AgentContext<Self>) {
        let _ = self.0.send(format!(
            "{} from {}",
            msg.content.as_deref().unwrap_or(""),
            msg.sender_name()
        ));
    }
}

#[actix::test]
async fn the_transport_stamps_senders_and_refuses_forged_ones() {
    let p = Platform::start(PlatformConfig::named("t"));
    let (sink_tx, mut sink_rx) = unbounded_channel();
    let (talker_tx, mut talker_rx) = unbounded_channel();
    p.spawn("sink", Sink(sink_tx)).expect("spawn");
    p.spawn("talker", Talker(talker_tx)).expect("spawn");
    assert_eq!(next(&mut sink_rx).await, "local from talker@t");
    assert_eq!(next(&mut sink_rx).await, "qualified from talker@t");
    assert_eq!(next(&mut talker_rx).await, "failure from ams@t");
    // The forged one never arrived.
    actix::clock::sleep(Duration::from_millis(50)).await;
    assert!(sink_rx.try_recv().is_err());
    assert_eq!(
        p.stats().forged.load(std::sync::atomic::Ordering::Relaxed),
        1
    );
}

/// An agent with no handlers at all: every method is the trait's default.
struct Blank;
impl Agent for Blank {}

#[actix::test]
async fn an_unhandled_request_is_answered_not_understood_and_an_inform_is_not() {
    let p = Platform::start(PlatformConfig::named("t"));
    p.spawn("blank", Blank).expect("spawn");
    // A request that no handler takes: FIPA's not-understood comes back at once, with the
    // reason, instead of the caller waiting out its deadline.
    let ask = AclMessage::new(P::Request)
        .with_receiver("blank")
        .with_content("((action (agent-identifier :name blank@t) (work)))");
    let started = std::time::Instant::now();
    let r = p
        .request(ask, Duration::from_secs(5))
        .await
        .expect("an answer");
    assert_eq!(r.performative, P::NotUnderstood);
    assert!(started.elapsed() < Duration::from_secs(2));
    let why = r.content.expect("a reason");
    assert!(
        why.contains("unexpected-act") && why.contains("no handler"),
        "{why}"
    );
    // The gateway gave the request the protocol its performative opens.
    assert_eq!(r.protocol.as_deref(), Some("fipa-request"));
    // A statement is not answered (two default agents must not bounce not-understood).
    let tell = AclMessage::new(P::Inform)
        .with_receiver("blank")
        .with_content("((weather fine))");
    assert!(matches!(
        p.request(tell, Duration::from_millis(200)).await,
        Err(rade_runtime::GatewayError::Timeout(_))
    ));
}

#[test]
fn agent_ids_come_from_strings_too() {
    let owned: rade_acl::AgentId = String::from("uav1@base").into();
    let borrowed: rade_acl::AgentId = "uav1@base".into();
    assert_eq!(owned, borrowed);
}

/// Counts calls; finishes with its count when told to, after `after` timer ticks.
struct Tally {
    n: u32,
    down: Option<Tx>,
}
impl Agent for Tally {
    fn takedown(&mut self, _ctx: &mut AgentContext<Self>) {
        if let Some(tx) = &self.down {
            let _ = tx.send(format!("takedown at {}", self.n));
        }
    }
    fn handle_timer(&mut self, _tag: u64, ctx: &mut AgentContext<Self>) {
        ctx.finish(self.n);
    }
}

#[actix::test]
async fn a_handle_awaits_the_value_an_agent_finishes_with_and_calls_into_it() {
    let p = Platform::start(PlatformConfig::named("h"));
    let h = p
        .spawn_with_handle("tally", Tally { n: 0, down: None })
        .expect("spawn");
    assert_eq!(h.aid().name, "tally@h");
    // Object-to-agent calls run between callbacks and return the closure's value.
    for want in 1..=3 {
        let got = h
            .call(Duration::from_secs(1), |a: &mut Tally, _ctx| {
                a.n += 1;
                a.n
            })
            .await
            .expect("called");
        assert_eq!(got, want);
    }
    // A join that times out says so; the agent is still running.
    assert!(matches!(
        h.join::<u32>(Duration::from_millis(30)).await,
        Err(rade_runtime::HandleError::Timeout { .. })
    ));
    assert!(!h.is_finished());
    // The call may use the context: here it sets the timer whose handler finishes.
    h.call(Duration::from_secs(1), |_a: &mut Tally, ctx| {
        ctx.schedule(Duration::from_millis(10), 0);
    })
    .await
    .expect("called");
    assert_eq!(h.join::<u32>(Duration::from_secs(2)).await, Ok(Some(3)));
    assert!(h.is_finished());
    assert_eq!(
        h.join::<u32>(Duration::from_secs(1)).await,
        Ok(None),
        "handed out once"
    );
    assert!(matches!(
        h.call(Duration::from_secs(1), |a: &mut Tally, _| a.n).await,
        Err(rade_runtime::HandleError::Ended { .. })
    ));
    assert_eq!(p.state_of("tally"), None, "deregistered");
    // The wrong type is an error, not a panic.
    let h = p
        .spawn_with_handle("other", Tally { n: 7, down: None })
        .expect("spawn");
    h.call(Duration::from_secs(1), |_a: &mut Tally, ctx| {
        ctx.schedule(Duration::ZERO, 0)
    })
    .await
    .expect("called");
    assert!(matches!(
        h.join::<String>(Duration::from_secs(2)).await,
        Err(rade_runtime::HandleError::WrongType { .. })
    ));
}

#[actix::test]
async fn shutdown_and_wait_returns_after_every_takedown_ran() {
    let p = Platform::start(PlatformConfig::named("s"));
    let (tx, mut rx) = unbounded_channel();
    for i in 0..20 {
        p.spawn(
            &format!("a{i}"),
            Tally {
                n: i,
                down: Some(tx.clone()),
            },
        )
        .expect("spawn");
    }
    p.shutdown_and_wait(Duration::from_secs(5))
        .await
        .expect("every agent ended");
    // Every takedown has already run: the channel holds all twenty, no waiting needed.
    let mut seen = 0;
    while rx.try_recv().is_ok() {
        seen += 1;
    }
    assert_eq!(seen, 20);
    assert!(p.agents().is_empty(), "{:?}", p.agents());
    assert!(
        p.spawn("late", Blank).is_err(),
        "no new agents after shutdown"
    );
}

/// Reports whether each message came from `talker`, by local and by qualified name.
struct Judge(Tx);
impl Agent for Judge {
    fn handle_message(&mut self, msg: AclMessage, ctx: &mut AgentContext<Self>) {
        let _ = self.0.send(format!(
            "{} {} {} {}",
            msg.sender_name(),
            ctx.is_from(&msg, "talker"),
            ctx.is_from(&msg, "talker@t"),
            ctx.is_from(&msg, "sink")
        ));
    }
}

#[actix::test]
async fn a_sender_is_recognised_by_its_local_or_qualified_name() {
    let p = Platform::start(PlatformConfig::named("t"));
    let (tx, mut rx) = unbounded_channel();
    p.spawn("sink", Judge(tx)).expect("spawn");
    let (ttx, _trx) = unbounded_channel();
    p.spawn("talker", Talker(ttx)).expect("spawn");
    // The qualified sender name compares equal to both forms of the name it was spawned as.
    assert_eq!(next(&mut rx).await, "talker@t true true false");
    assert_eq!(next(&mut rx).await, "talker@t true true false");
    assert!(p.same_agent("talker", "talker@t"));
}

/// Ends itself after `after`, having started `child` (if any) first: agents started while
/// the platform runs are waited for too.
struct EndsLater {
    after: Duration,
    child: Option<Duration>,
}

impl Agent for EndsLater {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        if let Some(after) = self.child.take() {
            let name = format!("{}-child", ctx.aid().local_name());
            ctx.platform()
                .spawn(&name, EndsLater { after, child: None })
                .expect("spawn the child");
        }
        ctx.schedule(self.after, 0);
    }
    fn handle_timer(&mut self, _: u64, ctx: &mut AgentContext<Self>) {
        ctx.stop();
    }
}

/// A service: never ends by itself.
struct Forever;
impl Agent for Forever {}

#[actix::test]
async fn run_until_done_waits_for_the_agents_but_not_the_services() {
    let p = Platform::start(PlatformConfig::named("done"));
    p.spawn("svc", Forever).expect("spawn");
    p.mark_service("svc");
    p.spawn(
        "a",
        EndsLater {
            after: Duration::from_millis(20),
            // Outlives its parent: still waited for.
            child: Some(Duration::from_millis(80)),
        },
    )
    .expect("spawn");
    p.run_until_done(Duration::from_secs(5))
        .await
        .expect("every agent ended");
    assert!(
        p.agents().is_empty(),
        "the services were shut down too: {:?}",
        p.agents()
    );

    // An agent that never ends: the deadline passes, the error names it, and the
    // platform is still running.
    let q = Platform::start(PlatformConfig::named("stuck"));
    q.spawn("stuck", Forever).expect("spawn");
    let err = q
        .run_until_done(Duration::from_millis(50))
        .await
        .expect_err("it never ends");
    assert_eq!(err.running, vec!["stuck@stuck".to_string()]);
    assert!(q.spawn("more", Forever).is_ok(), "still running");
    q.shutdown_and_wait(Duration::from_secs(1))
        .await
        .expect("stops");
}

/// Counts the `inform`s it is given and tells the AMS failures it gets.
struct Tallier {
    informs: std::rc::Rc<std::cell::Cell<usize>>,
    failures: Tx,
}

impl Agent for Tallier {
    fn handle_message(&mut self, msg: AclMessage, _: &mut AgentContext<Self>) {
        match msg.performative {
            P::Inform => self.informs.set(self.informs.get() + 1),
            P::Failure => {
                let _ = self.failures.send(msg.content.unwrap_or_default());
            }
            _ => {}
        }
    }
}

#[actix::test]
async fn a_full_mailbox_sends_the_sender_a_failure_and_is_counted() {
    let p = Platform::start(PlatformConfig::named("mb").with_mailbox(8));
    assert_eq!(p.mailbox_capacity(), 8);
    let informs = std::rc::Rc::new(std::cell::Cell::new(0));
    let (tx, mut rx) = unbounded_channel();
    p.spawn(
        "slow",
        Tallier {
            informs: informs.clone(),
            failures: unbounded_channel().0,
        },
    )
    .expect("spawn");
    p.spawn(
        "sender",
        Tallier {
            informs: std::rc::Rc::new(std::cell::Cell::new(0)),
            failures: tx,
        },
    )
    .expect("spawn");
    // 50 messages in one burst, before the receiver runs: only what its mailbox holds is
    // delivered; every other copy comes back to its sender.
    for _ in 0..50 {
        p.route(
            AclMessage::new(P::Inform)
                .with_sender(p.full_name("sender"))
                .with_receiver(p.full_name("slow"))
                .with_content("x"),
        );
    }
    let full = p.stats().full.load(std::sync::atomic::Ordering::Relaxed);
    let delivered = 50 - full as usize;
    assert!(full > 0 && delivered >= 8, "{full} full");
    let first = next(&mut rx).await;
    assert!(first.contains("mailbox-full"), "{first}");
    for _ in 1..full {
        assert!(next(&mut rx).await.contains("mailbox-full"));
    }
    until(|| informs.get() == delivered).await;
    // Read, the mailbox takes messages again.
    p.route(
        AclMessage::new(P::Inform)
            .with_sender(p.full_name("sender"))
            .with_receiver(p.full_name("slow"))
            .with_content("again"),
    );
    until(|| informs.get() == delivered + 1).await;
    assert_eq!(
        p.stats().full.load(std::sync::atomic::Ordering::Relaxed),
        full,
        "nothing more refused"
    );
}

/// `Platform::quiescent` (issue 24: counts read once the platform is quiet, not after a
/// number of polls): a message routed and not yet handled keeps it false; once the
/// receiver has handled it, true.
#[actix::test]
async fn the_platform_is_quiescent_once_every_delivered_message_is_handled() {
    let p = Platform::start(PlatformConfig::named("q"));
    let (tx, mut rx) = unbounded_channel();
    p.spawn("sink", Sink(tx)).expect("spawn");
    until(|| p.quiescent()).await;
    assert!(p.quiescent(), "nothing delivered yet");
    let msg = AclMessage::new(P::Inform)
        .with_receiver(rade_acl::AgentId::new("sink@q"))
        .with_content("hello");
    p.route(msg);
    // Routed and delivered to the mailbox, not handled: this task has not yielded.
    assert!(!p.quiescent(), "a message waits in the sink's mailbox");
    assert_eq!(next(&mut rx).await, "hello from ");
    until(|| p.quiescent()).await;
    assert!(p.quiescent(), "the sink has handled it");
}

/// Issue 25: a platform is found lost by its lease, not by how long an answer takes. A
/// request its agent agreed to and never answers stays open while the node beats (past
/// several leases); once the node stops beating, the conversation ends in the AMS's failure
/// within about a lease, long before the result's deadline, and later messages to its agents
/// are refused.
#[actix::test]
async fn a_conversation_with_a_lost_node_ends_within_the_lease_not_the_deadline() {
    let timeouts = rade_acl::protocol::Timeouts {
        result: Duration::from_secs(60),
        ..Default::default()
    };
    let p = Platform::start(
        PlatformConfig::named("live")
            .with_lease(Duration::from_millis(200))
            .with_timeouts(timeouts),
    );
    p.spawn_on("uav1", "uav1-worker", Worker).expect("worker");
    assert_eq!(p.node_of("uav1-worker").as_deref(), Some("uav1"));
    let (tx, mut rx) = unbounded_channel();
    p.spawn(
        "client",
        Client {
            to: "uav1-worker".into(),
            content: "hang".into(),
            tx,
        },
    )
    .expect("client");
    assert_eq!(next(&mut rx).await, "agree");
    actix::clock::sleep(Duration::from_millis(700)).await;
    assert!(
        rx.try_recv().is_err(),
        "a beating node's conversation stays open"
    );
    assert!(p.liveness().is_alive("uav1"));
    let silenced = std::time::Instant::now();
    p.liveness().silence("uav1");
    let ev = next(&mut rx).await;
    assert!(ev.starts_with("undeliverable uav1-worker@live"), "{ev}");
    assert!(ev.contains("uav1 lost: no heartbeat"), "{ev}");
    assert!(
        silenced.elapsed() < Duration::from_secs(3),
        "{:?}",
        silenced.elapsed()
    );
    assert_eq!(next(&mut rx).await, "finished");
    assert_eq!(
        p.stats()
            .nodes_lost
            .load(std::sync::atomic::Ordering::Relaxed),
        1
    );
    // Its agents are unreachable from now on.
    let (tx, mut rx) = unbounded_channel();
    p.spawn(
        "client2",
        Client {
            to: "uav1-worker".into(),
            content: "ok".into(),
            tx,
        },
    )
    .expect("client2");
    let ev = next(&mut rx).await;
    assert!(ev.contains("its node was found lost"), "{ev}");
}

/// Issue 25: with a pool of arbiters the nodes' agents run on threads of their own (one
/// node's agents together), and talk as they do on one thread.
#[actix::test]
async fn nodes_run_on_the_pool_of_arbiters_and_talk_across_threads() {
    struct Where(std::sync::mpsc::Sender<std::thread::ThreadId>);
    impl Agent for Where {
        fn setup(&mut self, _: &mut AgentContext<Self>) {
            let _ = self.0.send(std::thread::current().id());
        }
    }
    let p = Platform::start(PlatformConfig::named("pool").with_arbiters(2));
    let (tx, rx) = std::sync::mpsc::channel();
    p.spawn_on("uav1", "uav1-a", Where(tx.clone())).expect("a");
    p.spawn_on("uav1", "uav1-b", Where(tx.clone())).expect("b");
    p.spawn_on("uav2", "uav2-a", Where(tx)).expect("c");
    let t: Vec<_> = (0..3)
        .map(|_| rx.recv_timeout(Duration::from_secs(5)).expect("started"))
        .collect();
    let here = std::thread::current().id();
    assert!(t.iter().all(|id| *id != here), "not on the test's arbiter");
    let distinct: std::collections::HashSet<_> = t.iter().collect();
    assert_eq!(distinct.len(), 2, "two nodes, two arbiters: {t:?}");
    // A request and its answer across the two threads.
    p.spawn_on("uav1", "uav1-worker", Worker).expect("worker");
    let (tx, mut rx) = unbounded_channel();
    p.spawn_on(
        "uav2",
        "uav2-client",
        Client {
            to: "uav1-worker".into(),
            content: "ok".into(),
            tx,
        },
    )
    .expect("client");
    assert_eq!(next(&mut rx).await, "agree");
    assert_eq!(next(&mut rx).await, "inform (done)");
    assert_eq!(next(&mut rx).await, "finished");
    p.shutdown_and_wait(Duration::from_secs(5))
        .await
        .expect("every agent ends");
}
