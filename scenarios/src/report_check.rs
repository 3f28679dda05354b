//! `rade report check`: an executed mission's JSON report (`rade execute --json`, a mission
//! binary's) re-validated independently of the agents that produced it, a carrier
//! instance's by the benchmark's rules ([`check_executed`]) and a scenario's by its platform
//! models ([`check_scenario_executed`]), each with the run's slowdowns.

/// Re-validates an executed carrier mission's JSON report (`rade execute --json`, a
/// mission binary's) against `inst` and the run's `faults`
/// ([`rade_platforms::checks::check_execution`]): the broken rules, empty if none. The
/// report's elementary nodes that were done are checked; `Err` if it is not such a report.
pub fn check_executed(
    inst: &rade_platforms::carrier::Instance,
    report: &serde_json::Value,
    bound: Option<i64>,
    faults: &[rade_platforms::legacy::Fault],
) -> Result<Vec<String>, String> {
    use rade_platforms::checks::Done;
    let jobs = inst.jobs();
    let records = records(report)?;
    let mut done = Vec::new();
    for &(k, e) in &records.done {
        let field = |f: &str| int_field(k, e, f);
        let (pattern, index) = (field("pattern")?, field("index")?);
        let action = e["action"]
            .as_str()
            .ok_or_else(|| format!("executed[{k}]: no \"action\""))?;
        let job = jobs
            .iter()
            .position(|j| {
                j.action.name() == action && j.pattern as i64 == pattern && j.index as i64 == index
            })
            .ok_or_else(|| {
                format!("executed[{k}]: {action} {pattern} {index} is not in the instance")
            })?;
        let platform = e["platform"].as_str().unwrap_or("");
        let platform = inst
            .platforms
            .iter()
            .position(|p| p.id == platform)
            .ok_or_else(|| format!("executed[{k}]: no platform {platform:?} in the instance"))?;
        done.push(Done {
            job,
            platform,
            start: field("actual_start")?,
            end: field("actual_end")?,
        });
    }
    let slow = |action: &str| slowdown(faults, action);
    let mut errors = records.errors;
    errors.extend(rade_platforms::checks::check_execution(inst, &done, &slow));
    let named: Vec<(usize, &str, &str, i64)> = records
        .done
        .iter()
        .zip(&done)
        .map(|(&(k, e), d)| {
            (
                k,
                e["node"].as_str().unwrap_or("?"),
                inst.platforms[d.platform].id.as_str(),
                d.end,
            )
        })
        .collect();
    errors.extend(run_errors(report, &named, bound, faults));
    if records.completed {
        for j in rade_platforms::checks::missing_jobs(inst, &done) {
            let job = &jobs[j];
            errors.push(format!(
                "the mission is reported completed, but {} {} {} was not done",
                job.action.name(),
                job.pattern,
                job.index
            ));
        }
        errors.extend(makespan_errors(report, done.iter().map(|d| d.end)));
    }
    Ok(errors)
}

/// The statuses a report's records have: a node done, one that failed, one never started.
const STATUSES: [&str; 3] = ["done", "failed", "not-started"];

/// The outcomes a report's `"mission"` has.
const MISSIONS: [&str; 3] = ["completed", "failed", "not-allocated"];

/// What a report says as a whole: whether the mission completed, its records whose
/// status is done (with their index in `"executed"`), and each rule its shape breaks
/// (a status or outcome that is not exactly one of rade's, a record that is not an object).
struct Records<'r> {
    completed: bool,
    done: Vec<(usize, &'r serde_json::Value)>,
    errors: Vec<String>,
}

/// Reads a report's `"mission"` and `"executed"` list; `Err` if it has no such list or no
/// outcome at all.
fn records(report: &serde_json::Value) -> Result<Records<'_>, String> {
    let executed = report["executed"]
        .as_array()
        .ok_or("the report has no \"executed\" list")?;
    let mission = report["mission"]
        .as_str()
        .ok_or("the report has no \"mission\" outcome")?;
    let mut errors = Vec::new();
    if !MISSIONS.contains(&mission) {
        errors.push(format!(
            "mission {mission:?} is not one of {}",
            MISSIONS.join(", ")
        ));
    }
    let mut done = Vec::new();
    for (k, e) in executed.iter().enumerate() {
        match e["status"].as_str() {
            Some("done") => done.push((k, e)),
            Some(s) if STATUSES.contains(&s) => {}
            Some(s) => errors.push(format!(
                "executed[{k}]: status {s:?} is not one of {}",
                STATUSES.join(", ")
            )),
            None => errors.push(format!("executed[{k}]: no \"status\"")),
        }
    }
    Ok(Records {
        completed: mission == "completed",
        done,
        errors,
    })
}

