//! `rade bench messaging`: rade's message transport against raw actix, side by side in one
//! run.
//!
//! * Throughput: N messages from one sender to one receiver on the same arbiter. The
//!   baseline sends the very same pre-built `AclMessage` values with `do_send` between two
//!   plain actors, so the two runs differ only by rade's transport (directory lookup,
//!   name qualification, counters, protocol dispatch), not by message size.
//! * Latency: sequential FIPA Request round trips (request → inform) between two agents,
//!   each driven by the full protocol machines on both sides.
//! * Scale: A agents with M messages routed before any is handled (all in flight at once);
//!   every one must arrive.
//! * Contract Net rounds: one initiator, ten responders that propose, the best accepted and
//!   nine rejected, the winner informs; each round is a full conversation of both roles'
//!   protocol machines (31 messages), sequential.
//! * Throughput with messages built per send (a fresh `AclMessage` each time, as agent code
//!   usually does), beside the pre-built one.
//! * Across threads: throughput, Request round trips and Contract Net rounds with the two
//!   parties on two arbiters of the pool (`PlatformConfig::with_arbiters`), the throughput
//!   beside raw actix `do_send` between actors started on two arbiters.

use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use actix::prelude::*;
use rade_acl::{AclMessage, Performative, Protocol};
use rade_runtime::{
    Agent, AgentContext, InitiatorHandler, Platform, PlatformConfig, Reply, ResponderHandler,
};
use tokio::sync::oneshot;

/// The message every throughput run sends (about the size of a small delegation reply).
pub fn sample_message() -> AclMessage {
    AclMessage::new(Performative::Inform)
        .with_sender("sender@bench")
        .with_receiver("receiver@bench")
        .with_content("((done (action (agent-identifier :name receiver@bench) (scan area-1))))")
        .with_language("fipa-sl0")
        .with_ontology("delegation")
        .with_conversation_id("C1-sender")
}

#[derive(Message)]
#[rtype(result = "()")]
struct Raw(#[allow(dead_code)] AclMessage);

struct RawReceiver {
    left: usize,
    done: Option<oneshot::Sender<()>>,
}
impl Actor for RawReceiver {
    type Context = Context<Self>;
    fn started(&mut self, ctx: &mut Context<Self>) {
        ctx.set_mailbox_capacity(0);
    }
}
impl Handler<Raw> for RawReceiver {
    type Result = ();
    fn handle(&mut self, _m: Raw, _: &mut Context<Self>) {
        self.left -= 1;
        if self.left == 0 {
            if let Some(d) = self.done.take() {
                let _ = d.send(());
            }
        }
    }
}

#[derive(Message)]
#[rtype(result = "()")]
struct Go(Vec<AclMessage>, Addr<RawReceiver>);

struct RawSender;
impl Actor for RawSender {
    type Context = Context<Self>;
}
impl Handler<Go> for RawSender {
    type Result = ();
    fn handle(&mut self, Go(msgs, to): Go, _: &mut Context<Self>) {
        for m in msgs {
            to.do_send(Raw(m));
        }
    }
}

/// Messages per second with raw actix `do_send`; `across`: sender and receiver on two
/// arbiters (threads) of their own.
pub async fn raw_actix(n: usize, across: bool) -> f64 {
    let msgs = vec![sample_message(); n];
    let (tx, rx) = oneshot::channel();
    let recv = RawReceiver {
        left: n,
        done: Some(tx),
    };
    let (a, b) = (Arbiter::new(), Arbiter::new());
    let (recv, send) = if across {
        (
            RawReceiver::start_in_arbiter(&a.handle(), |_| recv),
            RawSender::start_in_arbiter(&b.handle(), |_| RawSender),
        )
    } else {
        (recv.start(), RawSender.start())
    };
    let t = Instant::now();
    send.do_send(Go(msgs, recv));
    let _ = rx.await;
    let rate = n as f64 / t.elapsed().as_secs_f64();
    a.stop();
    b.stop();
    rate
}

/// The agent platform of a benchmark: with `across`, two arbiters, so that the agents of
/// two nodes run on two threads.
fn bench_platform(name: &str, across: bool) -> Platform {
    Platform::start(PlatformConfig::named(name).with_arbiters(if across { 2 } else { 1 }))
}

struct Counter {
    left: usize,
    done: Option<oneshot::Sender<()>>,
}
impl Agent for Counter {
    fn handle_message(&mut self, _m: AclMessage, _: &mut AgentContext<Self>) {
        self.left -= 1;
        if self.left == 0 {
            if let Some(d) = self.done.take() {
                let _ = d.send(());
            }
        }
    }
}

struct Blaster {
    msgs: Vec<AclMessage>,
}
impl Agent for Blaster {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        ctx.schedule(Duration::ZERO, 0);
    }
    fn handle_timer(&mut self, _: u64, ctx: &mut AgentContext<Self>) {
        for m in std::mem::take(&mut self.msgs) {
            ctx.send(m);
        }
    }
    fn handle_message(&mut self, _m: AclMessage, _: &mut AgentContext<Self>) {}
}

