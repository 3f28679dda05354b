//! `rade allocate`: AllocateTST on a carrier benchmark instance, printed as a text Gantt
//! chart or as the benchmark's allocation report.

use std::collections::{BTreeMap, HashMap};
use std::time::{Duration, Instant};

use std::sync::Arc;

use rade_agents::delegation::allocated_of;
use rade_agents::team::MessageCounts;
use rade_allocate::{
    improve_by_windows, tightest, Counters, Outcome, PlatformModel, Search, Settings, Windows,
};
use rade_ontology::{AllocateRequest, AllocationResult};
use rade_platforms::carrier::{job_index, Elementary, Instance, Model};
use serde_json::json;

/// What the command computed.
#[derive(Debug)]
pub struct Run {
    pub instance: Instance,
    pub outcome: Outcome,
    pub tightest_proven: Option<bool>,
    pub counters: Counters,
    pub elapsed: Duration,
    /// With agents: what they exchanged.
    pub agents: Option<AgentStats>,
    /// A tightest search alone: seconds from the start to each improving allocation, and
    /// its makespan.
    pub improvements: Vec<(f64, i64)>,
}

/// What the agents of a run exchanged and did.
#[derive(Debug, Clone)]
pub struct AgentStats {
    pub messages: MessageCounts,
    /// With `--distributed`: every process of the run.
    pub processes: Vec<crate::distributed::ProcessInfo>,
    pub lookups: u64,
    pub delegations: u64,
    /// Allocations offered and not taken (refused, not approved, unanswered).
    pub refused: u64,
    /// The request's `:attempts` cap stopped the job.
    pub capped: bool,
    pub discsp_checks: u64,
    /// Allocations the DisCSP check rejected (the platforms' own constraints said no).
    pub check_rejections: u64,
    /// The platforms' own constraints moved the allocation's schedule later.
    pub rescheduled: bool,
    pub awcs_invocations: u64,
    pub awcs: bool,
    pub cached_bids: u64,
    /// The search was distributed by who is in charge.
    pub in_charge: bool,
    /// The values the platforms gave each node's free parameters when they booked it.
    pub parameters: Vec<(String, Vec<(String, String)>)>,
}

/// What `rade allocate` asks for besides the search settings.
#[derive(Debug, Clone, Copy)]
pub struct Plan {
    /// Tighten the bound until a search proves none is tighter.
    pub tightest: bool,
    /// Run every auction strategy and keep the best allocation.
    pub portfolio: bool,
    /// Without a bound or `tightest`: after the portfolio, search neighbourhoods of the best
    /// allocation for at most this long and keep what it finds (an anytime improvement;
    /// zero: none).
    pub improve: Duration,
    /// By agents: when the platforms' DisCSP nodes check the network.
    pub discsp: rade_ontology::DisCspMode,
    /// By agents: the DisCSP nodes run AWCS instead of bounds propagation.
    pub awcs: bool,
    /// By agents: distribute the search by who is in charge of each subtree (the default),
    /// or let the operator's delegator search the whole TST.
    pub in_charge: bool,
    /// By agents: what each platform publishes in the DF, its whole specification or its
    /// capabilities only (its resource constraints then stay on it, thesis 6.3.2 and 7.7).
    pub publish: rade_agents::resource::Publish,
}

/// The outcome of a search, whether the tightest was proven, the counters, (with agents)
/// what they exchanged, and (a tightest search alone) when each improving allocation was
/// found and its makespan.
pub type Found = (
    Outcome,
    Option<bool>,
    Counters,
    Option<AgentStats>,
    Vec<(Instant, i64)>,
);