/// The rules on a report's records that hold for any mission: a record's `"repair"` names
/// one of the report's repairs whose allocation has its node (0: the first allocation);
/// what the first allocation did ends within the mission's `bound` (a repair allocates what
/// is left without it: the bound was the first allocation's target, see rade-agents'
/// `delegation/repair.rs`); and a platform lost at `T` (`lose:P@T`) did nothing that ended
/// after `T`. `done` gives each done record's index, node, platform and end.
fn run_errors(
    report: &serde_json::Value,
    done: &[(usize, &str, &str, i64)],
    bound: Option<i64>,
    faults: &[rade_platforms::legacy::Fault],
) -> Vec<String> {
    let executed = report["executed"].as_array();
    let repairs = report["repairs"].as_array();
    let mut errors = Vec::new();
    for &(k, node, platform, end) in done {
        let repair = executed.and_then(|x| x[k]["repair"].as_u64());
        match repair {
            None => errors.push(format!("executed[{k}]: no \"repair\" index")),
            Some(0) => {
                if let Some(b) = bound.filter(|&b| end > b) {
                    errors.push(format!(
                        "{node} ended at {end}, after the mission's bound {b}"
                    ));
                }
            }
            Some(r) => {
                let fix = usize::try_from(r - 1)
                    .ok()
                    .and_then(|i| repairs.and_then(|x| x.get(i)));
                let listed = fix
                    .and_then(|f| f["allocation"].as_array())
                    .is_some_and(|a| a.iter().any(|e| e["node"] == node));
                if !listed {
                    errors.push(format!(
                        "executed[{k}]: {node} is said to be done under repair {r}, which the \
                         report's repairs do not allocate it in"
                    ));
                }
            }
        }
        for f in faults {
            if let rade_platforms::legacy::Fault::Lose {
                platform: p, at, ..
            } = f
            {
                if p == platform && end > *at {
                    errors.push(format!(
                        "{node} was done by {platform} until {end}, after {platform} was lost at {at}"
                    ));
                }
            }
        }
    }
    errors
}

/// A completed report's own figure for its end: `"actual_makespan"` must be the last
/// actual end of what was done.
fn makespan_errors(report: &serde_json::Value, ends: impl Iterator<Item = i64>) -> Vec<String> {
    let last = ends.max();
    let said = report["actual_makespan"].as_i64();
    if said == last {
        Vec::new()
    } else {
        vec![format!(
            "actual_makespan is {}, but the last action done ended at {}",
            said.map_or("missing".into(), |t| t.to_string()),
            last.map_or("no time".into(), |t| t.to_string())
        )]
    }
}

/// Record `k`'s integer field `f`, or which one is missing.
fn int_field(k: usize, e: &serde_json::Value, f: &str) -> Result<i64, String> {
    e[f].as_i64()
        .ok_or_else(|| format!("executed[{k}]: no integer \"{f}\""))
}

/// The product of the slowdowns `faults` give `action`; a disturbance lets every action
/// take as little as (1 - spread) times its least duration (the bound of the draw, not the
/// draw: the check does not recompute what the simulation drew).
fn slowdown(faults: &[rade_platforms::legacy::Fault], action: &str) -> f64 {
    use rade_platforms::legacy::Fault;
    faults
        .iter()
        .filter_map(|f| match f {
            Fault::Slow { action: a, factor } if a == action => Some(*factor),
            Fault::Disturb { spread, .. } => Some(1.0 - spread),
            _ => None,
        })
        .product::<f64>()
}

