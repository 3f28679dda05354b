//! The `rade` command's arguments: the subcommands and their flags, as clap derives them
//! (`main.rs` runs them).

use std::path::PathBuf;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "rade",
    version,
    about = "rade: a FIPA agent platform and delegation framework"
)]
pub(crate) struct Cli {
    /// Stop the run (exit 3, saying so) when its resident memory passes this many MB
    /// (default: three quarters of the machine's memory; 0: no limit).
    #[arg(long, global = true)]
    pub(crate) memory_limit: Option<u64>,
    #[command(subcommand)]
    pub(crate) command: Command,
}

#[derive(Subcommand)]
pub(crate) enum Command {
    /// FIPA ACL messages in string form.
    Acl {
        #[command(subcommand)]
        command: AclCommand,
    },
    /// Message traces.
    Trace {
        #[command(subcommand)]
        command: TraceCommand,
    },
    /// Mission reports.
    Report {
        #[command(subcommand)]
        command: ReportCommand,
    },
    /// Task Specification Trees.
    Tst {
        #[command(subcommand)]
        command: TstCommand,
    },
    /// Run a mission end to end by agents: allocate, delegate, execute in virtual time
    /// (each platform's actions by its simulated legacy system), and report planned beside
    /// actual.
    Execute {
        /// A rade-scenario/1 file.
        scenario: Option<PathBuf>,
        /// A carrier-benchmark/1 instance file.
        #[arg(long, conflicts_with = "scenario")]
        instance: Option<PathBuf>,
        /// The user constraint root.TE <= N (overrides the file's bound).
        #[arg(long)]
        bound: Option<i64>,
        /// The auction strategy (see `rade allocate --help`; the portfolio is not offered:
        /// one allocation is delegated and executed).
        #[arg(long, default_value = "lookahead", value_parser = ["lookahead", "makespan", "earliest-finish", "marginal-cost"])]
        strategy: String,
        /// Stop the allocation's search after this many seconds.
        #[arg(long, default_value_t = 60.0)]
        time_limit: f64,
        #[command(flatten)]
        flags: rade::execute::MissionFlags,
    },
    /// Run AllocateTST on a scenario file, or on a carrier benchmark instance.
    Allocate {
        /// A rade-scenario/1 file (see `platforms/src/scenario.rs`).
        scenario: Option<PathBuf>,
        /// A carrier-benchmark/1 instance file.
        #[arg(long, conflicts_with = "scenario")]
        instance: Option<PathBuf>,
        /// The user constraint root.TE <= N (overrides the instance's bound).
        #[arg(long)]
        bound: Option<i64>,
        /// chronological, backjumping (conflict-directed), or search-up-down (the thesis's
        /// backjumping, section 4.5.1).
        #[arg(long, default_value = "backjumping", value_parser = ["chronological", "backjumping", "search-up-down"])]
        backtracking: String,
        /// The auction strategy: portfolio (every strategy, the best allocation kept),
        /// lookahead (team-aware with rollout), makespan (team-aware), earliest-finish,
        /// marginal-cost (the thesis's).
        #[arg(long, default_value = "portfolio", conflicts_with = "profile")]
        strategy: String,
        /// Leaves the lookahead strategy rolls out per bid.
        #[arg(long, default_value_t = rade_allocate::LOOKAHEAD)]
        lookahead: usize,
        /// With a bound, the order candidates are tried in: chains (the candidate heading
        /// the node's chain in the chain bound's least-work assignment first, then bid
        /// order) or bids (strictly bid order, as the thesis does).
        #[arg(long, default_value = "chains", value_parser = ["chains", "bids"], conflicts_with = "profile")]
        order: String,
        /// Print the allocation report as JSON instead of a Gantt chart.
        #[arg(long)]
        json: bool,
        /// Find the tightest allocation and prove that none is tighter.
        #[arg(long)]
        tightest: bool,
        /// Stop searching after this many seconds (the report then says so).
        #[arg(long, default_value_t = 60.0)]
        time_limit: f64,
        /// Run the search alone in this thread instead of by agents (no DF, auctions,
        /// delegation or DisCSP messages; the same allocations, faster, where every
        /// platform publishes its whole specification; refused where one keeps private
        /// bookings, which only its DisCSP node checks).
        #[arg(long)]
        central: bool,
        /// Without --bound or --tightest: after the portfolio, search neighbourhoods of the
        /// best allocation (every leaf but a sliding window keeps its platform) for at most
        /// this many seconds and keep the best allocation found (0: the portfolio's).
        #[arg(long, default_value_t = 1.0)]
        improve: f64,
        /// By agents: when the platforms' DisCSP nodes check the constraint network: off,
        /// final (each allocation before it is delegated), or each-step (after every
        /// allocation step, as the thesis does; slow on large TSTs).
        #[arg(long, default_value = "final", value_parser = ["off", "final", "each-step"], conflicts_with = "profile")]
        discsp: String,
        /// By agents: the DisCSP algorithm, bounds (distributed bounds propagation) or awcs
        /// (asynchronous weak-commitment search, the thesis's; small networks only).
        #[arg(long, default_value = "bounds", value_parser = ["bounds", "awcs"], conflicts_with = "profile")]
        discsp_strategy: String,
        /// By agents: in-charge (the search distributed as the thesis's section 4.5 has it:
        /// the platform allocated a composite node allocates its subtree, activated again
        /// when a later failure depends on it) or delegator (the operator's delegation agent
        /// searches the whole TST, with auctions by ACL).
        #[arg(long, default_value = "in-charge", value_parser = ["in-charge", "delegator"])]
        search: String,
        /// Print every step of one search (auctions, allocations, rejections, undos,
        /// backtracking) before the result; runs one strategy in this thread.
        #[arg(long, conflicts_with_all = ["tightest", "json"])]
        explain: bool,
        #[command(flatten)]
        spread: rade::distributed::SpreadFlags,
        #[command(flatten)]
        profile: rade::profile::ProfileFlags,
    },
    /// One platform's agents in a process of their own, joined to the others over NATS
    /// (what `--distributed` starts for each platform).
    Node {
        /// The platform's id.
        #[arg(long)]
        platform: String,
        /// The NATS server, nats://host:port (credentials in RADE_NATS_USER and
        /// RADE_NATS_PASSWORD).
        #[arg(long)]
        nats: String,
        /// The carrier-benchmark/1 instance file the platform is read from (only its entry
        /// and the map are kept).
        #[arg(
            long,
            required_unless_present = "scenario",
            conflicts_with = "scenario"
        )]
        instance: Option<PathBuf>,
        /// Or a rade-scenario/1 file.
        #[arg(long)]
        scenario: Option<PathBuf>,
        /// A fault, repeatable, as `rade execute --fault`.
        #[arg(long)]
        fault: Vec<String>,
        /// The protocol result deadline, in ms.
        #[arg(long, default_value_t = 90_000)]
        result_ms: u64,
        /// The lease, in ms.
        #[arg(long, default_value_t = 1000)]
        lease_ms: u64,
        /// What the platform publishes in the DF: specification or capabilities.
        #[arg(long, default_value = "specification", value_parser = ["specification", "capabilities"])]
        publish: String,
        /// The operator station that owns this platform and may lend it: at first the
        /// platform takes requests from that station's agents only, until it says whom
        /// else to admit (supply-delivery's borrowed platform).
        #[arg(long)]
        owned_by: Option<String>,
    },
    /// The carrier benchmark's instances.
    Carrier {
        #[command(subcommand)]
        command: CarrierCommand,
    },
    /// The baselines of the thesis's chapter 7: a centralized constraint model solved by
    /// pumpkin-solver (section 7.5) and the one-variable-per-agent DisCSP solved by AWCS
    /// (section 7.6).
    Baseline {
        #[command(subcommand)]
        command: BaselineCommand,
    },
    /// The chapter 7 study: unbounded scalability, bounded sweeps, auction strategies and
    /// both baselines, written as CSV, JSON, plots and a Markdown summary under --out.
    Study(rade::study::StudyArgs),
    /// Benchmarks.
    Bench {
        #[command(subcommand)]
        command: BenchCommand,
    },
}