/// Sends `n` messages, each built when it is sent.
struct Builder {
    n: usize,
}
impl Agent for Builder {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        ctx.schedule(Duration::ZERO, 0);
    }
    fn handle_timer(&mut self, _: u64, ctx: &mut AgentContext<Self>) {
        for k in 0..self.n {
            ctx.send(
                AclMessage::new(Performative::Inform)
                    .with_receiver("receiver")
                    .with_content(format!("((done (scan area-{k})))"))
                    .with_language("fipa-sl0")
                    .with_ontology("delegation"),
            );
        }
    }
}

/// Messages per second between two rade agents, each message built when it is sent.
pub async fn rade_transport_built(n: usize) -> anyhow::Result<f64> {
    let p = Platform::start(PlatformConfig::named("built"));
    let (tx, rx) = oneshot::channel();
    p.spawn(
        "receiver",
        Counter {
            left: n,
            done: Some(tx),
        },
    )?;
    let t = Instant::now();
    p.spawn("sender", Builder { n })?;
    actix::clock::timeout(Duration::from_secs(60), rx).await??;
    let rate = n as f64 / t.elapsed().as_secs_f64();
    p.shutdown();
    Ok(rate)
}

/// Proposes a price (its index) to every cfp and informs when accepted.
struct Bidder(u32);
struct BidderCfps;
impl Agent for Bidder {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        ctx.register_responder(Protocol::ContractNet, BidderCfps);
    }
}
impl ResponderHandler<Bidder> for BidderCfps {
    fn prepare_response(
        &mut self,
        b: &mut Bidder,
        _: &AclMessage,
        _: &mut AgentContext<Bidder>,
    ) -> Reply {
        Reply::Propose(format!("((price {}))", b.0))
    }
    fn handle_accept_proposal(
        &mut self,
        _: &mut Bidder,
        _: &AclMessage,
        _: &AclMessage,
        _: &mut AgentContext<Bidder>,
    ) -> Reply {
        Reply::Inform("((done))".into())
    }
}

