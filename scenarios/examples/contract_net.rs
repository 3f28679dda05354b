//! A Contract Net among one initiator and five responders (one refuses, one never answers,
//! one replies not-understood), with the message trace written to a file.
//!
//!     cargo run --release -p rade --example contract_net -- cnet.acl
//!     cargo run --release -p rade --bin rade -- trace check cnet.acl

use std::time::Duration;

#[actix::main]
async fn main() -> anyhow::Result<()> {
    let path = std::env::args().nth(1).unwrap_or_else(|| "cnet.acl".into());
    let (outcome, platform) = rade::cnet::run(Duration::from_millis(300)).await?;
    println!("proposals: {:?}", outcome.proposals);
    println!(
        "refused: {:?}; not understood: {:?}; timed out: {:?}",
        outcome.refused, outcome.not_understood, outcome.timed_out
    );
    println!("winner: {:?}; result: {:?}", outcome.winner, outcome.result);
    std::fs::write(&path, platform.trace_fipa())?;
    std::fs::write(format!("{path}.json"), platform.trace_json())?;
    println!(
        "trace: {} messages written to {path} (and {path}.json)",
        platform.trace().len()
    );
    Ok(())
}