/// AllocateTST run by agents, every platform's four and an operator station, on one agent
/// platform: the operator's delegation agent is asked by ACL and allocates with DF lookups,
/// auctions and the Delegation Protocol (see `rade_agents::delegation`). `model` is where
/// each platform's own agents read its specification; the delegation agents know the
/// others only from the DF, through `knowledge`.
pub fn search_with_agents<M: PlatformModel + 'static>(
    model: Arc<M>,
    knowledge: Arc<dyn rade_tst::TeamKnowledge>,
    tst: &rade_tst::Node,
    settings: Settings,
    plan: Plan,
    distributed: Option<&crate::distributed::DistributedTeam>,
    threads: usize,
) -> anyhow::Result<Found> {
    let (find_tightest, use_portfolio) = (plan.tightest, plan.portfolio);
    use rade_acl::protocol::Timeouts;
    use rade_runtime::{Platform, PlatformConfig};
    let mut req = AllocateRequest::new(rade_tst::print(tst));
    req.strategy = (!use_portfolio).then_some(settings.strategy);
    req.backtracking = settings.backtracking;
    req.bound = settings.bound;
    req.tightest = find_tightest;
    req.time_limit = settings.time_limit;
    req.lookahead = settings.lookahead;
    req.steer = settings.steer;
    req.prune = settings.prune;
    req.improve = plan.improve;
    req.discsp = plan.discsp;
    req.awcs = plan.awcs;
    req.in_charge = plan.in_charge;
    let system = actix::System::new();
    system.block_on(async move {
        // The allocation request waits for the whole search.
        let timeouts = Timeouts {
            result: settings.time_limit + Duration::from_secs(60),
            ..Timeouts::default()
        };
        let p = Platform::start(
            PlatformConfig::named("rade")
                .with_timeouts(timeouts)
                .with_arbiters(threads),
        );
        let counter = rade_agents::team::MessageCounter::attach(&p);
        let mut cluster = None;
        let outcome = async {
            rade_df::start(&p).map_err(|e| anyhow::anyhow!("the DF: {e}"))?;
            let op = match distributed {
                None if threads > 1 => {
                    crate::distributed::spawn_team_in_order(
                        &p,
                        model.clone(),
                        knowledge,
                        None,
                        plan.publish,
                    )
                    .await
                }
                None => rade_agents::team::spawn_team_publishing(
                    &p,
                    model.clone(),
                    knowledge,
                    |_| rade_agents::interface::approve_all(),
                    |_| plan.publish,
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
            crate::distributed::wait_for_registrations(&p, model.platforms()).await?;
            let r = ask_operator(&p, &op, &req, timeouts.result + Duration::from_secs(5)).await?;
            crate::distributed::settle(&p).await;
            let mut processes = Vec::new();
            let mut remote = MessageCounts::default();
            if let Some(c) = cluster.as_mut() {
                let tally = c.counts(&p, Duration::from_secs(10)).await;
                remote = tally.counts;
                let main = counter.lock().map(|c| c.counts).ok();
                processes = c.processes_counted(main, Some(&tally));
            }
            let outcome = if r.allocated {
                Outcome::Allocated {
                    nodes: allocated_of(&*model, &r.nodes),
                    makespan: r.makespan.unwrap_or(0),
                }
            } else if r.complete {
                Outcome::Infeasible
            } else {
                Outcome::Stopped
            };
            let mut messages = counter.lock().map(|c| c.counts).unwrap_or_default();
            messages += remote;
            let stats = AgentStats {
                messages,
                processes,
                lookups: r.lookups,
                delegations: r.delegations,
                refused: r.refused,
                capped: r.capped,
                discsp_checks: r.discsp_checks,
                check_rejections: r.check_rejections,
                rescheduled: r.rescheduled,
                awcs_invocations: r.awcs_invocations,
                awcs: plan.awcs,
                cached_bids: r.cached_bids,
                in_charge: plan.in_charge,
                parameters: r
                    .nodes
                    .iter()
                    .filter(|e| !e.parameters.is_empty())
                    .map(|e| (e.node.clone(), e.parameters.clone()))
                    .collect(),
            };
            Ok((
                outcome,
                r.tightest_proven,
                r.counters,
                Some(stats),
                Vec::new(),
            ))
        }
        .await;
        // Waited for, so that an agent started just before an early error still runs its
        // setup and takedown while the runtime does (not as it is torn down).
        let _ = p.shutdown_and_wait(Duration::from_secs(2)).await;
        outcome
    })
}

/// Asks the operator's delegation agent `op` for `req` (waiting at most `wait`) and reads
/// its answer.
pub(crate) async fn ask_operator(
    p: &rade_runtime::Platform,
    op: &rade_acl::AgentId,
    req: &AllocateRequest,
    wait: Duration,
) -> anyhow::Result<AllocationResult> {
    let msg = rade_ontology::resource::request(op, req.to_act());
    let answer = p
        .request(msg, wait)
        .await
        .map_err(|e| anyhow::anyhow!("the operator's delegation agent: {e}"))?;
    if answer.performative != rade_acl::Performative::Inform {
        anyhow::bail!(
            "the operator's delegation agent answered {}: {}",
            answer.performative,
            answer.content.unwrap_or_default()
        );
    }
    AllocationResult::read(answer.content.as_deref().unwrap_or(""))
        .map_err(|e| anyhow::anyhow!("the allocation result: {e}"))
}

/// AllocateTST on any platform model: one search, the portfolio, or the tightest search
/// (starting from the portfolio's allocation when `use_portfolio`). A TST refuted by its
/// structure and constraints before any search is `Infeasible`. Returns the outcome,
/// whether the tightest was proven (with `find_tightest`), and the work counters.
pub fn search<M: rade_allocate::PlatformModel>(
    model: &M,
    tst: &rade_tst::Node,
    settings: Settings,
    plan: Plan,
) -> anyhow::Result<Found> {
    let (find_tightest, use_portfolio) = (plan.tightest, plan.portfolio);
    use rade_allocate::{portfolio, tightest_from, AuctionStrategy, SearchError};
    let refuted = |e: SearchError| match e {
        SearchError::Structure(_) => Ok((
            Outcome::Infeasible,
            if find_tightest { Some(true) } else { None },
            Counters::default(),
            None,
            Vec::new(),
        )),
        other => Err(anyhow::anyhow!("{other}")),
    };
    if find_tightest {
        let t = if use_portfolio {
            let initial = match portfolio(model, tst, settings) {
                Ok(i) => i,
                Err(e) => return refuted(e),
            };
            // Tighten with the cheap team-aware order.
            let tighten = Settings {
                strategy: AuctionStrategy::Makespan,
                ..settings
            };
            tightest_from(model, tst, tighten, Some((initial.0, initial.1)))
        } else {
            tightest(model, tst, settings)
        };
        return match t {
            Ok(t) => Ok((t.best, Some(t.proven), t.counters, None, t.improvements)),
            Err(e) => refuted(e),
        };
    }
    if use_portfolio {
        let (o, c, _) = match portfolio(model, tst, settings) {
            Ok(x) => x,
            Err(e) => return refuted(e),
        };
        if settings.bound.is_some() || plan.improve.is_zero() {
            return Ok((o, None, c, None, Vec::new()));
        }
        // Anytime improvement: search neighbourhoods of the portfolio's allocation, briefly.
        let mut c = c;
        return match improve_by_windows(
            model,
            tst,
            settings,
            o,
            plan.improve,
            Windows::default(),
            &mut c,
        ) {
            Ok(o) => Ok((o, None, c, None, Vec::new())),
            Err(e) => refuted(e),
        };
    }
    match Search::new(model, tst, settings) {
        Ok(mut s) => {
            let o = s.run();
            Ok((o, None, s.counters, None, Vec::new()))
        }
        Err(e) => refuted(e),
    }
}

/// One search with its steps recorded (`rade allocate --explain`).
pub fn explain<M: PlatformModel>(
    model: &M,
    tst: &rade_tst::Node,
    settings: Settings,
) -> anyhow::Result<(Outcome, Vec<rade_allocate::Event>)> {
    use rade_allocate::SearchError;
    match Search::new(model, tst, settings) {
        Ok(mut s) => {
            s.record();
            let o = s.run();
            Ok((o, s.events().to_vec()))
        }
        Err(SearchError::Structure(_)) => Ok((Outcome::Infeasible, Vec::new())),
        Err(e) => Err(anyhow::anyhow!("{e}")),
    }
}

/// Runs AllocateTST (or the tightest search) on an instance, by agents or (`central`) in
/// this thread alone. The instance's own bound applies unless `settings` has one.
pub fn run(
    instance: Instance,
    mut settings: Settings,
    plan: Plan,
    central: bool,
    spread: &crate::distributed::Spread,
) -> anyhow::Result<Run> {
    let distributed = spread.distributed.as_ref();
    let started = Instant::now();
    settings.bound = settings.bound.or(instance.bound);
    // The limit covers the whole run: what reading the instance took is spent.
    settings.time_limit = crate::time_left(settings.time_limit);
    let tst = instance.tst();
    let (outcome, tightest_proven, counters, agents, improvements) = if central {
        search(&Model::new(&instance), &tst, settings, plan)?
    } else {
        let team = distributed.map(|how| crate::distributed::DistributedTeam {
            how: how.clone(),
            source: crate::distributed::TeamSource::Carrier(instance.clone()),
            faults: Vec::new(),
            publish: plan.publish,
            owners: Vec::new(),
        });
        search_with_agents(
            Arc::new(Model::owned(instance.clone())),
            Arc::new(rade_platforms::told::CarrierKnowledge::new(&instance)),
            &tst,
            settings,
            plan,
            team.as_ref(),
            spread.threads,
        )?
    };
    Ok(Run {
        instance,
        outcome,
        tightest_proven,
        counters,
        elapsed: started.elapsed(),
        agents,
        improvements: improvements
            .into_iter()
            .map(|(at, mk)| (at.saturating_duration_since(started).as_secs_f64(), mk))
            .collect(),
    })
}

fn agents_json(a: &Option<AgentStats>) -> (serde_json::Value, serde_json::Value) {
    match a {
        None => (serde_json::Value::Null, serde_json::Value::Null),
        Some(a) => (
            json!({
                "auction": a.messages.auction,
                "delegation": a.messages.delegation,
                "constraint": a.messages.constraint,
                "discsp_nodes": a.messages.discsp_nodes,
                "lookup": a.messages.lookup,
                "local": a.messages.local,
            }),
            json!({
                "capability_lookups": a.lookups,
                "delegations": a.delegations,
                "refused_allocations": a.refused,
                "attempts_cap_reached": a.capped,
                "discsp_checks": a.discsp_checks,
                "discsp_rejections": a.check_rejections,
                "rescheduled_by_platforms": a.rescheduled,
                "discsp_strategy": if a.awcs { "awcs" } else { "bounds" },
                "search": if a.in_charge { "in-charge" } else { "delegator" },
                "bids_from_memory": a.cached_bids,
            }),
        ),
    }
}

/// Each carrier leaf's pattern and box index (as the allocation report gives them), by node.
pub fn pattern_indices(
    inst: &rade_platforms::carrier::Instance,
) -> std::collections::HashMap<String, (usize, usize)> {
    let jobs = inst.jobs();
    inst.tst()
        .walk()
        .into_iter()
        .filter(|n| n.is_leaf())
        .filter_map(|n| {
            let job = jobs.get(job_index(n)?)?;
            Some((n.name.clone(), (job.pattern, job.index)))
        })
        .collect()
}

/// The elementary actions of an allocation, in depth-first order.
pub fn elementary(run: &Run) -> Vec<Elementary> {
    let Outcome::Allocated { nodes, .. } = &run.outcome else {
        return Vec::new();
    };
    let tst = run.instance.tst();
    let jobs = run.instance.jobs();
    tst.walk()
        .into_iter()
        .filter(|n| n.is_leaf())
        .filter_map(|leaf| {
            let a = nodes.iter().find(|a| a.node == leaf.name)?;
            let job = &jobs[job_index(leaf)?];
            Some(Elementary {
                action: job.action,
                pattern: job.pattern,
                index: job.index,
                platform: run.instance.platforms[a.platform].id.clone(),
                start: a.start,
                end: a.end,
            })
        })
        .collect()
}

/// The allocation report of the benchmark README.
pub fn report(run: &Run) -> serde_json::Value {
    let (messages, agents) = agents_json(&run.agents);
    let mut v = json!({
        "instance": run.instance.name,
        "allocated": matches!(run.outcome, Outcome::Allocated { .. }),
        "complete_search": !matches!(run.outcome, Outcome::Stopped),
        // Between different platforms (section 7.1), plus DF lookups and messages inside a
        // platform; null when the search ran without agents (--central).
        "messages": messages,
        // Distributed checks that ran AWCS (by default they run bounds propagation: see
        // "agents").
        "awcs_invocations": run.agents.as_ref().map(|a| a.awcs_invocations).unwrap_or(0),
        "local_csp_invocations": run.counters.checks,
        "agents": agents,
        "search": { "auctions": run.counters.auctions, "tries": run.counters.tries, "undos": run.counters.undos, "backjumps": run.counters.backjumps, "energy_cuts": run.counters.energy_cuts, "dominance_cuts": run.counters.dominance_cuts, "subtree_delegations": run.counters.subtree_delegations, "activations": run.counters.activations, "failure_point_activations": run.counters.failure_point_activations, "downward_searches": run.counters.downward_searches, "seconds": run.elapsed.as_secs_f64() },
    });
    if let Outcome::Allocated { makespan, .. } = &run.outcome {
        v["expected_execution_time"] = json!(makespan);
        v["elementary"] = json!(elementary(run));
    }
    if let Some(p) = run.tightest_proven {
        v["tightest_proven"] = json!(p);
    }
    if let Some(a) = run.agents.as_ref().filter(|a| !a.processes.is_empty()) {
        v["processes"] = json!(a.processes);
    }
    if !run.improvements.is_empty() {
        v["improvements"] = run
            .improvements
            .iter()
            .map(|(s, mk)| json!({"seconds": s, "expected_execution_time": mk}))
            .collect();
    }
    if let Some(kb) = peak_rss_kb() {
        // The whole process's, so one run per process measures one run (`rade study`).
        v["peak_rss_kb"] = json!(kb);
    }
    v
}

/// This process's peak resident memory in KiB (Linux: `VmHWM` of /proc/self/status; `None`
/// elsewhere).
pub fn peak_rss_kb() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
}

/// The lines under a Gantt chart's title that say what the agents exchanged, and how the
/// search was distributed.
fn agents_line(m: &MessageCounts, a: &AgentStats, c: &Counters) -> String {
    let mut out = format!(
        "  by agents: {} messages between platforms (auction {}, delegation {}, constraint {}, of which {} between DisCSP nodes), {} with the DF, {} inside platforms\n",
        m.between_platforms(),
        m.auction,
        m.delegation,
        m.constraint,
        m.discsp_nodes,
        m.lookup,
        m.local
    );
    if a.refused > 0 {
        out.push_str(&format!(
            "  delegation: {} consistent allocations were offered and not taken{}\n",
            a.refused,
            if a.capped {
                "; the request's :attempts cap stopped there"
            } else {
                ""
            }
        ));
    }
    if a.in_charge {
        out.push_str(&format!(
            "  in charge: {} subtree searches asked of the platforms allocated their roots, {} activations\n",
            c.subtree_delegations, c.activations
        ));
        if c.failure_point_activations + c.downward_searches > 0 {
            out.push_str(&format!(
                "  backjumping protocol (section 5.4.9): {} failure point activations, {} downward searches\n",
                c.failure_point_activations, c.downward_searches
            ));
        }
    }
    out
}

/// A text Gantt chart: one row per platform, one letter per job (L load, F fly, U unload,
/// lower case for odd patterns), time scaled to at most 100 columns.
/// With `--tightest`: whether the allocation shown is proven the tightest.
fn proof_note(proven: Option<bool>) -> &'static str {
    match proven {
        Some(true) => ", proven the tightest",
        Some(false) => ", the tightest found but not proven (the time limit stopped the proof)",
        None => "",
    }
}

