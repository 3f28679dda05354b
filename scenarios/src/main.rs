//! The `rade` command.

/// `println!` and `print!` that stop writing quietly on a closed pipe (`rade ... | head`)
/// instead of panicking; another write error is said once on stderr. The exit status is
/// the command's own.
macro_rules! println {
    () => {
        $crate::out(format_args!("\n"))
    };
    ($($t:tt)*) => {
        $crate::out(format_args!("{}\n", format_args!($($t)*)))
    };
}

macro_rules! print {
    ($($t:tt)*) => {
        $crate::out(format_args!($($t)*))
    };
}

fn out(args: std::fmt::Arguments<'_>) {
    use std::io::Write;
    use std::sync::atomic::{AtomicBool, Ordering};
    static CLOSED: AtomicBool = AtomicBool::new(false);
    if CLOSED.load(Ordering::Relaxed) {
        return;
    }
    if let Err(e) = std::io::stdout().lock().write_fmt(args) {
        CLOSED.store(true, Ordering::Relaxed);
        if e.kind() != std::io::ErrorKind::BrokenPipe {
            eprintln!("rade: cannot write the output: {e}");
        }
    }
}

use std::path::Path;
use std::process::ExitCode;

use clap::Parser;

mod cli;
use cli::*;

/// The `rade` command allocates with mimalloc: agents exchange many small messages, and
/// glibc's allocator spent about 45% of a Contract Net round in malloc and free
/// (docs/performance.md). Programs that embed rade choose their own allocator.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;
use rade_acl::protocol::monitor::check_trace;
use rade_acl::{codec, AclMessage};

/// Reads FILE and parses its messages; on error prints `FILE:offset: ...` and returns 2.
fn read_messages(file: &Path) -> Result<Vec<AclMessage>, ExitCode> {
    let text = read_file(file)?;
    // A JSON trace (one object per line, as `Platform::trace_json` writes: either a message
    // or {"at": ms, "message": {...}}) is read too.
    if text.trim_start().starts_with('{') {
        let mut out = Vec::new();
        for (i, line) in text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty())
        {
            let parsed = serde_json::from_str::<serde_json::Value>(line).and_then(|v| {
                let m = v.get("message").cloned().unwrap_or(v);
                serde_json::from_value::<AclMessage>(m)
            });
            match parsed {
                Ok(m) => out.push(m),
                Err(e) => {
                    eprintln!(
                        "{}:{}: expected a JSON ACL message, found {e}",
                        file.display(),
                        i + 1
                    );
                    return Err(ExitCode::from(2));
                }
            }
        }
        return Ok(out);
    }
    codec::parse_messages(&text).map_err(|e| {
        eprintln!(
            "{}:{}: expected {}, found {}",
            file.display(),
            e.offset,
            e.expected,
            e.found
        );
        ExitCode::from(2)
    })
}

/// Reads a file, or prints `FILE: cannot read: ...` and gives exit status 2.
fn read_file(file: &Path) -> Result<String, ExitCode> {
    std::fs::read_to_string(file).map_err(|e| {
        eprintln!("{}: cannot read: {e}", file.display());
        ExitCode::from(2)
    })
}

/// Reads FILE and parses it with `parse`; on error prints `FILE: error` and gives exit
/// status 2.
fn load<T, E: std::fmt::Display>(
    file: &Path,
    parse: impl FnOnce(&str) -> Result<T, E>,
) -> Result<T, ExitCode> {
    parse(&read_file(file)?).map_err(|e| {
        eprintln!("{}: {e}", file.display());
        ExitCode::from(2)
    })
}

/// A `--bound` from 0 to `MAX_TIME` time steps, or a usage error saying so.
fn check_bound(bound: Option<i64>) -> Result<(), ExitCode> {
    let limit = rade_constraints::limits::MAX_TIME;
    if let Some(b) = bound.filter(|b| !(0..=limit).contains(b)) {
        return Err(usage_error(format!(
            "--bound {b}: a bound must be from 0 to {limit} (2^40) time steps"
        )));
    }
    Ok(())
}

