//! The Contract Net demonstration: one initiator calls for proposals from five responders,
//! of which one refuses, one never answers and one replies not-understood; the cheapest of
//! the two proposers wins and reports the result. Used by `examples/contract_net.rs` and by
//! the conformance tests.

use std::time::Duration;

use rade_acl::protocol::{Decision, Performatives, Timeouts};
use rade_acl::{AclDateTime, AclMessage, Performative, Protocol, Timestamp};
use rade_runtime::{
    Agent, AgentContext, InitiatorHandler, Platform, PlatformConfig, Reply, ResponderHandler,
};
use tokio::sync::oneshot;

/// How a scripted responder behaves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Behaviour {
    /// Proposes this price and informs when accepted.
    Propose(u32),
    Refuse,
    NotUnderstood,
    Silent,
}

/// A scripted Contract Net responder.
#[derive(Debug)]
pub struct Bidder(pub Behaviour);

struct BidderCn;

impl Agent for Bidder {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        if self.0 != Behaviour::Silent {
            ctx.register_responder(Protocol::ContractNet, BidderCn);
        }
    }
    fn handle_message(&mut self, _msg: AclMessage, _ctx: &mut AgentContext<Self>) {}
}

impl ResponderHandler<Bidder> for BidderCn {
    fn prepare_response(
        &mut self,
        b: &mut Bidder,
        _cfp: &AclMessage,
        _ctx: &mut AgentContext<Bidder>,
    ) -> Reply {
        match b.0 {
            Behaviour::Propose(p) => Reply::Propose(format!("((price {p}))")),
            Behaviour::Refuse => Reply::Refuse("((busy))".into()),
            Behaviour::NotUnderstood => Reply::NotUnderstood("((unknown-ontology))".into()),
            Behaviour::Silent => Reply::Later,
        }
    }
    fn handle_accept_proposal(
        &mut self,
        _b: &mut Bidder,
        _cfp: &AclMessage,
        _a: &AclMessage,
        _ctx: &mut AgentContext<Bidder>,
    ) -> Reply {
        Reply::Inform("((done (deliver box)))".into())
    }
}

/// What the initiator saw.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Outcome {
    pub proposals: Vec<(String, u32)>,
    pub refused: Vec<String>,
    pub not_understood: Vec<String>,
    pub timed_out: Vec<String>,
    pub winner: Option<String>,
    pub result: Option<String>,
}

/// Calls for proposals and reports the outcome when the conversation ends.
pub struct Caller {
    responders: Vec<String>,
    deadline: Duration,
    done: Option<oneshot::Sender<Outcome>>,
}

impl std::fmt::Debug for Caller {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Caller")
            .field("responders", &self.responders)
            .finish()
    }
}

struct CallerCn(Outcome);

fn price(m: &AclMessage) -> Option<u32> {
    let c = m.content.as_deref()?;
    c.trim_matches(|ch| ch == '(' || ch == ')')
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()
}

impl Agent for Caller {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        let mut cfp = AclMessage::new(Performative::Cfp)
            .with_content("((action (deliver box)))")
            .with_language("fipa-sl0")
            .with_ontology("delivery")
            .with_reply_by(AclDateTime::from_timestamp(
                Timestamp::now().after(self.deadline),
            ));
        for r in &self.responders {
            cfp = cfp.with_receiver(r.as_str());
        }
        if let Err(e) = ctx.initiate(Protocol::ContractNet, cfp, CallerCn(Outcome::default())) {
            tracing::error!("cfp: {e}");
        }
    }
    fn handle_message(&mut self, _msg: AclMessage, _ctx: &mut AgentContext<Self>) {}
}

impl InitiatorHandler<Caller> for CallerCn {
    fn handle_propose(&mut self, _: &mut Caller, m: &AclMessage, _: &mut AgentContext<Caller>) {
        self.0
            .proposals
            .push((m.sender_name().into(), price(m).unwrap_or(u32::MAX)));
    }
    fn handle_refuse(&mut self, _: &mut Caller, m: &AclMessage, _: &mut AgentContext<Caller>) {
        self.0.refused.push(m.sender_name().into());
    }
    fn handle_not_understood(
        &mut self,
        _: &mut Caller,
        m: &AclMessage,
        _: &mut AgentContext<Caller>,
    ) {
        self.0.not_understood.push(m.sender_name().into());
    }
    fn handle_timeout(
        &mut self,
        _: &mut Caller,
        r: &str,
        _: &Performatives,
        _: &mut AgentContext<Caller>,
    ) {
        self.0.timed_out.push(r.into());
    }
    fn decide(
        &mut self,
        _: &mut Caller,
        proposals: &[AclMessage],
        _: &mut AgentContext<Caller>,
    ) -> Vec<Decision> {
        let best = proposals
            .iter()
            .min_by_key(|m| price(m).unwrap_or(u32::MAX))
            .map(|m| m.sender_name().to_string());
        self.0.winner = best.clone();
        proposals
            .iter()
            .map(|m| {
                if Some(m.sender_name()) == best.as_deref() {
                    Decision::Accept(Some("((action (deliver box)))".into()))
                } else {
                    Decision::Reject(Some("((cheaper-offer))".into()))
                }
            })
            .collect()
    }
    fn handle_inform(&mut self, _: &mut Caller, m: &AclMessage, _: &mut AgentContext<Caller>) {
        self.0.result = m.content.clone();
    }
    fn handle_finished(&mut self, c: &mut Caller, ctx: &mut AgentContext<Caller>) {
        if let Some(tx) = c.done.take() {
            let _ = tx.send(std::mem::take(&mut self.0));
        }
        ctx.stop();
    }
}

/// Runs the demonstration on a fresh sniffing platform; returns the outcome and the
/// platform (whose trace holds every message).
pub async fn run(deadline: Duration) -> anyhow::Result<(Outcome, Platform)> {
    let t = Timeouts {
        response: deadline,
        result: Duration::from_secs(5),
        ..Default::default()
    };
    let platform = Platform::start(PlatformConfig::named("demo").sniffing().with_timeouts(t));
    let bidders = [
        ("uav1", Behaviour::Propose(12)),
        ("uav2", Behaviour::Propose(7)),
        ("uav3", Behaviour::Refuse),
        ("uav4", Behaviour::Silent),
        ("uav5", Behaviour::NotUnderstood),
    ];
    for (name, b) in bidders {
        platform.spawn(name, Bidder(b))?;
    }
    let (tx, rx) = oneshot::channel();
    platform.spawn(
        "operator",
        Caller {
            responders: bidders.iter().map(|(n, _)| n.to_string()).collect(),
            deadline,
            done: Some(tx),
        },
    )?;
    let outcome = actix::clock::timeout(deadline + Duration::from_secs(10), rx)
        .await
        .map_err(|_| anyhow::anyhow!("the contract net did not finish in time"))??;
    Ok((outcome, platform))
}
