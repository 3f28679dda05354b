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
