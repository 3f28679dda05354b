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
    faults: &[rade_platforms::legacy::Fault],
) -> Result<Vec<String>, String> {
    use rade_platforms::checks::Done;
    let jobs = inst.jobs();
    let mut done = Vec::new();
    for (k, e) in done_records(report)? {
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
    Ok(rade_platforms::checks::check_execution(inst, &done, &slow))
}

/// The records of a report's `"executed"` list whose status is done, with their index.
fn done_records(report: &serde_json::Value) -> Result<Vec<(usize, &serde_json::Value)>, String> {
    let executed = report["executed"]
        .as_array()
        .ok_or("the report has no \"executed\" list")?;
    Ok(executed
        .iter()
        .enumerate()
        .filter(|(_, e)| e["status"] == "done")
        .collect())
}

/// Record `k`'s integer field `f`, or which one is missing.
fn int_field(k: usize, e: &serde_json::Value, f: &str) -> Result<i64, String> {
    e[f].as_i64()
        .ok_or_else(|| format!("executed[{k}]: no integer \"{f}\""))
}

/// The product of the slowdowns `faults` give `action`.
fn slowdown(faults: &[rade_platforms::legacy::Fault], action: &str) -> f64 {
    faults
        .iter()
        .filter_map(|f| match f {
            rade_platforms::legacy::Fault::Slow { action: a, factor } if a == action => {
                Some(*factor)
            }
            _ => None,
        })
        .product::<f64>()
}

/// Re-validates an executed scenario mission's JSON report (`rade execute SCENARIO --json`,
/// `victim-search --json`, `comm-relay --json`) against the scenario's platform models
/// ([`rade_platforms::checks::check_nodes_executed`]), goal nodes planned as `rade execute`
/// plans them: the broken rules, empty if none; `Err` if it is not such a report or the
/// scenario's TST expands loops or selects at run time (their iterations are not in it).
pub fn check_scenario_executed(
    loaded: &rade_platforms::scenario::Loaded,
    report: &serde_json::Value,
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
    let mut done = Vec::new();
    for (k, e) in done_records(report)? {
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
    Ok(rade_platforms::checks::check_nodes_executed(
        loaded,
        &loaded.tst,
        &done,
        &slow,
    ))
}

/// `rade report check`: reads the mission (a carrier instance or a scenario file), the
/// report and the faults, and checks; `Err` names the file or flag that could not be read.
pub fn check_files(
    instance: Option<&std::path::Path>,
    scenario: Option<&std::path::Path>,
    report: &std::path::Path,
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
            check_scenario_executed(&loaded, &report, &faults)
        }
        (None, Some(file)) => {
            let inst = rade_platforms::carrier::Instance::from_json(&read(file)?)
                .map_err(|e| format!("{}: {e}", file.display()))?;
            check_executed(&inst, &report, &faults)
        }
        (None, None) => Err("give the mission: --scenario FILE or --instance FILE".into()),
    }
}
