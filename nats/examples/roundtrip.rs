//! The NATS transport's cost, side by side in one run: a FIPA Request round trip (request
//! answered by inform) and a Contract Net round with 10 responders, in one process and
//! between two processes' platforms over a local `nats-server`, beside a raw `async-nats`
//! request/reply of the same payloads.
//!
//! `cargo run --release -p rade-nats --example roundtrip [N]` (N round trips, 2000 by
//! default). Needs `nats-server` on the PATH.

use std::time::{Duration, Instant};

use futures_util::StreamExt;
use rade_acl::{AclMessage, Performative as P, Protocol};
use rade_nats::server::{NatsServer, User};
use rade_nats::{NatsLink, NatsOptions, MAIN};
use rade_runtime::prelude::Decision;
use rade_runtime::{
    Agent, AgentContext, InitiatorHandler, Platform, PlatformConfig, Reply, ResponderHandler,
};
use tokio::sync::oneshot;

struct Echo;
struct EchoRequests;
impl Agent for Echo {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        ctx.register_responder(Protocol::Request, EchoRequests);
        ctx.register_responder(Protocol::ContractNet, EchoRequests);
    }
}
impl ResponderHandler<Echo> for EchoRequests {
    fn prepare_response(
        &mut self,
        _: &mut Echo,
        m: &AclMessage,
        _: &mut AgentContext<Echo>,
    ) -> Reply {
        if m.performative == P::Cfp {
            Reply::Propose("(price 1)".into())
        } else {
            Reply::Inform("(done)".into())
        }
    }
    fn prepare_result(
        &mut self,
        _: &mut Echo,
        _: &AclMessage,
        _: &mut AgentContext<Echo>,
    ) -> Reply {
        Reply::Inform("(done)".into())
    }
}

/// Runs `n` rounds one after the other (a request, or a cfp to `to`), then reports the time.
struct Pinger {
    to: Vec<String>,
    cfp: bool,
    left: usize,
    started: Option<Instant>,
    done: Option<oneshot::Sender<Duration>>,
}
struct Round;
impl Pinger {
    fn go(&mut self, ctx: &mut AgentContext<Self>) {
        if self.left == 0 {
            if let (Some(d), Some(t)) = (self.done.take(), self.started) {
                let _ = d.send(t.elapsed());
            }
            ctx.stop();
            return;
        }
        self.left -= 1;
        let mut m =
            AclMessage::new(if self.cfp { P::Cfp } else { P::Request }).with_content("(act)");
        for t in &self.to {
            m = m.with_receiver(t.as_str());
        }
        let p = if self.cfp {
            Protocol::ContractNet
        } else {
            Protocol::Request
        };
        if let Err(e) = ctx.initiate(p, m, Round) {
            eprintln!("initiate: {e}");
        }
    }
}
impl Agent for Pinger {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        self.started = Some(Instant::now());
        self.go(ctx);
    }
}
impl InitiatorHandler<Pinger> for Round {
    fn decide(
        &mut self,
        _: &mut Pinger,
        proposals: &[AclMessage],
        _: &mut AgentContext<Pinger>,
    ) -> Vec<Decision> {
        proposals.iter().map(|_| Decision::Reject(None)).collect()
    }
    fn handle_finished(&mut self, a: &mut Pinger, ctx: &mut AgentContext<Pinger>) {
        a.go(ctx);
    }
}

async fn run(p: &Platform, name: &str, to: Vec<String>, cfp: bool, n: usize) -> Duration {
    let (tx, rx) = oneshot::channel();
    let pinger = Pinger {
        to,
        cfp,
        left: n,
        started: None,
        done: Some(tx),
    };
    p.spawn_on("operator", name, pinger).expect("pinger");
    actix::clock::timeout(Duration::from_secs(600), rx)
        .await
        .expect("in time")
        .expect("reported")
}

