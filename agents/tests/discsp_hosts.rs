//! A check run by the platforms' DisCSP hosts, as a delegator runs it: each host starts
//! its platform's node on that platform's node of the agent platform, holding only its
//! part of the problem; node 0 reports to whoever asked. Passes when the verdict equals
//! the simulator's, each node agent lives with its platform, a lost platform ends the
//! check at once with an error (not at the deadline), and hostile requests are refused
//! with the reason.

use std::time::Duration;

use rade_acl::{AclMessage, AgentId, Performative};
use rade_agents::discsp::DisCspHost;
use rade_constraints::discsp::{simulate, Bounds, Problem, Verdict};
use rade_constraints::model::{Cmp, Constraint, Linear, Var};
use rade_ontology::discsp::{read_report, start_content, ReportMessage, StartNode, ONTOLOGY};
use rade_ontology::names;
use rade_runtime::{Agent, AgentContext, Platform, PlatformConfig};
use tokio::sync::mpsc;

const PLATFORMS: [&str; 4] = ["P0", "P1", "P2", "P3"];

/// A chain of eight time points over four platforms, the last before `deadline`; P1's own
/// constraint (a private one: only P1's node holds it) delays its second point.
fn chain(deadline: i64) -> Problem {
    let mut p = Problem::default();
    let v: Vec<Var> = (0..8)
        .map(|i| p.var(format!("t{i}"), i % 4, 0, 80))
        .collect();
    for i in 0..7 {
        p.constrain(Constraint::difference(v[i], v[i + 1], -(3 + i as i64)));
    }
    p.constrain(Constraint::difference(v[1], v[5], -30));
    p.constrain(Constraint::cmp(
        Linear::var(v[7]),
        Cmp::Le,
        Linear::constant(deadline),
    ));
    p
}

/// Hands every message it gets to the test.
struct Collector(mpsc::UnboundedSender<AclMessage>);

impl Agent for Collector {
    fn handle_message(&mut self, msg: AclMessage, _ctx: &mut AgentContext<Self>) {
        let _ = self.0.send(msg);
    }
}

fn start(p: &Platform) -> (AgentId, mpsc::UnboundedReceiver<AclMessage>) {
    for name in PLATFORMS {
        p.spawn_on(name, &names::discsp_host(name), DisCspHost::new(name))
            .expect("host");
    }
    let (tx, rx) = mpsc::unbounded_channel();
    let me = p.spawn("collector", Collector(tx)).expect("collector");
    (me, rx)
}

fn requests(p: &Platform, problem: &Problem, k: u64, report_to: &AgentId) -> Vec<AclMessage> {
    let n = problem.nodes();
    let peers: Vec<String> = (0..n)
        .map(|i| p.full_name(&names::discsp(PLATFORMS[i], k)))
        .collect();
    (0..n)
        .map(|node| {
            let s = StartNode {
                conversation: format!("check-{k}"),
                node,
                peers: peers.clone(),
                platforms: PLATFORMS[..n].iter().map(|s| s.to_string()).collect(),
                awcs: false,
                deadline_ms: 30_000,
                report_to: report_to.name.clone(),
                part: problem.part(node),
            };
            ask(p, &names::discsp_host(PLATFORMS[node]), start_content(&s))
        })
        .collect()
}

fn ask(p: &Platform, to: &str, content: String) -> AclMessage {
    AclMessage::new(Performative::Request)
        .with_receiver(AgentId::new(p.full_name(to)))
        .with_ontology(ONTOLOGY)
        .with_language("json")
        .with_content(content)
}

async fn report(rx: &mut mpsc::UnboundedReceiver<AclMessage>, within: Duration) -> ReportMessage {
    let m = tokio::time::timeout(within, rx.recv())
        .await
        .expect("a report in time")
        .expect("a report");
    assert_eq!(m.ontology.as_deref(), Some(ONTOLOGY));
    read_report(m.content.as_deref().unwrap_or("")).expect("readable")
}