pub fn gantt(run: &Run) -> String {
    let Outcome::Allocated { makespan, .. } = &run.outcome else {
        return match run.outcome {
            Outcome::Infeasible => format!("{}: no allocation meets the constraints (complete search)\n", run.instance.name),
            _ => format!("{}: the time limit stopped the search before it found an allocation or proved there is none\n", run.instance.name),
        };
    };
    let el = elementary(run);
    let width = 100usize;
    let scale = (*makespan as f64 / width as f64).max(1.0);
    let mut out = format!(
        "{}: expected execution time {makespan} ({} elementary actions){}\n",
        run.instance.name,
        el.len(),
        proof_note(run.tightest_proven)
    );
    if let Some(a) = &run.agents {
        out.push_str(&agents_line(&a.messages, a, &run.counters));
    }
    for p in &run.instance.platforms {
        let mut row = vec![' '; width + 1];
        for e in el.iter().filter(|e| e.platform == p.id) {
            let c = match (e.action, e.pattern % 2) {
                (rade_platforms::carrier::Action::LoadBox, 0) => 'L',
                (rade_platforms::carrier::Action::LoadBox, _) => 'l',
                (rade_platforms::carrier::Action::FlyCarrier, 0) => 'F',
                (rade_platforms::carrier::Action::FlyCarrier, _) => 'f',
                (rade_platforms::carrier::Action::UnloadBox, 0) => 'U',
                (rade_platforms::carrier::Action::UnloadBox, _) => 'u',
            };
            let a = (e.start as f64 / scale) as usize;
            let b = ((e.end as f64 / scale).ceil() as usize)
                .max(a + 1)
                .min(width + 1);
            for cell in row.iter_mut().take(b).skip(a) {
                *cell = c;
            }
        }
        out.push_str(&format!(
            "{:>4} |{}|\n",
            p.id,
            row.iter().collect::<String>()
        ));
    }
    out.push_str(&format!("     0{:>width$}\n", makespan, width = width));
    for e in &el {
        out.push_str(&format!(
            "  {:<12} pattern {:>3} box {} on {:<4} {:>6} .. {:<6}\n",
            e.action.name(),
            e.pattern,
            e.index,
            e.platform,
            e.start,
            e.end
        ));
    }
    out
}

