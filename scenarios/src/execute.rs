//! `rade execute`: a mission end to end in one process. Every platform's agents and the
//! operator station start; the operator's delegation agent allocates the TST (by agents,
//! in charge), delegates it, and, once accepted, executes it in virtual time
//! (`AllocateRequest::execute`), each platform's actions run by its simulated legacy system
//! (`rade_platforms::legacy`, with the faults asked for). The report says how the mission
//! went, node by node, planned beside actual.

use std::collections::HashMap;
use std::sync::Arc;
use std::time::Duration;

use rade_acl::protocol::Timeouts;
use rade_agents::execution::LegacySystem;
use rade_allocate::Settings;
use rade_ontology::{AllocateRequest, AllocationResult};
use rade_runtime::{Platform, PlatformConfig};
use rade_tst::{Node, PlatformModel, TeamKnowledge};

/// What `rade execute` ran: the agents' answer (allocation and mission report), the
/// subtrees offered to platforms in charge and their answers (refusals included), and,
/// if asked, every ACL message of the run.
#[derive(Debug)]
pub struct Executed {
    pub result: AllocationResult,
    pub offers: Vec<crate::offers::Offer>,
    pub trace: Option<String>,
    /// With `--distributed`: every process of the run.
    pub processes: Vec<crate::distributed::ProcessInfo>,
}

/// The answers condition agents give, by agent name, then proposition (see
/// `rade_platforms::scenario::Scenario::conditions`).
pub type Conditions =
    std::collections::BTreeMap<String, std::collections::BTreeMap<String, Vec<bool>>>;

/// Runs the mission of `tst` on the team of `model` (each platform's actions run by
/// `legacy(p)`), allocated with `settings` by agents, with a scripted condition agent for
/// each entry of `conditions` (the loop and select nodes' `query-if`s).
pub fn execute<M: PlatformModel + 'static>(
    model: Arc<M>,
    knowledge: Arc<dyn TeamKnowledge>,
    legacy: impl Fn(usize) -> Box<dyn LegacySystem>,
    tst: &Node,
    settings: Settings,
    conditions: &Conditions,
    options: &Options,
) -> anyhow::Result<Executed> {
    let team = options.team.as_ref();
    let (realtime, trace) = (options.realtime, options.trace.is_some());
    let mut req = AllocateRequest::new(rade_tst::print(tst));
    req.strategy = Some(settings.strategy);
    req.backtracking = settings.backtracking;
    req.bound = settings.bound;
    // The limit covers the whole run: what reading the mission took is spent.
    req.time_limit = crate::time_left(settings.time_limit);
    req.steer = settings.steer;
    req.prune = settings.prune;
    (req.discsp, req.awcs) = options
        .profile
        .discsp(rade_ontology::DisCspMode::Final, false);
    req.execute = true;
    req.realtime = realtime;
    let system = actix::System::new();
    system.block_on(async move {
        let (p, timeouts) = mission_platform(tst, settings.time_limit, options);
        let offers = crate::offers::watch(&p);
        let mut cluster = None;
        let run = async {
            rade_df::start(&p).map_err(|e| anyhow::anyhow!("starting the DF: {e}"))?;
            let op = match team {
                None if options.threads > 1 => {
                    crate::distributed::spawn_team_in_order(
                        &p,
                        model.clone(),
                        knowledge,
                        Some(&legacy),
                        options.profile.publish,
                    )
                    .await
                }
                None => rade_agents::team::spawn_team_with(
                    &p,
                    model.clone(),
                    knowledge,
                    |_| rade_agents::interface::approve_all(),
                    |_| options.profile.publish,
                    legacy,
                    "OP",
                ),
                Some(d) => {
                    let c =
                        crate::distributed::Cluster::launch(&p, d, timeouts.result, "OP").await?;
                    cluster = Some(c);
                    rade_agents::team::spawn_operator(&p, "OP", knowledge)
                }
            }
            .map_err(|e| anyhow::anyhow!("starting the agents: {e}"))?;
            for (name, answers) in conditions {
                let mut agent = rade_agents::conditions::ScriptedConditions::new();
                for (proposition, a) in answers {
                    agent = agent.answering(proposition, a.iter().copied());
                }
                p.spawn(name, agent)
                    .map_err(|e| anyhow::anyhow!("starting the condition agent {name}: {e}"))?;
            }
            crate::distributed::wait_for_registrations(&p, model.platforms()).await?;
            let wait = timeouts.result + Duration::from_secs(5);
            let result = crate::allocate::ask_operator(&p, &op, &req, wait).await?;
            let mut offers = offers.lock().map(|o| o.timed()).unwrap_or_default();
            let mut processes = Vec::new();
            if let Some(c) = cluster.as_mut() {
                crate::distributed::settle(&p).await;
                let tally = c.counts(&p, Duration::from_secs(10)).await;
                offers = tally
                    .merge_offers(offers)
                    .into_iter()
                    .map(|o| (0, o))
                    .collect();
                processes = c.processes();
            }
            let offers = offers.into_iter().map(|(_, o)| o).collect();
            Ok(Executed {
                result,
                offers,
                trace: trace.then(|| p.trace_json()),
                processes,
            })
        }
        .await;
        // Waited for, so that an agent started just before an early error still runs its
        // setup and takedown while the runtime does (not as it is torn down).
        let _ = p.shutdown_and_wait(Duration::from_secs(2)).await;
        run
    })
}