#[actix::test]
async fn hosts_run_a_check_with_each_node_on_its_platform() {
    let p = Platform::start(PlatformConfig::named("h"));
    let (me, mut rx) = start(&p);
    let problem = chain(80);
    let want = simulate::<Bounds>(&problem, 1, 1_000_000)
        .expect("simulated")
        .verdict;
    let Verdict::Consistent(earliest) = want else {
        panic!("consistent")
    };
    // Node 0 last: it starts the check as it starts.
    let mut asks = requests(&p, &problem, 7, &me);
    let first = asks.remove(0);
    for m in asks {
        let answer = p.request(m, Duration::from_secs(5)).await.expect("answer");
        assert_eq!(answer.performative, Performative::Inform, "{answer:?}");
    }
    for (i, name) in PLATFORMS.iter().enumerate().skip(1) {
        let node = p.node_of(&names::discsp(name, 7));
        assert_eq!(
            node.as_deref(),
            Some(*name),
            "node {i} runs on its platform"
        );
    }
    let answer = p
        .request(first, Duration::from_secs(5))
        .await
        .expect("answer");
    assert_eq!(answer.performative, Performative::Inform, "{answer:?}");
    let r = report(&mut rx, Duration::from_secs(10)).await;
    assert_eq!(r.error, None);
    assert_eq!(r.consistent, Some(earliest.clone()));
    assert_eq!(earliest[5], 3 + 30, "P1's own constraint pushed t5");
    // Too tight a deadline: the nodes say so.
    let mut asks = requests(&p, &chain(40), 8, &me);
    let first = asks.remove(0);
    for m in asks {
        p.request(m, Duration::from_secs(5)).await.expect("answer");
    }
    p.request(first, Duration::from_secs(5))
        .await
        .expect("answer");
    let r = report(&mut rx, Duration::from_secs(10)).await;
    assert_eq!((r.error, r.consistent), (None, None));
}

#[actix::test]
async fn a_platform_lost_during_a_check_ends_it_at_once() {
    let lease = Duration::from_millis(200);
    let p = Platform::start(PlatformConfig::named("l").with_lease(lease));
    let (me, mut rx) = start(&p);
    let mut asks = requests(&p, &chain(80), 3, &me);
    let first = asks.remove(0);
    for m in asks {
        p.request(m, Duration::from_secs(5)).await.expect("answer");
    }
    // P2 goes silent once its node runs; its lease runs out before node 0 starts.
    p.liveness().silence("P2");
    tokio::time::sleep(lease * 4).await;
    let started = std::time::Instant::now();
    p.request(first, Duration::from_secs(5))
        .await
        .expect("answer");
    // The check's deadline is 30 s: the error comes long before it.
    let r = report(&mut rx, Duration::from_secs(5)).await;
    let why = r.error.expect("no verdict");
    assert!(why.contains("P2") || why.contains("unreachable"), "{why}");
    assert!(started.elapsed() < Duration::from_secs(5));
}

#[actix::test]
async fn hostile_requests_to_a_host_are_refused_with_the_reason() {
    let p = Platform::start(PlatformConfig::named("x"));
    let (me, _rx) = start(&p);
    let host = names::discsp_host("P0");
    let failure = |m: AclMessage| {
        assert_ne!(m.performative, Performative::Inform, "{m:?}");
        m.content.unwrap_or_default()
    };
    // Not JSON.
    let why = failure(
        p.request(ask(&p, &host, "(start)".into()), Duration::from_secs(5))
            .await
            .expect("answer"),
    );
    assert!(why.contains("unreadable"), "{why}");
    // A node agent named as another platform's.
    let mut asks = requests(&p, &chain(80), 4, &me);
    let mut s: StartNode =
        serde_json::from_str(asks[0].content.as_deref().unwrap_or("")).expect("ours");
    s.peers[0] = p.full_name(&names::discsp("P1", 4));
    let why = failure(
        p.request(ask(&p, &host, start_content(&s)), Duration::from_secs(5))
            .await
            .expect("answer"),
    );
    assert!(why.contains("not platform P0's"), "{why}");
    // A constraint naming a variable the problem does not have.
    s.peers[0] = p.full_name(&names::discsp("P0", 4));
    s.part.constrain(Constraint::difference(Var(0), Var(99), 0));
    let why = failure(
        p.request(ask(&p, &host, start_content(&s)), Duration::from_secs(5))
            .await
            .expect("answer"),
    );
    assert!(why.contains("variable 99"), "{why}");
    // Another ontology.
    let m = asks.remove(1).with_ontology("rade-delegation");
    let answer = p.request(m, Duration::from_secs(5)).await.expect("answer");
    assert_eq!(answer.performative, Performative::NotUnderstood);
    // The host still serves a good request afterwards.
    let good = asks.remove(0);
    let answer = p
        .request(good, Duration::from_secs(5))
        .await
        .expect("answer");
    assert_eq!(answer.performative, Performative::Inform, "{answer:?}");
}