/// Runs Contract Net rounds one after the other among `bidders` bidders.
struct Manager {
    bidders: usize,
    left: usize,
    started: Instant,
    samples: Vec<Duration>,
    informed: usize,
    done: Option<oneshot::Sender<(Vec<Duration>, usize)>>,
}
struct Round;
impl Manager {
    fn round(&mut self, ctx: &mut AgentContext<Self>) {
        self.started = Instant::now();
        let mut cfp = AclMessage::new(Performative::Cfp).with_content("((action deliver))");
        for i in 0..self.bidders {
            cfp = cfp.with_receiver(format!("bidder{i}"));
        }
        if let Err(e) = ctx.initiate(Protocol::ContractNet, cfp, Round) {
            tracing::error!("cfp: {e}");
        }
    }
}
impl Agent for Manager {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        self.round(ctx);
    }
}
impl InitiatorHandler<Manager> for Round {
    fn decide(
        &mut self,
        _: &mut Manager,
        proposals: &[AclMessage],
        _: &mut AgentContext<Manager>,
    ) -> Vec<rade_acl::protocol::Decision> {
        use rade_acl::protocol::Decision;
        let price = |m: &AclMessage| {
            m.content
                .as_deref()
                .and_then(|c| {
                    c.trim_matches(|ch: char| !ch.is_ascii_digit())
                        .parse::<u32>()
                        .ok()
                })
                .unwrap_or(u32::MAX)
        };
        let best = proposals.iter().map(price).min();
        proposals
            .iter()
            .map(|m| {
                if Some(price(m)) == best {
                    Decision::Accept(None)
                } else {
                    Decision::Reject(None)
                }
            })
            .collect()
    }
    fn handle_inform(&mut self, m: &mut Manager, _: &AclMessage, _: &mut AgentContext<Manager>) {
        m.informed += 1;
    }
    fn handle_finished(&mut self, m: &mut Manager, ctx: &mut AgentContext<Manager>) {
        m.samples.push(m.started.elapsed());
        m.left -= 1;
        if m.left == 0 {
            if let Some(d) = m.done.take() {
                let _ = d.send((std::mem::take(&mut m.samples), m.informed));
            }
        } else {
            m.round(ctx);
        }
    }
}

/// Times of `n` sequential Contract Net rounds with `bidders` bidders; the rounds whose
/// winner informed must be all of them.
pub async fn contract_net_rounds(
    n: usize,
    bidders: usize,
    across: bool,
) -> anyhow::Result<Vec<Duration>> {
    let p = bench_platform("cnet", across);
    for i in 0..bidders {
        p.spawn_on("bidders", &format!("bidder{i}"), Bidder(i as u32 + 1))?;
    }
    let (tx, rx) = oneshot::channel();
    // Its own node: the other arbiter.
    p.spawn_on(
        "managers",
        "manager",
        Manager {
            bidders,
            left: n,
            started: Instant::now(),
            samples: Vec::with_capacity(n),
            informed: 0,
            done: Some(tx),
        },
    )?;
    let (mut s, informed) = actix::clock::timeout(Duration::from_secs(120), rx).await??;
    anyhow::ensure!(
        informed == n,
        "{informed} of {n} rounds ended with the winner's inform"
    );
    s.sort();
    p.shutdown();
    Ok(s)
}

/// Messages per second between two rade agents through the transport (`across`: on two
/// threads).
pub async fn rade_transport(n: usize, across: bool) -> anyhow::Result<f64> {
    let p = bench_platform("bench", across);
    let msgs = vec![sample_message(); n];
    let (tx, rx) = oneshot::channel();
    p.spawn_on(
        "receivers",
        "receiver",
        Counter {
            left: n,
            done: Some(tx),
        },
    )?;
    let t = Instant::now();
    p.spawn_on("senders", "sender", Blaster { msgs })?;
    rx.await?;
    let rate = n as f64 / t.elapsed().as_secs_f64();
    anyhow::ensure!(
        p.stats().lost.load(Ordering::Relaxed) == 0,
        "messages were lost"
    );
    p.shutdown();
    Ok(rate)
}

struct Server;
struct ServerRequests;
impl Agent for Server {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        ctx.register_responder(Protocol::Request, ServerRequests);
    }
    fn handle_message(&mut self, _m: AclMessage, _: &mut AgentContext<Self>) {}
}
impl ResponderHandler<Server> for ServerRequests {
    fn prepare_response(
        &mut self,
        _: &mut Server,
        _: &AclMessage,
        _: &mut AgentContext<Server>,
    ) -> Reply {
        Reply::Inform("((done ping))".into())
    }
}