/// The agent platform a mission of `tst` runs on (sniffing with `--trace`, printing the
/// execution as it unfolds unless `--json`), with the time its operator's answer may take:
/// the allocation's `allocating` and every level's execution wait, plus a minute, plus a
/// day against the wall clock (`--realtime`). Inside an actix system.
pub fn mission_platform(
    tst: &Node,
    allocating: Duration,
    options: &Options,
) -> (Platform, Timeouts) {
    let timeouts = Timeouts {
        result: allocating
            + rade_ontology::execution::WAIT_STEP * rade_ontology::execution::levels(tst)
            + Duration::from_secs(60)
            + if options.realtime.is_some() {
                Duration::from_secs(86_400)
            } else {
                Duration::ZERO
            },
        ..Timeouts::default()
    };
    let mut config = PlatformConfig::named("rade")
        .with_timeouts(timeouts)
        .with_arbiters(options.threads);
    if options.trace.is_some() {
        config = config.sniffing();
    }
    let p = Platform::start(config);
    if !options.json {
        follow(&p);
    }
    (p, timeouts)
}

/// The thesis's auctions, as chapter 6 narrates its missions: marginal cost, candidates
/// tried in bid order.
pub fn thesis_settings() -> Settings {
    Settings {
        strategy: rade_allocate::AuctionStrategy::MarginalCost,
        steer: false,
        ..Default::default()
    }
}

/// What `rade execute` runs: a scenario file's mission or a carrier instance's.
#[derive(Debug)]
pub enum Mission {
    Scenario(Arc<rade_platforms::scenario::Loaded>),
    Carrier(rade_platforms::carrier::Instance),
}

/// The flags every mission command shares.
#[derive(Debug, Clone, Default)]
pub struct Options {
    pub faults: Vec<rade_platforms::legacy::Fault>,
    /// The faults as given (what each `rade node` is told).
    pub fault_args: Vec<String>,
    pub trace: Option<std::path::PathBuf>,
    pub realtime: Option<f64>,
    pub json: bool,
    /// One process per platform (`--distributed`).
    pub distributed: Option<crate::distributed::Distributed>,
    /// Arbiters for the platforms' agents in one process (`--threads`).
    pub threads: usize,
    /// With `distributed`, what the nodes read (set by [`run`] for a carrier instance).
    pub team: Option<crate::distributed::DistributedTeam>,
    /// `--profile`, `--prune`, `--publish`.
    pub profile: crate::profile::Profile,
}

/// The command-line flags every mission command shares (`rade execute`, `victim-search`).
#[derive(Debug, Clone, clap::Args)]
pub struct MissionFlags {
    /// A fault, repeatable: lose:PLATFORM@T (the platform stops answering at virtual time
    /// T), kill:PLATFORM@T or pause:PLATFORM@T:S (with --distributed: its process gets
    /// SIGKILL, or SIGSTOP for S seconds) or slow:ACTION:F (that action takes F times its
    /// model's duration).
    #[arg(long)]
    pub fault: Vec<String>,
    /// Actions that deviate: every action's duration is its model's times a factor drawn
    /// in 1-SPREAD..1+SPREAD from SEED, the platform and the node (reproducible; SPREAD
    /// from 0 to 0.9). A late action first flies faster within its range; then the
    /// mission's monitor lets the delay stand if the constraints still hold (what follows
    /// starts later), and only otherwise is the rest repaired. The report lists every
    /// late action and what was done.
    #[arg(long, value_name = "SEED:SPREAD")]
    pub disturb: Option<String>,
    /// Write every ACL message of the run to FILE (the form `rade trace check` reads).
    #[arg(long)]
    pub trace: Option<std::path::PathBuf>,
    /// Run the actions against the wall clock, F time steps a second (a demonstration;
    /// by default the mission runs in virtual time, as fast as its messages go).
    #[arg(long)]
    pub realtime: Option<f64>,
    /// Print the JSON report.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub spread: crate::distributed::SpreadFlags,
    #[command(flatten)]
    pub profile: crate::profile::ProfileFlags,
}