/// Runs AllocateTST (or the tightest search) on a loaded scenario: the outcome, whether the
/// tightest was proven (with `find_tightest`), the counters and the time taken.
pub fn run_scenario(
    loaded: &rade_platforms::scenario::Loaded,
    mut settings: Settings,
    plan: Plan,
    central: bool,
    threads: usize,
) -> anyhow::Result<ScenarioRun> {
    let started = Instant::now();
    // The limit covers the whole run: what reading the scenario took is spent.
    settings.time_limit = crate::time_left(settings.time_limit);
    let (o, proven, c, a, _) = if central {
        search(loaded, &loaded.tst, settings, plan)?
    } else {
        search_with_agents(
            Arc::new(loaded.clone()),
            Arc::new(rade_platforms::told::ScenarioKnowledge::new(loaded)),
            &loaded.tst,
            settings,
            plan,
            None,
            threads,
        )?
    };
    Ok((o, proven, c, started.elapsed(), a))
}

/// A scenario run: outcome, tightest proven, counters, time, what the agents exchanged.
pub type ScenarioRun = (
    Outcome,
    Option<bool>,
    Counters,
    Duration,
    Option<AgentStats>,
);

/// The report of a scenario run.
pub fn scenario_report(
    loaded: &rade_platforms::scenario::Loaded,
    run: &ScenarioRun,
) -> serde_json::Value {
    let (o, proven, c, t, a) = run;
    let (messages, agents) = agents_json(a);
    let mut v = json!({
        "scenario": loaded.scenario.name,
        "allocated": matches!(o, Outcome::Allocated { .. }),
        "complete_search": !matches!(o, Outcome::Stopped),
        "messages": messages,
        "agents": agents,
        "local_csp_invocations": c.checks,
        "search": { "auctions": c.auctions, "tries": c.tries, "undos": c.undos, "backjumps": c.backjumps, "energy_cuts": c.energy_cuts, "dominance_cuts": c.dominance_cuts, "subtree_delegations": c.subtree_delegations, "activations": c.activations, "failure_point_activations": c.failure_point_activations, "downward_searches": c.downward_searches, "seconds": t.as_secs_f64() },
    });
    if let Outcome::Allocated { nodes, makespan } = o {
        let parameters = scenario_parameters(loaded, nodes, a);
        v["expected_execution_time"] = json!(makespan);
        v["nodes"] = json!(nodes
            .iter()
            .map(|n| {
                let mut e = json!({ "node": n.node, "platform": loaded.scenario.platforms[n.platform].id, "start": n.start, "end": n.end });
                if let Some(p) = parameters.get(&n.node) {
                    e["parameters"] = json!(p.iter().cloned().collect::<BTreeMap<_, _>>());
                }
                e
            })
            .collect::<Vec<_>>());
        v["allocated_tst"] = json!(allocated_tst(loaded, nodes, &parameters));
    }
    if let Some(p) = proven {
        v["tightest_proven"] = json!(p);
    }
    v
}