struct Pinger {
    left: usize,
    started: Instant,
    samples: Vec<Duration>,
    done: Option<oneshot::Sender<Vec<Duration>>>,
}
struct PingEvents;
impl Pinger {
    fn ping(&mut self, ctx: &mut AgentContext<Self>) {
        self.started = Instant::now();
        let m = AclMessage::new(Performative::Request)
            .with_receiver("server")
            .with_content("((action ping))");
        if let Err(e) = ctx.initiate(Protocol::Request, m, PingEvents) {
            tracing::error!("ping: {e}");
        }
    }
}
impl Agent for Pinger {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        self.ping(ctx);
    }
    fn handle_message(&mut self, _m: AclMessage, _: &mut AgentContext<Self>) {}
}
impl InitiatorHandler<Pinger> for PingEvents {
    fn handle_finished(&mut self, p: &mut Pinger, ctx: &mut AgentContext<Pinger>) {
        p.samples.push(p.started.elapsed());
        p.left -= 1;
        if p.left == 0 {
            if let Some(d) = p.done.take() {
                let _ = d.send(std::mem::take(&mut p.samples));
            }
        } else {
            p.ping(ctx);
        }
    }
}

/// Round-trip times of `n` sequential FIPA Requests (`across`: on two threads).
pub async fn request_round_trips(n: usize, across: bool) -> anyhow::Result<Vec<Duration>> {
    let p = bench_platform("rtt", across);
    p.spawn_on("servers", "server", Server)?;
    let (tx, rx) = oneshot::channel();
    p.spawn_on(
        "pingers",
        "pinger",
        Pinger {
            left: n,
            started: Instant::now(),
            samples: Vec::with_capacity(n),
            done: Some(tx),
        },
    )?;
    let mut s = rx.await?;
    s.sort();
    p.shutdown();
    Ok(s)
}

/// Routes `messages` spread over `agents` receivers before any is handled; returns the
/// seconds until all arrived and how many were delivered.
pub async fn in_flight(agents: usize, messages: usize) -> anyhow::Result<(f64, u64)> {
    let p = Platform::start(PlatformConfig::named("scale"));
    let per = messages / agents;
    let mut waits = Vec::with_capacity(agents);
    for i in 0..agents {
        let (tx, rx) = oneshot::channel();
        p.spawn(
            &format!("a{i}"),
            Counter {
                left: per,
                done: Some(tx),
            },
        )?;
        waits.push(rx);
    }
    let t = Instant::now();
    for k in 0..per * agents {
        let mut m = sample_message().with_sender("driver@scale");
        m.receivers = vec![rade_acl::AgentId::new(format!("a{}@scale", k % agents))];
        p.route(m);
    }
    for w in waits {
        actix::clock::timeout(Duration::from_secs(60), w).await??;
    }
    let secs = t.elapsed().as_secs_f64();
    let delivered = p.stats().delivered.load(Ordering::Relaxed);
    anyhow::ensure!(
        p.stats().undeliverable.load(Ordering::Relaxed) == 0,
        "undeliverable messages"
    );
    p.shutdown();
    Ok((secs, delivered))
}

fn pct(s: &[Duration], q: f64) -> Duration {
    if s.is_empty() {
        return Duration::ZERO;
    }
    s[((s.len() - 1) as f64 * q).round() as usize]
}