impl Options {
    /// The flags as given on the command line; the error says which is wrong.
    pub fn parse(flags: MissionFlags) -> Result<Options, String> {
        let MissionFlags {
            fault: mut fault_args,
            disturb,
            trace,
            realtime,
            json,
            spread,
            profile,
        } = flags;
        let profile = crate::profile::Profile::parse(&profile)?;
        let crate::distributed::Spread {
            distributed,
            threads,
        } = spread.parse()?;
        if distributed.is_some() && (trace.is_some() || realtime.is_some()) {
            return Err("--distributed does not take --trace or --realtime yet (each process would keep its own part)".into());
        }
        if realtime.is_some_and(|f| !f.is_finite() || f <= 0.0 || f > 1e9) {
            return Err(format!(
                "--realtime must be a positive number of time steps a second, not {}",
                realtime.unwrap_or_default()
            ));
        }
        if let Some(d) = disturb {
            format!("disturb:{d}")
                .parse::<rade_platforms::legacy::Fault>()
                .map_err(|e| format!("--disturb {d}: {} (expected SEED:SPREAD, SEED a whole number, SPREAD from 0 to {})", e.why, rade_platforms::legacy::MAX_SPREAD))?;
            // Carried as a fault, so that every platform's process is told it alike.
            fault_args.push(format!("disturb:{d}"));
        }
        if fault_args
            .iter()
            .filter(|f| f.starts_with("disturb:"))
            .count()
            > 1
        {
            return Err(
                "one disturbance a run: --disturb (or --fault disturb:...) given more than once"
                    .into(),
            );
        }
        let faults: Vec<rade_platforms::legacy::Fault> = fault_args
            .iter()
            .map(|f| {
                f.parse()
                    .map_err(|e: rade_platforms::legacy::FaultError| e.to_string())
            })
            .collect::<Result<_, _>>()?;
        let signalled = faults.iter().any(|f: &rade_platforms::legacy::Fault| {
            matches!(f, rade_platforms::legacy::Fault::Lose { how, .. } if *how != rade_platforms::legacy::Loss::Silent)
        });
        if signalled && distributed.is_none() {
            return Err("kill: and pause: faults stop a platform's process: they need --distributed (lose: silences a platform in one process)".into());
        }
        // The trace is written after the mission: find out now that it cannot be.
        if let Some(file) = &trace {
            std::fs::File::create(file).map_err(|e| format!("--trace {}: {e}", file.display()))?;
        }
        Ok(Options {
            faults,
            fault_args,
            trace,
            realtime,
            json,
            distributed,
            threads,
            team: None,
            profile,
        })
    }
}

/// Every fault names something of `mission`: a `lose` fault one of its platforms, a `slow`
/// fault an action of its TST. A fault naming nothing would be ignored silently and the
/// mission reported as if it had been tried.
pub(crate) fn check_faults(
    mission: &Mission,
    faults: &[rade_platforms::legacy::Fault],
) -> Result<(), String> {
    use rade_platforms::legacy::Fault;
    let built;
    let (platforms, tst): (Vec<&str>, &rade_tst::Node) = match mission {
        Mission::Scenario(l) => (
            l.scenario.platforms.iter().map(|p| p.id.as_str()).collect(),
            &l.tst,
        ),
        Mission::Carrier(i) => {
            built = i.tst();
            (i.platforms.iter().map(|p| p.id.as_str()).collect(), &built)
        }
    };
    let mut actions: Vec<String> = tst
        .walk()
        .into_iter()
        .filter(|n| n.is_leaf())
        .map(|n| n.kind().to_string())
        .collect();
    actions.sort();
    actions.dedup();
    for f in faults {
        match f {
            Fault::Lose { platform, at, .. } if !platforms.contains(&platform.as_str()) => {
                return Err(format!(
                    "--fault lose:{platform}@{at}: the mission has no platform {platform} (its platforms: {})",
                    platforms.join(", ")
                ))
            }
            Fault::Slow { action, factor } if !actions.contains(action) => {
                return Err(format!(
                    "--fault slow:{action}:{factor}: the mission's TST has no action {action} (its actions: {})",
                    actions.join(", ")
                ))
            }
            _ => {}
        }
    }
    Ok(())
}