/// The values of each node's free parameters in an allocation of a scenario: as the
/// platforms stated them when they booked it (by agents), or as the platforms' models give
/// them for the allocated intervals (alone), which is the same computation.
pub fn scenario_parameters(
    loaded: &rade_platforms::scenario::Loaded,
    nodes: &[rade_allocate::Allocated],
    agents: &Option<AgentStats>,
) -> HashMap<String, Vec<(String, String)>> {
    if let Some(a) = agents {
        return a.parameters.iter().cloned().collect();
    }
    let by_name: HashMap<&str, &rade_tst::Node> = loaded
        .tst
        .walk()
        .into_iter()
        .map(|n| (n.name.as_str(), n))
        .collect();
    let mut out = HashMap::new();
    for p in 0..loaded.scenario.platforms.len() {
        let mut mine: Vec<&rade_allocate::Allocated> = nodes
            .iter()
            .filter(|n| {
                n.platform == p && by_name.get(n.node.as_str()).is_some_and(|x| x.is_leaf())
            })
            .collect();
        mine.sort_by_key(|n| (n.start, n.end));
        let mut history: Vec<&rade_tst::Node> = Vec::new();
        for a in mine {
            let node = by_name[a.node.as_str()];
            let values = loaded.parameters(p, &history, node, a.end - a.start);
            if !values.is_empty() {
                out.insert(a.node.clone(), values);
            }
            if loaded.exclusive(node) {
                history.push(node);
            }
        }
    }
    out
}

