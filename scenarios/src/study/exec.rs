//! One run of the study: this same `rade` binary started as a child process with the run's
//! arguments (so every run has its own memory peak, a crash or a hang stays in its child,
//! and a run is exactly what a user would type), its JSON report read back, re-validated
//! against the benchmark's rules, and flattened into a [`Row`].

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use rade_platforms::carrier::{Action, Instance};
use serde_json::{json, Map, Value};

/// A run to do: which experiment it belongs to, a key unique within the experiment (what
/// resuming matches on), the `rade` arguments, the instance file it runs (if any), and the
/// columns it contributes before its report is read.
#[derive(Debug, Clone)]
pub struct Job {
    pub experiment: &'static str,
    pub key: String,
    pub args: Vec<String>,
    pub instance: Option<PathBuf>,
    pub meta: Map<String, Value>,
    /// The child is killed after this long (its own time limit comes first).
    pub deadline: Duration,
}

/// A finished run: the job's columns and what its report said.
pub type Row = Map<String, Value>;

/// The binary to start: this one.
pub fn rade_binary() -> PathBuf {
    std::env::current_exe().unwrap_or_else(|_| PathBuf::from("rade"))
}

/// Runs `job` and returns its row. Never panics: a child that fails, hangs or prints
/// something that is not a report gives a row with `status` saying so.
pub fn run(binary: &Path, job: &Job) -> Row {
    let mut row = job.meta.clone();
    row.insert("key".into(), json!(job.key));
    let started = Instant::now();
    let child = Command::new(binary)
        .args(&job.args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn();
    let mut child = match child {
        Ok(c) => c,
        Err(e) => {
            row.insert("status".into(), json!(format!("error: cannot start: {e}")));
            return row;
        }
    };
    // Read the pipes on threads so that a child writing a lot never blocks on a full pipe.
    let mut stdout = child.stdout.take();
    let mut stderr = child.stderr.take();
    let out = std::thread::spawn(move || {
        let mut s = String::new();
        if let Some(o) = stdout.as_mut() {
            let _ = o.read_to_string(&mut s);
        }
        s
    });
    let err = std::thread::spawn(move || {
        let mut s = String::new();
        if let Some(e) = stderr.as_mut() {
            let _ = e.read_to_string(&mut s);
        }
        s
    });
    let mut killed = false;
    let status = loop {
        match child.try_wait() {
            Ok(Some(status)) => break Some(status),
            Ok(None) if started.elapsed() > job.deadline => {
                let _ = child.kill();
                killed = true;
                break child.wait().ok();
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(5)),
            Err(_) => break None,
        }
    };
    let wall = started.elapsed().as_secs_f64();
    let stdout = out.join().unwrap_or_default();
    let stderr = err.join().unwrap_or_default();
    row.insert("wall_seconds".into(), json!(round3(wall)));
    if killed {
        row.insert(
            "status".into(),
            json!(format!("killed after {:.0} s", job.deadline.as_secs_f64())),
        );
        return row;
    }
    let report: Option<Value> = stdout
        .lines()
        .rev()
        .find(|l| l.trim_start().starts_with('{'))
        .and_then(|l| serde_json::from_str(l).ok());
    let Some(report) = report else {
        let code = status.and_then(|s| s.code()).unwrap_or(-1);
        let why = stderr.lines().last().unwrap_or("no output").to_string();
        if code == 3 {
            // `rade allocate` stopped itself past its time limit and the grace after it
            // (one step ran over): a run the time limit stopped, with no counts to show.
            row.insert("status".into(), json!("time limit"));
            row.insert("note".into(), json!(why));
        } else {
            row.insert("status".into(), json!(format!("error: exit {code}: {why}")));
        }
        return row;
    };
    flatten_report(&report, &mut row);
    let instance = job
        .instance
        .as_ref()
        .and_then(|p| std::fs::read_to_string(p).ok())
        .and_then(|t| read_instance(&t).ok());
    let valid = match (&instance, report.get("elementary")) {
        (Some(inst), Some(Value::Array(elems))) if report["allocated"] == json!(true) => {
            // The bound asked for, else the one the run reports it kept, else the file's.
            let bound = bound_of(&job.args)
                .or(report["bound"].as_i64())
                .or(inst.bound);
            // What `--report-only` re-validates the row by: the allocation, the instance
            // file and the bound it was checked against.
            row.insert("schedule".into(), schedule_of(elems));
            if let Some(file) = &job.instance {
                row.insert("instance_file".into(), json!(file.display().to_string()));
            }
            row.insert("validated_bound".into(), json!(bound));
            match validate(inst, &report, bound) {
                Ok(()) => json!(true),
                Err(e) => {
                    row.insert("invalid".into(), json!(e));
                    json!(false)
                }
            }
        }
        _ => Value::Null,
    };
    row.insert("valid".into(), valid);
    let status = if row.get("valid") == Some(&json!(false)) {
        "invalid allocation"
    } else if report.get("complete_search") == Some(&json!(false)) {
        "time limit"
    } else {
        "ok"
    };
    row.insert("status".into(), json!(status));
    row
}

/// A report's elementary actions, compact: `[action, pattern, box, platform, start, end]`
/// each.
fn schedule_of(elems: &[Value]) -> Value {
    Value::Array(
        elems
            .iter()
            .map(|e| {
                json!([
                    e["action"],
                    e["pattern"],
                    e["index"],
                    e["platform"],
                    e["start"],
                    e["end"]
                ])
            })
            .collect(),
    )
}

/// Re-validates a stored row (`rade study --report-only`): its schedule against its
/// instance file and bound, by the same rules as when it was made, and its validity and
/// expected execution time as the row states them. `Ok` if the row claims no allocation;
/// `Err` says what does not hold.
pub fn revalidate(
    row: &Row,
    instances: &mut std::collections::HashMap<String, Instance>,
) -> Result<(), String> {
    if row.get("allocated") != Some(&json!(true)) || row.get("valid").is_none_or(Value::is_null) {
        return Ok(());
    }
    let (Some(Value::Array(schedule)), Some(file)) = (
        row.get("schedule"),
        row.get("instance_file").and_then(Value::as_str),
    ) else {
        return Err(
            "it claims an allocation but holds no schedule to re-validate (made \
                    before schedules were stored, or edited): run it again with --fresh"
                .into(),
        );
    };
    if !instances.contains_key(file) {
        let text = std::fs::read_to_string(file).map_err(|e| format!("{file}: {e}"))?;
        let inst = read_instance(&text).map_err(|e| format!("{file}: {e}"))?;
        instances.insert(file.to_string(), inst);
    }
    let inst = &instances[file];
    let elementary: Vec<Value> = schedule
        .iter()
        .map(|e| {
            json!({"action": e[0], "pattern": e[1], "index": e[2], "platform": e[3],
                   "start": e[4], "end": e[5]})
        })
        .collect();
    let report = json!({
        "elementary": elementary,
        "expected_execution_time": row.get("expected_execution_time"),
    });
    let bound = row.get("validated_bound").and_then(Value::as_i64);
    let verdict = validate(inst, &report, bound);
    match (verdict, row.get("valid")) {
        (Ok(()), Some(Value::Bool(true))) | (Err(_), Some(Value::Bool(false))) => Ok(()),
        (Err(e), _) => Err(format!("it says valid, but its schedule is not: {e}")),
        (Ok(()), v) => Err(format!(
            "it says valid = {}, but its schedule is valid",
            v.cloned().unwrap_or(Value::Null)
        )),
    }
}

fn bound_of(args: &[String]) -> Option<i64> {
    args.iter()
        .position(|a| a == "--bound")
        .and_then(|i| args.get(i + 1))
        .and_then(|b| b.parse().ok())
}

fn round3(x: f64) -> f64 {
    (x * 1000.0).round() / 1000.0
}

/// The columns the study keeps of an allocation report (`rade allocate --json`), of the
/// centralized baseline's (`rade baseline csp --json`) or of the DisCSP baseline's.
pub fn flatten_report(report: &Value, row: &mut Row) {
    let copy = |row: &mut Row, key: &str, v: Option<&Value>| {
        if let Some(v) = v {
            if !v.is_null() {
                row.insert(key.into(), v.clone());
            }
        }
    };
    for k in [
        "allocated",
        "expected_execution_time",
        "tightest_proven",
        "infeasible_proven",
        "complete_search",
        "awcs_invocations",
        "local_csp_invocations",
        "peak_rss_kb",
        "improvements",
        "verdict",
        "variables",
        "constraints",
        "messages_total",
        "tightest",
    ] {
        copy(row, k, report.get(k));
    }
    if let Some(s) = report.get("seconds") {
        copy(row, "search_seconds", Some(s));
    }
    if let Some(search) = report.get("search") {
        copy(row, "search_seconds", search.get("seconds"));
        for k in ["auctions", "tries", "undos", "backjumps", "activations"] {
            copy(row, k, search.get(k));
        }
    }
    if let Some(model) = report.get("model") {
        copy(row, "variables", model.get("variables"));
        copy(row, "constraints", model.get("constraints"));
    }
    if let Some(Value::Number(n)) = report.get("messages") {
        // The DisCSP baseline's count is one number.
        row.insert("messages_total".into(), Value::Number(n.clone()));
    }
    if let Some(Value::Object(m)) = report.get("messages") {
        let mut between = 0u64;
        for (kind, n) in m {
            row.insert(format!("messages_{kind}"), n.clone());
            if matches!(kind.as_str(), "auction" | "delegation" | "constraint") {
                between += n.as_u64().unwrap_or(0);
            }
        }
        // Section 7.1's total: auction, delegation and constraint messages between
        // platforms (lookups with the DF and messages inside a platform apart).
        row.insert("messages_total".into(), json!(between));
    }
}

/// An instance file the study runs on: a carrier-benchmark/1 instance, or one of section
/// 7.6's DisCSP cases (`B1-P2`: fewer boxes than the format's four, which only the DisCSP
/// baseline reads), whose fields are the format's all the same.
fn read_instance(text: &str) -> Result<Instance, String> {
    Instance::from_json(text).or_else(|e| {
        serde_json::from_str::<Instance>(text)
            .ok()
            .filter(|i| i.name.starts_with('B'))
            .ok_or_else(|| e.to_string())
    })
}

/// Re-validates an allocation report against the instance with the benchmark's rules
/// (shared/benchmarks/carrier/README.md), written here again, apart from the search, the
/// carrier model and `rade_platforms::carrier::recompute` (which the centralized baseline
/// takes its times from): every job once, by a platform with its capability; each
/// platform's jobs one at a time in the order they start, each at least its duration
/// (the empty leg from where the platform's previous job ended, from its start at first,
/// the fixed time, the loaded leg, each leg `ceil(distance / speed - 1e-9)`) long; a
/// pattern's loads before its flight and the flight before its unloads; the expected
/// execution time the last end, and within `bound`.
pub fn validate(inst: &Instance, report: &Value, bound: Option<i64>) -> Result<(), String> {
    let jobs = inst.jobs();
    let Some(Value::Array(elems)) = report.get("elementary") else {
        return Err("no elementary list".into());
    };
    let mut assignment = vec![usize::MAX; jobs.len()];
    let mut times = vec![(0i64, 0i64); jobs.len()];
    for e in elems {
        let action: Action = serde_json::from_value(e["action"].clone())
            .map_err(|_| format!("unknown action {}", e["action"]))?;
        let pattern = e["pattern"].as_u64().unwrap_or(u64::MAX) as usize;
        let index = e["index"].as_u64().unwrap_or(u64::MAX) as usize;
        let j = jobs
            .iter()
            .position(|job| job.action == action && job.pattern == pattern && job.index == index)
            .ok_or_else(|| format!("no job {action:?} {pattern} {index}"))?;
        let platform = e["platform"].as_str().unwrap_or("");
        let p = inst
            .platforms
            .iter()
            .position(|q| q.id == platform)
            .ok_or_else(|| format!("unknown platform {platform:?}"))?;
        if assignment[j] != usize::MAX {
            return Err(format!("job {j} listed twice"));
        }
        if !inst.platforms[p]
            .capabilities
            .iter()
            .any(|c| c == action.name())
        {
            return Err(format!("job {j}: {platform} cannot {}", action.name()));
        }
        let (start, end) = (e["start"].as_i64(), e["end"].as_i64());
        let (Some(start), Some(end)) = (start, end) else {
            return Err(format!("job {j}: no integer start and end"));
        };
        if start < 0 || end < start || end > rade_constraints::limits::MAX_TIME {
            return Err(format!("job {j}: from {start} to {end}"));
        }
        assignment[j] = p;
        times[j] = (start, end);
    }
    if let Some(j) = assignment.iter().position(|&p| p == usize::MAX) {
        return Err(format!("job {j} not allocated"));
    }
    let leg = |a: [f64; 2], b: [f64; 2], v: f64| -> i64 {
        let d = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        (d / v - 1e-9).ceil() as i64
    };
    // Per platform, its jobs in the order they start.
    for (p, platform) in inst.platforms.iter().enumerate() {
        let mut mine: Vec<usize> = (0..jobs.len()).filter(|&j| assignment[j] == p).collect();
        mine.sort_by_key(|&j| (times[j].0, times[j].1, j));
        let (mut at, mut free) = (platform.start, 0i64);
        for j in mine {
            let job = &jobs[j];
            let (fixed, loaded) = match job.action {
                Action::FlyCarrier => (inst.constants.attach_time, platform.speed_carrier),
                _ => (inst.constants.load_time, platform.speed_box),
            };
            let least =
                leg(at, job.go, platform.speed_empty) + fixed + leg(job.from, job.to, loaded);
            let (s, e) = times[j];
            if s < free {
                return Err(format!(
                    "job {j}: {} starts it at {s}, before its previous job ended at {free}",
                    platform.id
                ));
            }
            if e - s < least {
                return Err(format!(
                    "job {j}: {} takes {} for it, at least {least} by the benchmark's rules",
                    platform.id,
                    e - s
                ));
            }
            at = job.to;
            free = e;
        }
    }
    // Phases: every job of a pattern's phase after every job of its previous phase.
    for (j, job) in jobs.iter().enumerate() {
        for (k, before) in jobs.iter().enumerate() {
            if before.pattern == job.pattern
                && before.action.phase() + 1 == job.action.phase()
                && times[k].1 > times[j].0
            {
                return Err(format!(
                    "job {j} starts at {}, before job {k} of the phase before ended at {}",
                    times[j].0, times[k].1
                ));
            }
        }
    }
    let makespan = times.iter().map(|t| t.1).max().unwrap_or(0);
    if report["expected_execution_time"].as_i64() != Some(makespan) {
        return Err(format!(
            "expected execution time {} but the schedule ends at {makespan}",
            report["expected_execution_time"]
        ));
    }
    if bound.is_some_and(|b| makespan > b) {
        return Err(format!("makespan {makespan} breaks the bound"));
    }
    Ok(())
}