/// Runs `mission` by agents with `options`, prints the report (text, or JSON with
/// `options.json`) and writes the trace; the exit status: 0 completed, 4 failed, 1 not
/// allocated.
pub fn run(mission: Mission, settings: Settings, options: &Options) -> anyhow::Result<u8> {
    use rade_platforms::legacy::SimulatedUav;
    check_faults(&mission, &options.faults).map_err(|e| anyhow::anyhow!(e))?;
    let faults = options.faults.clone();
    let settings = options.profile.settings(settings);
    let (run, tst, carrier) = match mission {
        Mission::Scenario(loaded) => {
            let settings = Settings {
                bound: settings.bound.or(loaded.scenario.bound),
                ..settings
            };
            let knowledge = Arc::new(rade_platforms::told::ScenarioKnowledge::new(&loaded));
            let l = loaded.clone();
            let tst = loaded.tst.clone();
            let conditions = loaded.scenario.conditions.clone();
            // The nodes read the scenario with the TST the mission runs (goals planned).
            let team = options.distributed.clone().map(|how| {
                let mut scenario = loaded.scenario.clone();
                scenario.tst = rade_tst::print(&loaded.tst);
                crate::distributed::DistributedTeam {
                    how,
                    source: crate::distributed::TeamSource::Scenario(scenario),
                    faults: options.fault_args.clone(),
                    publish: options.profile.publish,
                    owners: Vec::new(),
                }
            });
            let run = execute(
                loaded,
                knowledge,
                move |p| Box::new(SimulatedUav::of_scenario(l.clone(), p, &faults)),
                &tst,
                settings,
                &conditions,
                &Options {
                    team,
                    ..options.clone()
                },
            )?;
            (run, tst, None)
        }
        Mission::Carrier(inst) => {
            let settings = Settings {
                bound: settings.bound.or(inst.bound),
                ..settings
            };
            let model = Arc::new(rade_platforms::carrier::Model::owned(inst.clone()));
            let knowledge = Arc::new(rade_platforms::told::CarrierKnowledge::new(&inst));
            let team = options
                .distributed
                .clone()
                .map(|how| crate::distributed::DistributedTeam {
                    how,
                    source: crate::distributed::TeamSource::Carrier(inst.clone()),
                    faults: options.fault_args.clone(),
                    publish: options.profile.publish,
                    owners: Vec::new(),
                });
            let m = model.clone();
            let tst = inst.tst();
            let run = execute(
                model,
                knowledge,
                move |p| Box::new(SimulatedUav::of_model(m.clone(), p, &faults)),
                &tst,
                settings,
                &Conditions::new(),
                &Options {
                    team,
                    ..options.clone()
                },
            )?;
            (run, tst, Some(inst))
        }
    };
    let out = if options.json {
        let mut v = report(&run.result, &tst, carrier.as_ref());
        v["subtree_offers"] = serde_json::json!(run.offers);
        if !run.processes.is_empty() {
            v["processes"] = serde_json::json!(run.processes);
        }
        format!("{v}\n")
    } else {
        let offers = crate::offers::Offers::text_of(&run.offers);
        format!("{offers}{}{}", text(&run.result), gantt(&run.result, &tst))
    };
    // A closed pipe (`| head`) ends the output quietly; another write error is said.
    use std::io::Write;
    if let Err(e) = std::io::stdout().lock().write_all(out.as_bytes()) {
        if e.kind() != std::io::ErrorKind::BrokenPipe {
            anyhow::bail!("cannot write the report: {e}");
        }
    }
    // After the report: a trace that cannot be written (checked before the run, but the
    // disk may fill) does not cost the user the mission's report.
    if let (Some(file), Some(t)) = (&options.trace, &run.trace) {
        std::fs::write(file, t).map_err(|e| anyhow::anyhow!("--trace {}: {e}", file.display()))?;
    }
    Ok(match &run.result.mission {
        Some(m) if m.completed => 0,
        Some(_) => 4,
        None => 1,
    })
}