/// The allocated TST of a scenario run: every node's platform (`N.P = P`) and its
/// parameters' values (`scan(TS2, TE2, 8, Section1)` for `Speed2 = 8`) written into it, in
/// the text syntax.
pub fn allocated_tst(
    loaded: &rade_platforms::scenario::Loaded,
    nodes: &[rade_allocate::Allocated],
    parameters: &HashMap<String, Vec<(String, String)>>,
) -> String {
    let mut tst = loaded.tst.clone();
    for a in nodes {
        if let Some(n) = tst.find_mut(&a.node) {
            n.platform = Some(loaded.scenario.platforms[a.platform].id.clone());
            // Each parameter's value replaces its variable among the action's arguments.
            if let rade_tst::Task::Action { args, .. } = &mut n.task {
                for (var, value) in parameters.get(&a.node).into_iter().flatten() {
                    for arg in args.iter_mut() {
                        if matches!(arg, rade_tst::Arg::Name(x) if x == var) {
                            *arg = match value.parse::<i64>() {
                                Ok(v) => rade_tst::Arg::Num(v),
                                Err(_) => rade_tst::Arg::Str(value.clone()),
                            };
                        }
                    }
                }
            }
        }
    }
    rade_tst::print(&tst)
}

/// A text Gantt chart of a scenario run: one row per platform, the elementary actions as
/// bars labelled with the first letter of their node name.
pub fn scenario_gantt(loaded: &rade_platforms::scenario::Loaded, run: &ScenarioRun) -> String {
    let Outcome::Allocated { nodes, makespan } = &run.0 else {
        return match run.0 {
            Outcome::Infeasible => format!(
                "{}: no allocation meets the constraints (complete search)\n",
                loaded.scenario.name
            ),
            _ => format!(
                "{}: the time limit stopped the search before it decided\n",
                loaded.scenario.name
            ),
        };
    };
    let width = 80usize;
    let scale = (*makespan as f64 / width as f64).max(1.0);
    let leaves: Vec<&rade_allocate::Allocated> = nodes
        .iter()
        .filter(|n| loaded.tst.find(&n.node).is_some_and(|x| x.is_leaf()))
        .collect();
    let mut out = format!(
        "{}: expected execution time {makespan}{}\n",
        loaded.scenario.name,
        proof_note(run.1)
    );
    if let Some(a) = &run.4 {
        out.push_str(&agents_line(&a.messages, a, &run.2));
    }
    for (p, spec) in loaded.scenario.platforms.iter().enumerate() {
        let mut row = vec![' '; width + 1];
        for n in leaves.iter().filter(|n| n.platform == p) {
            let c = n.node.chars().last().unwrap_or('#');
            let a = (n.start as f64 / scale) as usize;
            let b = ((n.end as f64 / scale).ceil() as usize)
                .max(a + 1)
                .min(width + 1);
            for cell in row.iter_mut().take(b).skip(a) {
                *cell = c;
            }
        }
        out.push_str(&format!(
            "{:>6} |{}|\n",
            spec.id,
            row.iter().collect::<String>()
        ));
    }
    let parameters = scenario_parameters(loaded, nodes, &run.4);
    for n in nodes {
        let values: Vec<String> = parameters
            .get(&n.node)
            .into_iter()
            .flatten()
            .map(|(k, v)| format!("{k} = {v}"))
            .collect();
        let line = format!(
            "  {:<10} on {:<6} {:>6} .. {:<6} {}",
            n.node,
            loaded.scenario.platforms[n.platform].id,
            n.start,
            n.end,
            values.join(", ")
        );
        out.push_str(line.trim_end());
        out.push('\n');
    }
    out
}