/// The search settings of `rade allocate`, and whether the strategy is the portfolio.
fn allocation_settings(
    strategy: &str,
    backtracking: &str,
    bound: Option<i64>,
    time_limit: f64,
    lookahead: usize,
    order: &str,
) -> Result<(rade_allocate::Settings, bool), ExitCode> {
    if !time_limit.is_finite() || time_limit < 0.0 {
        eprintln!("--time-limit must be a non-negative number of seconds, not {time_limit}");
        return Err(ExitCode::from(2));
    }
    check_bound(bound)?;
    let use_portfolio = strategy == "portfolio";
    let Some(strategy) = rade_allocate::AuctionStrategy::from_name(if use_portfolio {
        "lookahead"
    } else {
        strategy
    }) else {
        let names: Vec<&str> = rade_allocate::AuctionStrategy::ALL
            .iter()
            .map(|s| s.name())
            .collect();
        eprintln!(
            "unknown strategy {strategy:?}: expected portfolio, {}",
            names.join(", ")
        );
        return Err(ExitCode::from(2));
    };
    let backtracking = rade_allocate::Backtracking::from_name(backtracking)
        .unwrap_or(rade_allocate::Backtracking::Backjumping);
    let time_limit = std::time::Duration::from_secs_f64(time_limit.min(86_400.0));
    Ok((
        rade_allocate::Settings {
            strategy,
            backtracking,
            bound,
            time_limit,
            lookahead,
            discrepancies: None,
            steer: order == "chains",
            prune: rade_allocate::Prune::All,
        },
        use_portfolio,
    ))
}

/// Reads FILE and parses its TST; on error prints `FILE:line:column: ...` and returns 2.
fn read_tst(file: &Path) -> Result<rade_tst::Node, ExitCode> {
    let text = read_file(file)?;
    rade_tst::parse(&text).map_err(|e| {
        eprintln!(
            "{}:{}:{}: expected {}, found {}",
            file.display(),
            e.line,
            e.column,
            e.expected,
            e.found
        );
        ExitCode::from(2)
    })
}

fn main() -> ExitCode {
    // `--time-limit` counts from here.
    rade::started();
    // Agents log what goes wrong with tracing: warnings to stderr by default, more with
    // RUST_LOG (for example RUST_LOG=rade_agents=debug shows the tightening steps).
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn")),
        )
        .with_writer(std::io::stderr)
        .init();
    let cli = Cli::parse();
    // The whole run is bounded: memory always, wall time where the command has a
    // `--time-limit` for its search (not `execute`, whose mission may run in real time).
    let (time, what) = match &cli.command {
        Command::Allocate { time_limit, .. } => (Some(*time_limit), "rade allocate"),
        Command::Baseline {
            command: BaselineCommand::Csp { time_limit, .. },
        } => (Some(*time_limit), "rade baseline csp"),
        _ => (None, "rade"),
    };
    let time = time
        .filter(|t| t.is_finite() && *t >= 0.0)
        .map(|t| rade::guard::time_bound(std::time::Duration::from_secs_f64(t.min(86_400.0))));
    rade::guard::watch(
        rade::guard::Limits {
            memory: rade::guard::memory_limit(cli.memory_limit),
            time,
        },
        what.to_string(),
    );
    run(cli.command).unwrap_or_else(|code| code)
}

/// Prints a failure of the `rade` command itself (not of what it checks) and gives exit
/// status 2.
/// A search alone (`--central`, `--explain`) has no DisCSP nodes, so it cannot honour the
/// bookings a platform keeps to itself: refused, rather than an allocation that breaks them.
fn refuse_private_alone(
    loaded: &rade_platforms::scenario::Loaded,
    file: &Path,
    flag: &str,
) -> Result<(), ExitCode> {
    match loaded
        .scenario
        .platforms
        .iter()
        .find(|p| !p.private_bookings.is_empty())
    {
        Some(p) => Err(usage_error(format!(
            "{}: platform {} keeps private bookings, which only its own DisCSP node checks; \
             {flag} searches alone, without them: allocate by agents (without --central \
             and --explain)",
            file.display(),
            p.id
        ))),
        None => Ok(()),
    }
}