/// The elementary nodes of the mission: the TST's leaves, and those its run-time
/// expansions added (a loop's iterations), in depth-first order then as executed.
fn elementary<'a>(r: &'a AllocationResult, tst: &'a Node) -> Vec<&'a str> {
    let mut leaves: Vec<&str> = tst
        .walk()
        .into_iter()
        .filter(|n| n.is_leaf())
        .map(|n| n.name.as_str())
        .collect();
    for e in r.mission.iter().flat_map(|m| m.executed.iter()) {
        if !leaves.contains(&e.node.as_str()) {
            leaves.push(&e.node);
        }
    }
    leaves
}

/// The JSON report: `"mission"` (`completed`, `failed`, or `not-allocated`), `"executed"`
/// (one object per elementary node, planned beside actual, the plan being the one it ran
/// under: `"repair"` 0 for the first allocation, K for the K-th repair's; nodes that never
/// started have status `not-started`), `"repairs"` (one object per repair: what failed,
/// from when, the platforms lost, the nodes re-allocated, their new allocation, how it
/// went), and the allocation's fields.
pub fn report(
    r: &AllocationResult,
    tst: &Node,
    carrier: Option<&rade_platforms::carrier::Instance>,
) -> serde_json::Value {
    let mission = r.mission.as_ref();
    let state = match mission {
        None => "not-allocated",
        Some(m) if m.completed => "completed",
        Some(_) => "failed",
    };
    let leaves = elementary(r, tst);
    // Each looked up once: an action's kind, a node's plan and record, a carrier leaf's
    // pattern and box.
    let kind: HashMap<&str, &str> = tst
        .walk()
        .into_iter()
        .map(|n| (n.name.as_str(), n.kind()))
        .collect();
    let done: HashMap<&str, &rade_allocate::Executed> = mission
        .map(|m| m.executed.iter().map(|x| (x.node.as_str(), x)).collect())
        .unwrap_or_default();
    let indices = carrier
        .map(crate::allocate::pattern_indices)
        .unwrap_or_default();
    // The plan each node ran under: the latest repair's that re-allocated it, or the first.
    let repairs = mission.map(|m| m.repairs.as_slice()).unwrap_or(&[]);
    let mut plan: HashMap<&str, (usize, &rade_allocate::Entry)> =
        r.nodes.iter().map(|e| (e.node.as_str(), (0, e))).collect();
    for (k, fix) in repairs.iter().enumerate() {
        for e in &fix.allocation {
            plan.insert(e.node.as_str(), (k + 1, e));
        }
    }
    let executed: Vec<serde_json::Value> = r
        .nodes
        .iter()
        // Elementary nodes only.
        .filter(|e| leaves.contains(&e.node.as_str()))
        .map(|first| {
            let (k, e) = plan.get(first.node.as_str()).copied().unwrap_or((0, first));
            let done = done.get(e.node.as_str());
            let mut o = serde_json::json!({
                "node": e.node,
                "action": done
                    .map(|d| d.action.clone())
                    .or_else(|| kind.get(e.node.as_str()).map(|k| k.to_string())),
                "platform": done.map(|d| d.platform.clone()).unwrap_or_else(|| e.platform.clone()),
                "repair": k,
                "planned_start": e.start,
                "planned_end": e.end,
                "actual_start": done.and_then(|d| d.actual_start),
                "actual_end": done.and_then(|d| d.actual_end),
                "status": done.map(|d| d.status.clone()).unwrap_or_else(|| "not-started".into()),
                "reason": done.and_then(|d| d.reason.clone()),
                "parameters": done
                    .map(|d| d.parameters.iter().map(|(k, v)| (k.clone(), serde_json::json!(v))).collect::<serde_json::Map<_, _>>()),
            });
            if let Some((k, i)) = indices.get(&e.node) {
                o["pattern"] = serde_json::json!(k);
                o["index"] = serde_json::json!(i);
            }
            o
        })
        .collect();
    // The carrier benchmark's allocation report fields: the elementary actions in the TST's
    // depth-first order, as planned, and the same with the actual times.
    let planned_of: HashMap<&str, &rade_allocate::Entry> =
        r.nodes.iter().map(|e| (e.node.as_str(), e)).collect();
    let (mut planned, mut actual) = (Vec::new(), Vec::new());
    for name in &leaves {
        let (Some(e), Some((k, i))) = (planned_of.get(name), indices.get(*name)) else {
            continue;
        };
        let action = kind.get(name);
        planned.push(serde_json::json!({
            "action": action, "pattern": k, "index": i, "platform": e.platform,
            "start": e.start, "end": e.end,
        }));
        let done = done.get(name);
        // Who did it (after a repair, maybe another platform).
        let by = done.map_or(e.platform.as_str(), |d| d.platform.as_str());
        actual.push(serde_json::json!({
            "action": action, "pattern": k, "index": i, "platform": by,
            "start": done.and_then(|d| d.actual_start), "end": done.and_then(|d| d.actual_end),
        }));
    }
    let mut out = serde_json::json!({
        "instance": carrier.map(|i| i.name.clone()),
        "expected_execution_time": r.makespan,
        "elementary": planned,
        "actual_elementary": actual,
        "mission": state,
        "mission_id": mission.map(|m| m.id.clone()),
        "reason": mission.and_then(|m| m.reason.clone()),
        "planned_makespan": r.makespan,
        "actual_makespan": mission.and_then(|m| m.end),
        "executed": executed,
        "repairs": repairs.iter().map(|x| serde_json::json!({
            "mission": x.mission,
            "failure": x.failure,
            "at": x.at,
            "lost": x.lost,
            "reallocated": x.reallocated,
            "allocation": x.allocation.iter().map(|e| serde_json::json!({
                "node": e.node, "platform": e.platform, "start": e.start, "end": e.end,
            })).collect::<Vec<_>>(),
            "outcome": x.outcome,
            "reason": x.reason,
            "took_ms": x.took_ms,
        })).collect::<Vec<_>>(),
        "expansions": mission.map(|m| m.expansions.iter().map(|x| serde_json::json!({
            "node": x.node, "holds": x.holds, "iteration": x.iteration, "at": x.at,
            "asked": x.asked,
        })).collect::<Vec<_>>()).unwrap_or_default(),
        "allocated": r.allocated,
        "complete": r.complete,
        "delegations": r.delegations,
    });
    // Only a run with late actions has them (so a run without is reported as before).
    let deviations = mission.map(|m| m.deviations.as_slice()).unwrap_or(&[]);
    if let (false, Some(o)) = (deviations.is_empty(), out.as_object_mut()) {
        o.insert(
            "deviations".into(),
            deviations
                .iter()
                .map(|d| {
                    serde_json::json!({
                        "node": d.node, "platform": d.platform,
                        "planned_start": d.planned_start, "planned_end": d.planned_end,
                        "start": d.start, "end": d.end, "late_by": d.late_by(),
                        "absorbed": d.absorbed, "why": d.why,
                    })
                })
                .collect(),
        );
    }
    out
}

