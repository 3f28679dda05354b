//! The two baselines of the thesis's chapter 7 that `rade study` sets beside AllocateTST:
//! a centralized constraint model solved by a well-kept solver crate (`csp`, section 7.5)
//! and the straightforward DisCSP formulation with one variable per virtual agent and no
//! adding or removing of constraints, solved by rade's own AWCS (`discsp`, section 7.6).

pub mod csp;
pub mod discsp;

use rade_platforms::carrier::{recompute, Instance, Job};
use serde_json::{json, Value};

/// The durations both formulations enumerate: job `i` on platform `p` coming from place
/// `k` (0: `p`'s start; `j + 1`: where job `j` ended, as a platform does its jobs in
/// depth-first order), and a horizon no earliest schedule exceeds.
pub(crate) struct Durations<'a> {
    pub inst: &'a Instance,
    pub jobs: &'a [Job],
}

impl Durations<'_> {
    /// The minimum duration of job `i` on `p` from place `k` (`k <= i`).
    pub fn of(&self, i: usize, p: usize, k: usize) -> i64 {
        let from = if k == 0 {
            self.inst.platforms[p].start
        } else {
            self.jobs[k - 1].to
        };
        self.inst.duration(p, from, &self.jobs[i])
    }

    /// The sum over jobs of their longest duration on a capable platform from any place.
    pub fn horizon(&self) -> i64 {
        let m = self.inst.platforms.len();
        self.jobs.iter().enumerate().fold(0i64, |sum, (i, job)| {
            let worst = (0..m)
                .filter(|&p| self.inst.capable(p, job))
                .flat_map(|p| (0..=i).map(move |k| (p, k)))
                .map(|(p, k)| self.of(i, p, k))
                .max()
                .unwrap_or(0);
            sum.saturating_add(worst)
        })
    }
}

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
                .ok()
                .filter(|b| (0..=rade_constraints::limits::MAX_TIME).contains(b))
                .ok_or_else(|| {
                    format!(
                        "--bound {n:?}: expected none, tightest or a number of time steps from 0 to {} (2^40)",
                        rade_constraints::limits::MAX_TIME
                    )
                })?,
        ),
    };
    let r = discsp::run(&inst, bound, budget);
    Ok(if json {
        format!("{}\n", discsp_report(&r, tightest))
    } else {
        format!("{}\n", discsp_text(&r, tightest))
    })
}