fn usage_error(message: impl std::fmt::Display) -> ExitCode {
    eprintln!("{message}");
    ExitCode::from(2)
}

/// Runs one command; `Err` carries the exit status of input the command could not take,
/// whose reason is already printed.
fn run(command: Command) -> Result<ExitCode, ExitCode> {
    match command {
        Command::Acl { command } => {
            let (file, show): (_, fn(&AclMessage) -> String) = match command {
                AclCommand::Parse { file } => (file, AclMessage::to_json),
                AclCommand::Fmt { file } => (file, AclMessage::to_fipa_string_pretty),
            };
            for m in &read_messages(&file)? {
                println!("{}", show(m));
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Carrier {
            command:
                CarrierCommand::Generate {
                    patterns,
                    platforms,
                },
        } => {
            if platforms == 0 {
                return Err(usage_error("a benchmark needs at least one platform"));
            }
            use rade_platforms::carrier::{MAX_GENERATED_PATTERNS, MAX_GENERATED_PLATFORMS};
            if !(1..=MAX_GENERATED_PATTERNS).contains(&patterns) {
                return Err(usage_error(format!(
                    "carrier generate: x (the carrier patterns) must be from 1 to {MAX_GENERATED_PATTERNS}, not {patterns}"
                )));
            }
            if platforms > MAX_GENERATED_PLATFORMS {
                return Err(usage_error(format!(
                    "carrier generate: y (the platforms) must be from 1 to {MAX_GENERATED_PLATFORMS}, not {platforms}"
                )));
            }
            println!(
                "{}",
                rade_platforms::carrier::canonical(patterns, platforms).to_json()
            );
            Ok(ExitCode::SUCCESS)
        }
        Command::Node {
            platform,
            nats,
            instance,
            scenario,
            fault,
            result_ms,
            lease_ms,
            publish,
            owned_by,
        } => {
            if owned_by.as_deref().is_some_and(|o| o.trim().is_empty()) {
                return Err(usage_error("rade node: --owned-by names no station"));
            }
            if lease_ms == 0 || result_ms == 0 {
                return Err(usage_error(format!(
                    "rade node: --lease-ms and --result-ms must be above 0 (not {lease_ms} and {result_ms})"
                )));
            }
            let is_scenario = scenario.is_some();
            let Some(file) = instance.or(scenario) else {
                return Err(usage_error("rade node: give --instance or --scenario"));
            };
            let args = rade::node::NodeArgs {
                platform,
                nats,
                file,
                scenario: is_scenario,
                faults: fault,
                result_ms,
                lease_ms,
                publish: rade::profile::publish_from_name(&publish)
                    .unwrap_or(rade_agents::resource::Publish::Specification),
                owned_by,
            };
            match rade::node::run(args) {
                Ok(code) => Ok(ExitCode::from(code)),
                Err(e) => Err(usage_error(format!("rade node: {e:#}"))),
            }
        }
        Command::Execute {
            scenario,
            instance,
            bound,
            strategy,
            time_limit,
            flags,
        } => {
            let (settings, _) =
                allocation_settings(&strategy, "backjumping", bound, time_limit, 8, "chains")?;
            let options = rade::execute::Options::parse(flags).map_err(usage_error)?;
            let what = match (scenario, instance) {
                (Some(file), None) => rade::execute::Mission::Scenario(std::sync::Arc::new(load(
                    &file,
                    rade_platforms::scenario::Scenario::load_planned,
                )?)),
                (None, Some(file)) => rade::execute::Mission::Carrier(load(
                    &file,
                    rade_platforms::carrier::Instance::from_json,
                )?),
                _ => {
                    return Err(usage_error(
                        "give a scenario file, or --instance with a carrier benchmark instance",
                    ))
                }
            };
            let code = rade::execute::run(what, settings, &options)
                .map_err(|e| usage_error(format!("{e:#}")))?;
            Ok(ExitCode::from(code))
        }
        Command::Allocate {
            scenario,
            instance,
            bound,
            backtracking,
            strategy,
            lookahead,
            order,
            json,
            tightest,
            time_limit,
            central,
            improve,
            discsp,
            discsp_strategy,
            search,
            explain,
            spread,
            profile,
        } => {
            let spread = spread.parse().map_err(usage_error)?;
            let profile = rade::profile::Profile::parse(&profile).map_err(usage_error)?;
            let (discsp_mode, awcs) = profile.discsp(
                rade_ontology::DisCspMode::from_name(&discsp)
                    .unwrap_or(rade_ontology::DisCspMode::Final),
                discsp_strategy == "awcs",
            );
            if spread.distributed.is_some() && (central || explain || scenario.is_some()) {
                return Err(usage_error(
                    "--distributed runs the agents of a carrier instance (--instance), not --central, --explain or a scenario file",
                ));
            }
            if !improve.is_finite() || improve < 0.0 {
                return Err(usage_error(format!(
                    "--improve must be a non-negative number of seconds, not {improve}"
                )));
            }
            let plan = rade::allocate::Plan {
                tightest,
                portfolio: false,
                // The anytime improvement is rade's: the thesis's profile stops at the
                // first allocation.
                improve: if profile.thesis {
                    std::time::Duration::ZERO
                } else {
                    std::time::Duration::from_secs_f64(improve.min(86_400.0))
                },
                discsp: discsp_mode,
                awcs,
                in_charge: search == "in-charge",
                publish: profile.publish,
            };
            let (settings, use_portfolio) = allocation_settings(
                &strategy,
                &backtracking,
                bound,
                time_limit,
                lookahead,
                &order,
            )?;
            let settings = profile.settings(settings);
            // The thesis's profile runs one strategy, the thesis's marginal cost.
            let use_portfolio = use_portfolio && !profile.thesis;
            if explain {
                let steps = match (&scenario, &instance) {
                    (Some(file), None) => {
                        let loaded = load(file, rade_platforms::scenario::Scenario::load_planned)?;
                        refuse_private_alone(&loaded, file, "--explain")?;
                        let settings = rade_allocate::Settings {
                            bound: settings.bound.or(loaded.scenario.bound),
                            ..settings
                        };
                        rade::allocate::explain(&loaded, &loaded.tst, settings)
                    }
                    (None, Some(file)) => {
                        let inst = load(file, rade_platforms::carrier::Instance::from_json)?;
                        let settings = rade_allocate::Settings {
                            bound: settings.bound.or(inst.bound),
                            ..settings
                        };
                        rade::allocate::explain(
                            &rade_platforms::carrier::Model::new(&inst),
                            &inst.tst(),
                            settings,
                        )
                    }
                    _ => {
                        return Err(usage_error(
                            "give a scenario file, or --instance with a carrier benchmark instance",
                        ))
                    }
                };
                let (outcome, events) = steps.map_err(|e| usage_error(format!("{e:#}")))?;
                for e in &events {
                    println!("{e}");
                }
                return Ok(match outcome {
                    rade_allocate::Outcome::Allocated { makespan, .. } => {
                        println!("allocated: expected execution time {makespan}");
                        ExitCode::SUCCESS
                    }
                    rade_allocate::Outcome::Infeasible => {
                        println!("no allocation meets the constraints (complete search)");
                        ExitCode::from(1)
                    }
                    rade_allocate::Outcome::Stopped => {
                        println!("the time limit stopped the search");
                        ExitCode::from(3)
                    }
                });
            }
            let outcome = match (scenario, instance) {
                (Some(file), None) => {
                    let loaded = load(&file, rade_platforms::scenario::Scenario::load_planned)?;
                    if central {
                        refuse_private_alone(&loaded, &file, "--central")?;
                    }
                    let settings = rade_allocate::Settings {
                        bound: settings.bound.or(loaded.scenario.bound),
                        ..settings
                    };
                    let plan = rade::allocate::Plan {
                        portfolio: use_portfolio,
                        ..plan
                    };
                    let run = rade::allocate::run_scenario(
                        &loaded,
                        settings,
                        plan,
                        central,
                        spread.threads,
                    )
                    .map_err(|e| usage_error(format!("{}: {e:#}", file.display())))?;
                    if json {
                        println!("{}", rade::allocate::scenario_report(&loaded, &run));
                    } else {
                        print!("{}", rade::allocate::scenario_gantt(&loaded, &run));
                    }
                    run.0
                }
                (None, Some(file)) => {
                    let inst = load(&file, rade_platforms::carrier::Instance::from_json)?;
                    let plan = rade::allocate::Plan {
                        portfolio: use_portfolio,
                        ..plan
                    };
                    let run = rade::allocate::run(inst, settings, plan, central, &spread)
                        .map_err(|e| usage_error(format!("{e:#}")))?;
                    if json {
                        println!("{}", rade::allocate::report(&run));
                    } else {
                        print!("{}", rade::allocate::gantt(&run));
                    }
                    run.outcome
                }
                _ => {
                    return Err(usage_error(
                        "give a scenario file, or --instance with a carrier benchmark instance",
                    ))
                }
            };
            Ok(match outcome {
                rade_allocate::Outcome::Allocated { .. } => ExitCode::SUCCESS,
                rade_allocate::Outcome::Infeasible => ExitCode::from(1),
                rade_allocate::Outcome::Stopped => ExitCode::from(3),
            })
        }
        Command::Tst {
            command: TstCommand::Parse { file },
        } => {
            println!("{}", read_tst(&file)?.to_json());
            Ok(ExitCode::SUCCESS)
        }
        Command::Tst {
            command: TstCommand::Constraints { file },
        } => {
            let t = read_tst(&file)?;
            let net = rade_tst::derive(&t);
            print!("{net}");
            match net.to_stn(&|_| None) {
                Ok((stn, points)) => {
                    let end = points
                        .get(&t.end())
                        .map(|p| stn.earliest(*p).to_string())
                        .unwrap_or_else(|| "?".into());
                    println!(
                        "# temporal part consistent; earliest end of {}: {end}",
                        t.name
                    );
                }
                // Numbers that cannot be computed exactly are bad input, not a verdict.
                Err(e @ rade_tst::semantics::NetworkError::Instantiate { .. }) => {
                    eprintln!("{}: {e}", file.display());
                    return Ok(ExitCode::from(2));
                }
                Err(e) => println!("# {e}"),
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Report {
            command:
                ReportCommand::Check {
                    instance,
                    scenario,
                    mut fault,
                    disturb,
                    bound,
                    report,
                },
        } => {
            fault.extend(disturb.map(|d| format!("disturb:{d}")));
            let checked = rade::report_check::check_files(
                instance.as_deref(),
                scenario.as_deref(),
                &report,
                bound,
                &fault,
            );
            match checked {
                Err(e) => Err(usage_error(e)),
                Ok(errors) if errors.is_empty() => {
                    println!(
                        "ok: every action done keeps the rules, the TST's constraints and the \
                         faults, and a completed mission did every elementary node"
                    );
                    Ok(ExitCode::SUCCESS)
                }
                Ok(errors) => {
                    for e in &errors {
                        println!("{e}");
                    }
                    Ok(ExitCode::FAILURE)
                }
            }
        }
        Command::Trace {
            command: TraceCommand::Check { file },
        } => {
            let mut ok = true;
            for r in &check_trace(&read_messages(&file)?) {
                ok &= r.is_ok();
                println!("{r}");
            }
            Ok(if ok {
                ExitCode::SUCCESS
            } else {
                ExitCode::FAILURE
            })
        }
        Command::Baseline {
            command:
                BaselineCommand::Csp {
                    instance,
                    bound,
                    time_limit,
                    json,
                },
        } => {
            check_bound(bound)?;
            let mut inst = load(&instance, rade_platforms::carrier::Instance::from_json)?;
            inst.bound = bound.or(inst.bound);
            let text = rade::baseline::csp_command(&inst, time_limit, json)
                .map_err(|e| usage_error(format!("{}: {e}", instance.display())))?;
            print!("{text}");
            Ok(ExitCode::SUCCESS)
        }
        Command::Baseline {
            command:
                BaselineCommand::Discsp {
                    boxes,
                    platforms,
                    bound,
                    budget,
                    json,
                },
        } => {
            let text = rade::baseline::discsp_command(boxes, platforms, &bound, budget, json)
                .map_err(usage_error)?;
            print!("{text}");
            Ok(ExitCode::SUCCESS)
        }
        Command::Study(args) => Ok(rade::study::run(args)),
        Command::Bench {
            command: BenchCommand::Constraints { ops, rounds },
        } => {
            println!(
                "{}",
                rade::bench_constraints::temporal(&[100, 400, 1000, 10_000], ops.max(1))
            );
            bench_report(
                actix::System::new().block_on(rade::bench_constraints::distributed(rounds.max(1))),
            )
        }
        Command::Bench {
            command: BenchCommand::Load { sizes, write },
        } => {
            let mut parsed = Vec::new();
            for s in &sizes {
                let size = s
                    .split_once(':')
                    .and_then(|(l, p)| Some((l.parse::<usize>().ok()?, p.parse::<usize>().ok()?)))
                    .filter(|&(l, p)| (1..=1_000_000).contains(&l) && (1..=100_000).contains(&p));
                match size {
                    Some(size) => parsed.push(size),
                    None => {
                        return Err(usage_error(format!(
                            "--sizes {s:?}: expected LEAVES:PLATFORMS, 1 to 1,000,000 leaves and 1 to 100,000 platforms"
                        )))
                    }
                }
            }
            if let Some(dir) = write {
                if let Err(e) = rade::bench_load::write(&parsed, &dir) {
                    return Err(usage_error(e));
                }
            }
            match rade::bench_load::table(&parsed) {
                Ok(t) => {
                    println!("{t}");
                    Ok(ExitCode::SUCCESS)
                }
                Err(e) => Err(usage_error(e)),
            }
        }
        Command::Bench {
            command:
                BenchCommand::Messaging {
                    messages,
                    round_trips,
                    agents,
                    in_flight,
                    rounds,
                },
        } => {
            // Each measure waits for its last message: a count of 0 would wait forever.
            for (flag, n) in [
                ("--messages", messages),
                ("--round-trips", round_trips),
                ("--agents", agents),
                ("--in-flight", in_flight),
                ("--rounds", rounds),
            ] {
                if n == 0 {
                    return Err(usage_error(format!(
                        "bench messaging: {flag} must be at least 1"
                    )));
                }
            }
            bench_report(actix::System::new().block_on(rade::bench::messaging(
                messages,
                round_trips,
                agents,
                in_flight,
                rounds,
            )))
        }
    }
}

/// Prints a benchmark's report, or why it failed (exit status 1).
fn bench_report(result: anyhow::Result<impl std::fmt::Display>) -> Result<ExitCode, ExitCode> {
    match result {
        Ok(report) => {
            println!("{report}");
            Ok(ExitCode::SUCCESS)
        }
        Err(e) => {
            eprintln!("bench failed: {e:#}");
            Ok(ExitCode::FAILURE)
        }
    }
}