/// Who was delegated what, and the plan beside the execution as a text Gantt chart: per
/// platform a row of its planned elementary actions and one of what it did (each action
/// drawn with its node name's last character), time scaled to at most 80 columns.
pub fn gantt(r: &AllocationResult, tst: &Node) -> String {
    let leaves = elementary(r, tst);
    let mut platforms: Vec<&str> = Vec::new();
    for e in &r.nodes {
        if !platforms.contains(&e.platform.as_str()) {
            platforms.push(&e.platform);
        }
    }
    let executed = r
        .mission
        .as_ref()
        .map(|m| m.executed.as_slice())
        .unwrap_or(&[]);
    let horizon = r
        .nodes
        .iter()
        .map(|e| e.end)
        .chain(executed.iter().filter_map(|e| e.actual_end))
        .max()
        .unwrap_or(0)
        .max(1);
    let width = 80usize;
    let scale = (horizon as f64 / width as f64).max(1.0);
    let draw = |spans: &[(i64, i64, char)]| {
        let mut row = vec![' '; width + 1];
        for &(s, e, c) in spans {
            let a = ((s.max(0) as f64 / scale) as usize).min(width);
            let b = ((e.max(0) as f64 / scale).ceil() as usize)
                .max(a + 1)
                .min(width + 1);
            for cell in row.iter_mut().take(b).skip(a) {
                *cell = c;
            }
        }
        row.into_iter().collect::<String>()
    };
    let mut out = String::new();
    for p in &platforms {
        let mine: Vec<&str> = r
            .nodes
            .iter()
            .filter(|e| &e.platform == p)
            .map(|e| e.node.as_str())
            .collect();
        out.push_str(&format!("  {p} was delegated {}\n", mine.join(" ")));
    }
    for p in &platforms {
        let mark = |n: &str| n.chars().last().unwrap_or('#');
        let planned: Vec<(i64, i64, char)> = r
            .nodes
            .iter()
            .filter(|e| &e.platform == p && leaves.contains(&e.node.as_str()))
            .map(|e| (e.start, e.end, mark(&e.node)))
            .collect();
        let done: Vec<(i64, i64, char)> = executed
            .iter()
            .filter(|e| &e.platform == p)
            .filter_map(|e| {
                Some((
                    e.actual_start?,
                    e.actual_end.or(e.actual_start)?,
                    mark(&e.node),
                ))
            })
            .collect();
        out.push_str(&format!("  {p:>6} plan |{}|\n", draw(&planned)));
        out.push_str(&format!("  {p:>6} done |{}|\n", draw(&done)));
    }
    out
}