fn per(d: Duration, n: usize) -> f64 {
    d.as_secs_f64() * 1e6 / n as f64
}

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(2000);
    let rounds = (n / 10).max(10);
    let users = vec![User::new(MAIN), User::new("P0")];
    let server = NatsServer::start("rade", &users).expect("nats-server");
    let request = AclMessage::new(P::Request)
        .with_sender("operator-ping@rade")
        .with_receiver("P0-echo@rade")
        .with_protocol("fipa-request")
        .with_conversation_id("C1-operator-ping-0123456789ab")
        .with_content("(act)")
        .to_fipa_string();
    let inform = AclMessage::new(P::Inform)
        .with_sender("P0-echo@rade")
        .with_receiver("operator-ping@rade")
        .with_protocol("fipa-request")
        .with_conversation_id("C1-operator-ping-0123456789ab")
        .with_content("(done)")
        .to_fipa_string();
    // Raw async-nats request/reply of the same payloads.
    let raw = {
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .enable_all()
            .build()
            .expect("rt");
        let url = server.url();
        let (u0, u1) = (users[0].clone(), users[1].clone());
        rt.block_on(async move {
            let a = async_nats::ConnectOptions::with_user_and_password(u0.process, u0.password)
                .connect(url.clone())
                .await
                .expect("a");
            let b = async_nats::ConnectOptions::with_user_and_password(u1.process, u1.password)
                .connect(url)
                .await
                .expect("b");
            let mut sub = b.subscribe("rade.rade.P0.raw.*").await.expect("sub");
            let b2 = b.clone();
            let answer = bytes::Bytes::from(inform);
            tokio::spawn(async move {
                while let Some(m) = sub.next().await {
                    if let Some(r) = m.reply {
                        let _ = b2.publish(r, answer.clone()).await;
                    }
                }
            });
            b.flush().await.expect("flush");
            let payload = bytes::Bytes::from(request);
            let t = Instant::now();
            for _ in 0..n {
                a.request("rade.rade.P0.raw.main", payload.clone())
                    .await
                    .expect("reply");
            }
            t.elapsed()
        })
    };
    let sys = actix::System::new();
    let (local_req, local_cnet, nats_req, nats_cnet) = sys.block_on(async move {
        let one = Platform::start(PlatformConfig::named("rade"));
        one.spawn_on("P0", "P0-echo", Echo).expect("echo");
        let bidders: Vec<String> = (0..10).map(|i| format!("P0-bidder{i}")).collect();
        for b in &bidders {
            one.spawn_on("P0", b, Echo).expect("bidder");
        }
        let local_req = run(&one, "operator-ping", vec!["P0-echo".into()], false, n).await;
        let local_cnet = run(&one, "operator-cnet", bidders.clone(), true, rounds).await;
        let main = Platform::start(PlatformConfig::named("rade"));
        let p0 = Platform::start(PlatformConfig::named("rade"));
        let join = |p: &Platform, u: &User| {
            NatsLink::join(
                p,
                NatsOptions::new(&server.url(), &u.process)
                    .with_credentials(&u.process, &u.password),
            )
            .expect("joins")
        };
        let ml = join(&main, &users[0]);
        let pl = join(&p0, &users[1]);
        ml.wait_for_peers(&["P0"], Duration::from_secs(5))
            .expect("peers");
        pl.wait_for_peers(&[MAIN], Duration::from_secs(5))
            .expect("peers");
        p0.spawn_on("P0", "P0-echo", Echo).expect("echo");
        for b in &bidders {
            p0.spawn_on("P0", b, Echo).expect("bidder");
        }
        let nats_req = run(&main, "operator-ping", vec!["P0-echo".into()], false, n).await;
        let nats_cnet = run(&main, "operator-cnet", bidders, true, rounds).await;
        drop((ml, pl));
        (local_req, local_cnet, nats_req, nats_cnet)
    });
    println!("| measure (2 cores, one run) | per round trip | ratio |");
    println!("| --- | ---: | ---: |");
    println!(
        "| raw async-nats request/reply, same payloads | {:.1} µs | 1.00 |",
        per(raw, n)
    );
    println!("| rade FIPA Request over NATS (request, inform, each acknowledged) | {:.1} µs | {:.2} vs raw |", per(nats_req, n), nats_req.as_secs_f64() / raw.as_secs_f64());
    println!(
        "| rade FIPA Request in one process | {:.1} µs | {:.3} vs NATS |",
        per(local_req, n),
        local_req.as_secs_f64() / nats_req.as_secs_f64()
    );
    println!(
        "| rade Contract Net round, 10 responders, over NATS | {:.0} µs | |",
        per(nats_cnet, rounds)
    );
    println!(
        "| rade Contract Net round, 10 responders, in one process | {:.0} µs | {:.3} vs NATS |",
        per(local_cnet, rounds),
        local_cnet.as_secs_f64() / nats_cnet.as_secs_f64()
    );
}
