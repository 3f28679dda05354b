//! `victim-search`: the thesis's section 6.2 mission end to end in one process. Two UAVs
//! scan two areas and one flies back to the operator (Figure 3.1's TST, the numbers of
//! `platforms/data/scenarios/victim_search_6_2.json`): every platform and the operator
//! station run as agents, the operator delegates the TST, the platforms allocate it among
//! themselves by auctions with the thesis's marginal cost (section 6.2.2's allocation:
//! N0, N1 and N3 on P1, N2 and N4 on P2), the allocation is accepted, and the mission
//! executes in virtual time. Prints who was delegated what, the plan beside the execution
//! as a text Gantt chart, and with `--json` the report of `rade execute`.

use std::process::ExitCode;
use std::sync::Arc;

use clap::Parser;

#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

const SCENARIO: &str = include_str!("../../../platforms/data/scenarios/victim_search_6_2.json");

/// Section 6.2's victim search, executed by agents.
#[derive(Debug, Parser)]
#[command(name = "victim-search", version)]
struct Args {
    #[command(flatten)]
    flags: rade::execute::MissionFlags,
}

fn main() -> ExitCode {
    // `--time-limit` counts from here.
    rade::started();
    let args = Args::parse();
    let options = match rade::execute::Options::parse(args.flags) {
        Ok(o) => o,
        Err(e) => {
            eprintln!("victim-search: {e}");
            return ExitCode::from(2);
        }
    };
    let loaded = match rade_platforms::scenario::Scenario::load(SCENARIO) {
        Ok(l) => Arc::new(l),
        Err(e) => {
            eprintln!("victim-search: the built-in scenario: {e}");
            return ExitCode::from(2);
        }
    };
    let settings = rade::execute::thesis_settings();
    match rade::execute::run(rade::execute::Mission::Scenario(loaded), settings, &options) {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!("victim-search: {e:#}");
            ExitCode::from(2)
        }
    }
}