/// The text report: who did what, planned beside actual.
pub fn text(r: &AllocationResult) -> String {
    let mut out = String::new();
    match &r.mission {
        None => {
            out.push_str(if r.complete {
                "no allocation meets the constraints: nothing executed\n"
            } else {
                "no allocation found in time: nothing executed\n"
            });
            return out;
        }
        Some(m) => {
            if m.completed {
                out.push_str(&format!(
                    "mission {} completed at {} (planned {})\n",
                    m.id,
                    m.end.unwrap_or(0),
                    r.makespan.unwrap_or(0)
                ));
            } else {
                out.push_str(&format!(
                    "mission {} failed: {}\n",
                    m.id,
                    m.reason.as_deref().unwrap_or("no reason given")
                ));
            }
            out.push_str(
                "  node       action         platform   planned          actual           status\n",
            );
            let mut rows = m.executed.clone();
            rows.sort_by_key(|e| (e.actual_start.unwrap_or(i64::MAX), e.planned_start));
            for e in &rows {
                let actual = match (e.actual_start, e.actual_end) {
                    (Some(s), Some(t)) => format!("{s} .. {t}"),
                    (Some(s), None) => format!("{s} .. -"),
                    _ => "-".into(),
                };
                let params: Vec<String> = e
                    .parameters
                    .iter()
                    .map(|(k, v)| format!("{k} = {v}"))
                    .collect();
                out.push_str(&format!(
                    "  {:<10} {:<14} {:<10} {:<16} {:<16} {}{}{}\n",
                    e.node,
                    e.action,
                    e.platform,
                    format!("{} .. {}", e.planned_start, e.planned_end),
                    actual,
                    e.status,
                    e.reason
                        .as_ref()
                        .map(|r| format!(": {r}"))
                        .unwrap_or_default(),
                    if params.is_empty() {
                        String::new()
                    } else {
                        format!("  [{}]", params.join(", "))
                    }
                ));
            }
            for x in &m.expansions {
                let which = match x.iteration {
                    Some(k) if x.holds => format!("iteration {k} runs"),
                    Some(_) => "the loop ends".to_string(),
                    None if x.holds => "then-branch".to_string(),
                    None => "else-branch".to_string(),
                };
                out.push_str(&format!(
                    "  at {}: {}'s condition, asked of {}: {} ({which})\n",
                    x.at, x.node, x.asked, x.holds
                ));
            }
            for d in &m.deviations {
                out.push_str(&format!(
                    "  late: {} on {} ends at {}, {} after its booked {}: {}\n",
                    d.node,
                    d.platform,
                    d.end,
                    d.late_by(),
                    d.planned_end,
                    if d.absorbed {
                        format!("the delay stands ({})", d.why)
                    } else {
                        format!("refused, it fails at {} ({})", d.planned_end, d.why)
                    }
                ));
            }
            for (k, x) in m.repairs.iter().enumerate() {
                let lost = if x.lost.is_empty() {
                    String::new()
                } else {
                    format!(", {} lost", x.lost.join(" "))
                };
                out.push_str(&format!(
                    "  repair {}: after \"{}\"{lost}: {} re-allocated from {} ({}){}\n",
                    k + 1,
                    x.failure,
                    x.reallocated.join(" "),
                    x.at,
                    x.allocation
                        .iter()
                        .filter(|e| x.reallocated.contains(&e.node))
                        .map(|e| format!("{} to {}", e.node, e.platform))
                        .collect::<Vec<_>>()
                        .join(", "),
                    match (&x.outcome[..], &x.reason) {
                        (o, Some(r)) => format!(": {o}, {r}"),
                        (o, None) => format!(": {o}"),
                    }
                ));
            }
            let not_started: Vec<&str> = r
                .nodes
                .iter()
                .filter(|n| !m.executed.iter().any(|x| x.node == n.node))
                .map(|n| n.node.as_str())
                .collect();
            if !m.completed && !not_started.is_empty() {
                out.push_str(&format!(
                    "  not done (never started, or composite): {}\n",
                    not_started.join(" ")
                ));
            }
        }
    }
    out
}