#[derive(Subcommand)]
pub(crate) enum AclCommand {
    /// Print each message of FILE as one line of JSON.
    Parse { file: PathBuf },
    /// Print each message of FILE in canonical FIPA string form.
    Fmt { file: PathBuf },
}

#[derive(Subcommand)]
pub(crate) enum CarrierCommand {
    /// Print the canonical instance Cx-Py as JSON.
    Generate {
        /// x: the number of carrier patterns.
        patterns: usize,
        /// y: the number of platforms.
        platforms: usize,
    },
}

#[derive(Subcommand)]
pub(crate) enum TstCommand {
    /// Print the TST of FILE as JSON.
    Parse { file: PathBuf },
    /// Print the constraint network the TST of FILE derives (one constraint a line), and
    /// whether its temporal part is consistent.
    Constraints { file: PathBuf },
}

#[derive(Subcommand)]
pub(crate) enum TraceCommand {
    /// Check every conversation of FILE (messages in sending order, FIPA string form or
    /// JSON lines) against its protocol.
    Check { file: PathBuf },
}

#[derive(Subcommand)]
pub(crate) enum ReportCommand {
    /// Re-validate an executed mission's JSON report (`rade execute --json`, the mission
    /// binaries'): every status and outcome one of rade's; a completed mission did every
    /// elementary node exactly once and ended at its makespan; every time from 0 to 2^40,
    /// within the bound for the first allocation; every action done took at least its
    /// minimum duration from where its platform was (times the run's slowdowns), one at a
    /// time per platform, by a platform the TST's platform constraints allow; a sequence's
    /// (a pattern's) parts in order and the TST's relations on the actual times. Exit 0 if
    /// consistent, 1 with each broken rule, 2 if a file cannot be read.
    Check {
        /// The carrier-benchmark instance the mission ran.
        #[arg(
            long,
            required_unless_present = "scenario",
            conflicts_with = "scenario"
        )]
        instance: Option<PathBuf>,
        /// The scenario file the mission ran (goal nodes planned as `rade execute` plans
        /// them).
        #[arg(long)]
        scenario: Option<PathBuf>,
        /// The run's faults: slow:ACTION:F (the action's least duration times F) and
        /// lose:P@T (P did nothing that ended after T).
        #[arg(long)]
        fault: Vec<String>,
        /// The run's `--disturb SEED:SPREAD`: every action took at least (1 - SPREAD)
        /// times its least duration (the seed is not used: the check does not redraw).
        #[arg(long, value_name = "SEED:SPREAD")]
        disturb: Option<String>,
        /// The bound the mission ran with, if `rade execute --bound` overrode the file's.
        #[arg(long)]
        bound: Option<i64>,
        report: PathBuf,
    },
}

