//! FIPA Contract Net with ten responders: each bids a price, the manager accepts the cheapest
//! and rejects the nine others, and the winner informs. The manager finishes with the
//! winner's name, which `main` awaits. Ends by itself:
//!
//!     cargo run -p rade --example contract_net_ten

use std::time::Duration;

use rade_runtime::prelude::*;

struct Bidder {
    price: u32,
}
struct Cfps;

impl Agent for Bidder {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        ctx.register_responder(Protocol::ContractNet, Cfps);
    }
}

impl ResponderHandler<Bidder> for Cfps {
    fn prepare_response(
        &mut self,
        b: &mut Bidder,
        _: &AclMessage,
        _: &mut AgentContext<Bidder>,
    ) -> Reply {
        Reply::Propose(format!("((price {}))", b.price))
    }
    fn handle_accept_proposal(
        &mut self,
        _: &mut Bidder,
        _: &AclMessage,
        _: &AclMessage,
        ctx: &mut AgentContext<Bidder>,
    ) -> Reply {
        Reply::Inform(format!("((delivered-by {}))", ctx.aid().name))
    }
}

fn price(m: &AclMessage) -> u32 {
    let digits: String = m
        .content
        .as_deref()
        .unwrap_or("")
        .chars()
        .filter(char::is_ascii_digit)
        .collect();
    digits.parse().unwrap_or(u32::MAX)
}

struct Manager {
    winner: String,
}
struct Round;

impl Agent for Manager {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        let mut cfp = AclMessage::new(Performative::Cfp).with_content("((action (deliver box-1)))");
        for i in 0..10 {
            cfp = cfp.with_receiver(format!("bidder{i}"));
        }
        if let Err(e) = ctx.initiate(Protocol::ContractNet, cfp, Round) {
            ctx.finish(format!("could not call for proposals: {e}"));
        }
    }
}

impl InitiatorHandler<Manager> for Round {
    fn decide(
        &mut self,
        _: &mut Manager,
        proposals: &[AclMessage],
        _: &mut AgentContext<Manager>,
    ) -> Vec<Decision> {
        let best = proposals.iter().map(price).min();
        println!(
            "{} proposals, the cheapest at {}",
            proposals.len(),
            best.unwrap_or(0)
        );
        proposals
            .iter()
            .map(|p| {
                if Some(price(p)) == best {
                    Decision::Accept(None)
                } else {
                    Decision::Reject(None)
                }
            })
            .collect()
    }
    fn handle_inform(&mut self, m: &mut Manager, msg: &AclMessage, _: &mut AgentContext<Manager>) {
        m.winner = msg.sender_name().to_string();
        println!("{}", msg.content.as_deref().unwrap_or(""));
    }
    fn handle_finished(&mut self, m: &mut Manager, ctx: &mut AgentContext<Manager>) {
        ctx.finish(std::mem::take(&mut m.winner));
    }
}

#[actix::main]
async fn main() {
    let platform = Platform::start(PlatformConfig::named("demo"));
    for i in 0..10u32 {
        // Prices 30, 27, 24, ...: bidder9 (at 3) is the cheapest.
        let price = 30 - 3 * i;
        platform
            .spawn(&format!("bidder{i}"), Bidder { price })
            .expect("spawned");
    }
    let manager = platform
        .spawn_with_handle(
            "manager",
            Manager {
                winner: String::new(),
            },
        )
        .expect("spawned");
    let winner: Option<String> = manager
        .join(Duration::from_secs(5))
        .await
        .expect("finished");
    println!("winner: {}", winner.unwrap_or_default());
    platform
        .shutdown_and_wait(Duration::from_secs(1))
        .await
        .expect("every agent ended");
}