/// Prints the execution as it unfolds on `p`: each `start-node` (who starts which node on
/// which platform, at which virtual time) and, as each sub-TST's end or failure comes back,
/// every elementary node it reports for the first time, planned beside actual. Read from
/// the messages as they are routed (an observer: nothing is kept); against the wall clock
/// (`--realtime`) the lines come as the actions end. A closed pipe is ignored.
pub fn follow(p: &Platform) {
    use std::io::Write;
    let seen = std::sync::Mutex::new(std::collections::HashSet::<String>::new());
    let started = std::sync::atomic::AtomicBool::new(false);
    p.observe(move |m| {
        let Some(text) = m.content.as_deref() else {
            return;
        };
        let mut lines = Vec::new();
        if m.ontology.as_deref() != Some(rade_ontology::execution::EXECUTION_ONTOLOGY) {
            return;
        }
        // Each start travels to the platform's interface and on to its execution agent:
        // the first hop is the one to print.
        let to_interface = m.receivers.first().is_some_and(|r| {
            r.name
                .split('@')
                .next()
                .is_some_and(|n| n.ends_with("-interface"))
        });
        if m.performative == rade_acl::Performative::Request && text.contains("(start-node") {
            if !to_interface {
                return;
            }
            let Ok(terms) = rade_acl::content::terms(text) else {
                return;
            };
            let act = terms
                .first()
                .and_then(|t| t.as_list())
                .and_then(|l| l.last())
                .and_then(|a| {
                    a.frame().map(|f| {
                        (
                            f.slot("node").and_then(|x| x.as_text()).map(str::to_string),
                            f.slot("at").and_then(|x| x.as_text()).map(str::to_string),
                        )
                    })
                });
            if let Some((Some(node), Some(at))) = act {
                let to = m
                    .receivers
                    .first()
                    .and_then(|r| rade_ontology::names::platform_of(&r.name))
                    .unwrap_or("?");
                let from =
                    rade_ontology::names::platform_of(m.sender_name()).unwrap_or("the operator");
                lines.push(format!("  at {at}: {from} starts {node} on {to}"));
            }
        } else if let Ok((node, outcome, executed)) = rade_ontology::execution::read_outcome(text) {
            let Ok(mut seen) = seen.lock() else {
                return;
            };
            for e in executed {
                if !seen.insert(format!("{}:{}:{:?}", e.node, e.status, e.actual_start)) {
                    continue;
                }
                let actual = match (e.actual_start, e.actual_end) {
                    (Some(s), Some(t)) => format!("{s} .. {t}"),
                    (Some(s), None) => format!("{s} .. -"),
                    _ => "-".into(),
                };
                lines.push(format!(
                    "  {} ({}) on {}: {actual}, planned {} .. {}, {}",
                    e.node, e.action, e.platform, e.planned_start, e.planned_end, e.status
                ));
            }
            if let Err(why) = outcome {
                if seen.insert(format!("{node} failed: {why}")) {
                    lines.push(format!("  {node} failed: {why}"));
                }
            }
        }
        if lines.is_empty() {
            return;
        }
        let mut out = std::io::stdout().lock();
        if !started.swap(true, std::sync::atomic::Ordering::Relaxed) {
            let _ = writeln!(out, "execution as it unfolds:");
        }
        for l in lines {
            let _ = writeln!(out, "{l}");
        }
    });
}
