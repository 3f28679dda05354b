//! The two baselines of the thesis's chapter 7 that `rade study` sets beside AllocateTST:
//! a centralized constraint model solved by a well-kept solver crate (`csp`, section 7.5)
//! and the straightforward DisCSP formulation with one variable per virtual agent and no
//! adding or removing of constraints, solved by rade's own AWCS (`discsp`, section 7.6).

pub mod csp;
pub mod discsp;

use rade_platforms::carrier::{recompute, Instance};
use serde_json::{json, Value};

/// The centralized baseline's outcome as an allocation report (the benchmark README's
/// format, so `check_report.py` reads it), with the solver's own fields beside.
pub fn csp_report(inst: &Instance, out: &csp::CspOutcome) -> Value {
    let jobs = inst.jobs();
    let elementary: Vec<Value> = match &out.assignment {
        Some(a) => match recompute(inst, a) {
            Ok((_, times)) => jobs
                .iter()
                .zip(a)
                .zip(times)
                .map(|((job, &p), (start, end))| {
                    json!({
                        "action": job.action.name(), "pattern": job.pattern, "index": job.index,
                        "platform": inst.platforms[p].id, "start": start, "end": end,
                    })
                })
                .collect(),
            Err(_) => Vec::new(),
        },
        None => Vec::new(),
    };
    json!({
        "instance": inst.name,
        "solver": csp::SOLVER,
        "allocated": out.assignment.is_some(),
        "expected_execution_time": out.expected_execution_time,
        "tightest_proven": out.proven && out.assignment.is_some(),
        "infeasible_proven": out.proven && out.assignment.is_none(),
        "seconds": out.seconds,
        "improvements": out.improvements,
        "model": {"variables": out.variables, "constraints": out.constraints},
        "elementary": elementary,
    })
}

/// The centralized baseline's outcome in words.
pub fn csp_text(inst: &Instance, out: &csp::CspOutcome) -> String {
    let mut s = format!(
        "{}: centralized model ({} variables, {} constraints) solved by {}\n",
        inst.name,
        out.variables,
        out.constraints,
        csp::SOLVER
    );
    for i in &out.improvements {
        s += &format!(
            "  {:>9.3} s  expected execution time {}\n",
            i.seconds, i.expected_execution_time
        );
    }
    s += &match (out.expected_execution_time, out.proven) {
        (Some(mk), true) => format!("tightest {mk}, proven in {:.3} s\n", out.seconds),
        (Some(mk), false) => format!(
            "best {mk}, not proven the tightest within {:.3} s\n",
            out.seconds
        ),
        (None, true) => format!("no allocation exists (proven in {:.3} s)\n", out.seconds),
        (None, false) => format!("no allocation found within {:.3} s\n", out.seconds),
    };
    s
}

/// The DisCSP baseline's outcome as JSON, with the case's tightest beside it.
pub fn discsp_report(r: &discsp::DisCspOutcome, tightest: Option<i64>) -> Value {
    let mut v = serde_json::to_value(r).unwrap_or_default();
    v["tightest"] = json!(tightest);
    v
}

/// The DisCSP baseline's outcome in words.
pub fn discsp_text(r: &discsp::DisCspOutcome, tightest: Option<i64>) -> String {
    format!(
        "{}: {} variables (one per virtual agent), {} constraints, bound {}: {} after {} \
         messages in {:.3} s{}",
        r.case,
        r.variables,
        r.constraints,
        r.bound.map_or("none".to_string(), |b| b.to_string()),
        r.verdict,
        r.messages,
        r.seconds,
        r.expected_execution_time
            .map_or(String::new(), |mk| format!(
                " (expected execution time {mk}, tightest {})",
                tightest.map_or("unknown".to_string(), |t| t.to_string())
            ))
    )
}

/// `rade baseline csp`: solves `inst` within `time_limit` seconds; the report (JSON or
/// words) to print, or why the command cannot run.
pub fn csp_command(inst: &Instance, time_limit: f64, json: bool) -> Result<String, String> {
    if !(time_limit.is_finite() && time_limit > 0.0 && time_limit <= 1e6) {
        return Err(format!(
            "--time-limit {time_limit}: expected seconds in (0, 1000000]"
        ));
    }
    let out = csp::solve(inst, std::time::Duration::from_secs_f64(time_limit))
        .map_err(|e| e.to_string())?;
    Ok(if json {
        format!("{}\n", csp_report(inst, &out))
    } else {
        csp_text(inst, &out)
    })
}

/// `rade baseline discsp`: the case Bx-Py under `bound` (none, tightest or a number)
/// with at most `budget` deliveries; the report to print, or why the command cannot run.
pub fn discsp_command(
    boxes: usize,
    platforms: usize,
    bound: &str,
    budget: u64,
    json: bool,
) -> Result<String, String> {
    if !(1..=4).contains(&boxes) || !(1..=4).contains(&platforms) {
        return Err("--boxes and --platforms must be 1 to 4 (section 7.6's cases)".into());
    }
    let inst = discsp::case(boxes, platforms);
    let tightest = discsp::tightest_by_enumeration(&inst);
    let bound = match bound {
        "none" => None,
        "tightest" => tightest,
        n => Some(
            n.parse::<i64>()
                .map_err(|_| format!("--bound {n:?}: expected none, tightest or a number"))?,
        ),
    };
    let r = discsp::run(&inst, bound, budget);
    Ok(if json {
        format!("{}\n", discsp_report(&r, tightest))
    } else {
        format!("{}\n", discsp_text(&r, tightest))
    })
}