#[derive(Subcommand)]
pub(crate) enum BaselineCommand {
    /// The instance as one centralized model (task selectors, structural, booking and
    /// distance constraints) minimised by pumpkin-solver: each improving allocation and
    /// the proof of the tightest, within the time limit.
    Csp {
        /// A carrier-benchmark/1 instance file.
        #[arg(long)]
        instance: PathBuf,
        /// The user constraint root.TE <= N (overrides the instance's bound).
        #[arg(long)]
        bound: Option<i64>,
        /// Stop after this many seconds (the report then says whether the best is proven).
        #[arg(long, default_value_t = 60.0)]
        time_limit: f64,
        /// Print the allocation report as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Section 7.6's simplified case Bx-Py (x boxes of the C1 pattern, y platforms,
    /// distances /5, speeds /2) as a DisCSP with one variable per virtual agent, solved by
    /// AWCS.
    Discsp {
        #[arg(long)]
        boxes: usize,
        #[arg(long)]
        platforms: usize,
        /// none, tightest (found by enumeration), or a number.
        #[arg(long, default_value = "tightest")]
        bound: String,
        /// Give up after this many message deliveries.
        #[arg(long, default_value_t = 2_000_000)]
        budget: u64,
        #[arg(long)]
        json: bool,
    },
}

#[derive(Subcommand)]
pub(crate) enum BenchCommand {
    /// The temporal core against from-scratch Bellman-Ford and Floyd-Warshall, and the
    /// distributed check over 4 node agents against the centralized core.
    Constraints {
        /// Probe operations per network size.
        #[arg(long, default_value_t = 1000)]
        ops: usize,
        /// Rounds of each distributed check (the median is reported).
        #[arg(long, default_value_t = 5)]
        rounds: usize,
    },
    /// Loading a scenario and checking a report of it, at growing sizes (leaves and
    /// platforms of synthetic victim searches).
    Load {
        /// The sizes, LEAVES:PLATFORMS each.
        #[arg(long, value_delimiter = ',', default_values = ["1000:100", "5000:100", "20000:100", "1000:1000", "1000:3000"])]
        sizes: Vec<String>,
        /// Also write each size's scenario and report into this directory.
        #[arg(long)]
        write: Option<PathBuf>,
    },
    /// Message transport throughput against raw actix, Request round trips, and scale.
    Messaging {
        #[arg(long, default_value_t = 200_000)]
        messages: usize,
        #[arg(long, default_value_t = 10_000)]
        round_trips: usize,
        #[arg(long, default_value_t = 1_000)]
        agents: usize,
        #[arg(long, default_value_t = 100_000)]
        in_flight: usize,
        #[arg(long, default_value_t = 5)]
        rounds: usize,
    },
}