/// Re-validates an executed scenario mission's JSON report (`rade execute SCENARIO --json`,
/// `victim-search --json`, `comm-relay --json`) against the scenario's platforms as its
/// specification describes them ([`rade_platforms::checks::SpecModel`], the checker's own
/// reading of the file) by [`rade_platforms::checks::check_nodes_executed`], goal nodes
/// planned as `rade execute`
/// plans them: the broken rules, empty if none; `Err` if it is not such a report or the
/// scenario's TST expands loops or selects at run time (their iterations are not in it).
pub fn check_scenario_executed(
    loaded: &rade_platforms::scenario::Loaded,
    report: &serde_json::Value,
    bound: Option<i64>,
    faults: &[rade_platforms::legacy::Fault],
) -> Result<Vec<String>, String> {
    use rade_platforms::checks::DoneNode;
    use rade_tst::{PlatformModel, Task};
    if let Some(n) = loaded
        .tst
        .walk()
        .into_iter()
        .find(|n| matches!(n.task, Task::Loop { .. } | Task::Select { .. }))
    {
        return Err(format!(
            "{} is expanded at run time: its iterations are not in the scenario's TST, so the \
             report cannot be re-checked against it",
            n.name
        ));
    }
    let records = records(report)?;
    let mut done = Vec::new();
    for &(k, e) in &records.done {
        let field = |f: &str| int_field(k, e, f);
        let node = e["node"]
            .as_str()
            .ok_or_else(|| format!("executed[{k}]: no \"node\""))?;
        let platform = e["platform"].as_str().unwrap_or("");
        let platform = (0..loaded.platforms())
            .find(|&p| loaded.name(p) == platform)
            .ok_or_else(|| format!("executed[{k}]: no platform {platform:?} in the scenario"))?;
        done.push(DoneNode {
            node: node.to_string(),
            platform,
            start: field("actual_start")?,
            end: field("actual_end")?,
        });
    }
    let slow = |action: &str| slowdown(faults, action);
    let mut errors = records.errors;
    // The durations from the scenario's specification by the checker's own reading of
    // it, not the planner's.
    let spec = rade_platforms::checks::SpecModel::new(&loaded.scenario);
    errors.extend(rade_platforms::checks::check_nodes_executed(
        &spec,
        &loaded.tst,
        &done,
        &slow,
    ));
    let named: Vec<(usize, &str, &str, i64)> = records
        .done
        .iter()
        .zip(&done)
        .map(|(&(k, _), d)| (k, d.node.as_str(), loaded.name(d.platform), d.end))
        .collect();
    errors.extend(run_errors(report, &named, bound, faults));
    if records.completed {
        for n in rade_platforms::checks::missing_nodes(&loaded.tst, &done) {
            errors.push(format!(
                "the mission is reported completed, but {n} was not done"
            ));
        }
        errors.extend(makespan_errors(report, done.iter().map(|d| d.end)));
    }
    Ok(errors)
}

/// `rade report check`: reads the mission (a carrier instance or a scenario file), the
/// report and the faults, and checks; `Err` names the file or flag that could not be read.
pub fn check_files(
    instance: Option<&std::path::Path>,
    scenario: Option<&std::path::Path>,
    report: &std::path::Path,
    bound: Option<i64>,
    faults: &[String],
) -> Result<Vec<String>, String> {
    let read = |f: &std::path::Path| {
        std::fs::read_to_string(f).map_err(|e| format!("{}: cannot read: {e}", f.display()))
    };
    let report: serde_json::Value =
        serde_json::from_str(&read(report)?).map_err(|e| format!("{}: {e}", report.display()))?;
    let faults: Vec<rade_platforms::legacy::Fault> = faults
        .iter()
        .map(|f| f.parse())
        .collect::<Result<_, _>>()
        .map_err(|e: rade_platforms::legacy::FaultError| e.to_string())?;
    match (scenario, instance) {
        (Some(file), _) => {
            let loaded = rade_platforms::scenario::Scenario::load_planned(&read(file)?)
                .map_err(|e| format!("{}: {e}", file.display()))?;
            let bound = bound.or(loaded.scenario.bound);
            check_scenario_executed(&loaded, &report, bound, &faults)
        }
        (None, Some(file)) => {
            let inst = rade_platforms::carrier::Instance::from_json(&read(file)?)
                .map_err(|e| format!("{}: {e}", file.display()))?;
            let bound = bound.or(inst.bound);
            check_executed(&inst, &report, bound, &faults)
        }
        (None, None) => Err("give the mission: --scenario FILE or --instance FILE".into()),
    }
}
