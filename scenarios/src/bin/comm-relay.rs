//! `comm-relay`: the thesis's section 6.4 mission end to end in one process. The TST is a
//! sequence with one goal node, `goal relay-chain(Station, SurveyArea, 20)`; the
//! relay-chain planner (`rade_platforms::relay`) expands it on the map of
//! `platforms/data/scenarios/comm_relay_goal_6_4.json` (a building between the station
//! and the area; communication range 1100) into relay points in range and line of sight
//! of each other, and a sub-TST that flies a relay to each point and holds it while the
//! observer surveys the area and sends its data. The platforms allocate it by auctions
//! and the mission executes. Each relay (its sequence, flight and hold) is a compound
//! task: the platform it is allocated to is in charge of that subtree. The platform
//! relaying nearest bids lowest for the next relay (its flight from its point is the
//! shortest), but its flight would overlap its hold: it refuses the subtree and the next
//! candidate takes it, as in Figure 6.22. Prints the chain, the subtrees offered and their
//! answers, who was delegated what, the plan beside the execution; `--json` the report of
//! `rade execute` (with `"subtree_offers"`).

use std::process::ExitCode;
use std::sync::Arc;

use clap::Parser;

#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

const SCENARIO: &str = include_str!("../../../platforms/data/scenarios/comm_relay_goal_6_4.json");

/// Section 6.4's communication relay, planned and executed by agents.
#[derive(Debug, Parser)]
#[command(name = "comm-relay", version)]
struct Args {
    /// How far two platforms communicate (the built-in scenario: 1100).
    #[arg(long)]
    range: Option<f64>,
    /// At most how many platforms the chain and the surveyor may use.
    #[arg(long)]
    max_platforms: Option<usize>,
    #[command(flatten)]
    flags: rade::execute::MissionFlags,
}

fn main() -> ExitCode {
    // `--time-limit` counts from here.
    rade::started();
    let args = Args::parse();
    let fail = |e: String| {
        eprintln!("comm-relay: {e}");
        ExitCode::from(2)
    };
    let options = match rade::execute::Options::parse(args.flags) {
        Ok(o) => o,
        Err(e) => return fail(e),
    };
    let mut scenario: serde_json::Value = match serde_json::from_str(SCENARIO) {
        Ok(s) => s,
        Err(e) => return fail(format!("the built-in scenario: {e}")),
    };
    if let Some(r) = args.range {
        scenario["communication_range"] = serde_json::json!(r);
    }
    if let Some(m) = args.max_platforms {
        scenario["max_platforms"] = serde_json::json!(m);
    }
    let loaded = match rade_platforms::scenario::Scenario::load_planned(&scenario.to_string()) {
        Ok(l) => Arc::new(l),
        Err(e) => return fail(e.to_string()),
    };
    if !options.json {
        let places = &loaded.scenario.places;
        let mut chain: Vec<String> = vec!["Station".into()];
        let mut points: Vec<(&String, &rade_platforms::scenario::Place)> = places
            .iter()
            .filter(|(k, _)| k.contains("_point"))
            .collect();
        points.sort_by_key(|(k, _)| {
            k.rsplit("_point")
                .next()
                .and_then(|n| n.parse::<u32>().ok())
                .unwrap_or(0)
        });
        for (k, p) in points {
            chain.push(format!("{k} ({}, {})", p.at[0], p.at[1]));
        }
        chain.push("SurveyArea".into());
        println!("relay chain: {}", chain.join(" -> "));
    }
    let settings = rade::execute::thesis_settings();
    match rade::execute::run(rade::execute::Mission::Scenario(loaded), settings, &options) {
        Ok(code) => ExitCode::from(code),
        Err(e) => fail(format!("{e:#}")),
    }
}