/// Runs the whole benchmark and returns a Markdown report.
pub async fn messaging(
    messages: usize,
    round_trips: usize,
    agents: usize,
    in_flight_n: usize,
    rounds: usize,
) -> anyhow::Result<String> {
    let mut raw = Vec::new();
    let mut rade = Vec::new();
    let mut built = Vec::new();
    let mut raw_x = Vec::new();
    let mut rade_x = Vec::new();
    for _ in 0..rounds {
        raw.push(raw_actix(messages, false).await);
        rade.push(rade_transport(messages, false).await?);
        built.push(rade_transport_built(messages).await?);
        raw_x.push(raw_actix(messages, true).await);
        rade_x.push(rade_transport(messages, true).await?);
    }
    for v in [&mut raw, &mut rade, &mut built, &mut raw_x, &mut rade_x] {
        v.sort_by(f64::total_cmp);
    }
    let cnet_rounds = (round_trips / 5).max(1);
    let cnet = contract_net_rounds(cnet_rounds, 10, false).await?;
    let cnet_mean = cnet.iter().sum::<Duration>() / cnet.len().max(1) as u32;
    let cnet_x = contract_net_rounds(cnet_rounds, 10, true).await?;
    let cnet_x_mean = cnet_x.iter().sum::<Duration>() / cnet_x.len().max(1) as u32;
    let med = |v: &[f64]| v[v.len() / 2];
    let rtt = request_round_trips(round_trips, false).await?;
    let mean = rtt.iter().sum::<Duration>() / rtt.len().max(1) as u32;
    let rtt_x = request_round_trips(round_trips, true).await?;
    let mean_x = rtt_x.iter().sum::<Duration>() / rtt_x.len().max(1) as u32;
    let (secs, delivered) = in_flight(agents, in_flight_n).await?;
    let mut out = String::new();
    out.push_str("| measure | rade | raw actix | ratio |\n|---|---|---|---|\n");
    out.push_str(&format!(
        "| throughput, {messages} msgs, median of {rounds} (msg/s) | {:.0} | {:.0} | {:.2} |\n",
        med(&rade),
        med(&raw),
        med(&rade) / med(&raw)
    ));
    out.push_str(&format!(
        "| throughput, {messages} msgs built per send, median of {rounds} (msg/s) | {:.0} | {:.0} | {:.2} |\n",
        med(&built),
        med(&raw),
        med(&built) / med(&raw)
    ));
    out.push_str(&format!(
        "| throughput across two threads, {messages} msgs, median of {rounds} (msg/s) | {:.0} | {:.0} | {:.2} |\n",
        med(&rade_x),
        med(&raw_x),
        med(&rade_x) / med(&raw_x)
    ));
    out.push_str(&format!(
        "| Contract Net round across two threads (initiator on one, 10 responders on the other), {cnet_rounds} sequential | mean {:.1} µs, p50 {:.1} µs, p99 {:.1} µs | | |\n",
        cnet_x_mean.as_secs_f64() * 1e6,
        pct(&cnet_x, 0.5).as_secs_f64() * 1e6,
        pct(&cnet_x, 0.99).as_secs_f64() * 1e6
    ));
    out.push_str(&format!(
        "| FIPA Request round trip across two threads, {round_trips} sequential | mean {:.1} µs, p50 {:.1} µs, p99 {:.1} µs | | |\n",
        mean_x.as_secs_f64() * 1e6,
        pct(&rtt_x, 0.5).as_secs_f64() * 1e6,
        pct(&rtt_x, 0.99).as_secs_f64() * 1e6
    ));
    out.push_str(&format!(
        "| Contract Net round, 1 initiator and 10 responders, {cnet_rounds} sequential | mean {:.1} µs, p50 {:.1} µs, p99 {:.1} µs | | |\n",
        cnet_mean.as_secs_f64() * 1e6,
        pct(&cnet, 0.5).as_secs_f64() * 1e6,
        pct(&cnet, 0.99).as_secs_f64() * 1e6
    ));
    out.push_str(&format!(
        "| FIPA Request round trip, {round_trips} sequential | mean {:.1} µs, p50 {:.1} µs, p99 {:.1} µs | | |\n",
        mean.as_secs_f64() * 1e6,
        pct(&rtt, 0.5).as_secs_f64() * 1e6,
        pct(&rtt, 0.99).as_secs_f64() * 1e6
    ));
    out.push_str(&format!(
        "| {agents} agents, {} msgs in flight | all delivered ({delivered}) in {:.3} s | | |\n",
        (in_flight_n / agents) * agents,
        secs
    ));
    out.push_str(&format!(
        "\nraw rounds: {:?}\nrade rounds: {:?}\n",
        raw.iter().map(|x| *x as u64).collect::<Vec<_>>(),
        rade.iter().map(|x| *x as u64).collect::<Vec<_>>()
    ));
    Ok(out)
}
