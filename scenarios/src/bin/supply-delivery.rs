//! `supply-delivery`: the thesis's section 6.3 mission end to end, in one process or with
//! `--distributed` one per platform (see
//! `rade::supply`): Figure 6.8's carrier pattern allocated among OP1's platforms and P3,
//! borrowed from OP2 through its interface agent; OP1 rejects the first proposal adding a
//! 30-minute deadline, the platforms allocate again under it, and the mission executes.
//! `--instance FILE` runs any carrier-benchmark instance instead.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;

#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// Section 6.3's supply delivery, executed by agents.
#[derive(Debug, Parser)]
#[command(name = "supply-delivery", version)]
struct Args {
    /// A carrier-benchmark instance to run instead of the built-in one (nothing is
    /// borrowed unless --borrow says which platform is OP2's).
    #[arg(long)]
    instance: Option<PathBuf>,
    /// The platform OP1 borrows from OP2 (the built-in instance: P3).
    #[arg(long)]
    borrow: Option<String>,
    /// The deadline OP1 adds when it rejects a proposal that ends later, in time steps
    /// (seconds): 1800 is the thesis's 30 minutes. 0: approve the first proposal.
    #[arg(long, default_value_t = 1800)]
    deadline: i64,
    #[command(flatten)]
    flags: rade::execute::MissionFlags,
}

fn main() -> ExitCode {
    // `--time-limit` counts from here.
    rade::started();
    let args = Args::parse();
    let fail = |e: String| {
        eprintln!("supply-delivery: {e}");
        ExitCode::from(2)
    };
    let options = match rade::execute::Options::parse(args.flags) {
        Ok(o) => o,
        Err(e) => return fail(e),
    };
    if !(0..=rade_constraints::limits::MAX_TIME).contains(&args.deadline) {
        return fail(format!(
            "--deadline must be from 0 to {} time steps, not {}",
            rade_constraints::limits::MAX_TIME,
            args.deadline
        ));
    }
    let (text, borrow) = match &args.instance {
        None => (
            rade::supply::INSTANCE.to_string(),
            args.borrow.or_else(|| Some("P3".into())),
        ),
        Some(f) => match std::fs::read_to_string(f) {
            Ok(t) => (t, args.borrow),
            Err(e) => return fail(format!("{}: {e}", f.display())),
        },
    };
    let inst = match rade_platforms::carrier::Instance::from_json(&text) {
        Ok(i) => i,
        Err(e) => {
            let file = args
                .instance
                .as_ref()
                .map_or("the built-in instance".to_string(), |f| {
                    f.display().to_string()
                });
            return fail(format!("{file}: {e}"));
        }
    };
    let deadline = (args.deadline > 0).then_some(args.deadline);
    match rade::supply::run(inst, borrow, deadline, &options) {
        Ok(code) => ExitCode::from(code),
        Err(e) => fail(format!("{e:#}")),
    }
}
