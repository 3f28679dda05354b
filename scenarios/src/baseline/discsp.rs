//! The alternative DisCSP formulation of thesis section 7.6: the centralized model's
//! variables and constraints distributed as they stand, one variable per virtual agent,
//! everything in the problem from the start (no adding or removing of a task's constraints,
//! which is what AllocateTST does), solved by rade's own AWCS under the deterministic
//! simulator (`rade_constraints::discsp::simulate`).
//!
//! The cases are the section's `Bx-Py`: the C1 pattern with x boxes (1..3) moved by y
//! platforms (1..4), distances scaled down by 5 and speeds by 2 as the thesis did to keep
//! the time domains small. Variables: per job a task selector (the platform) and its start
//! and end. Constraints: the structure (the flight after the loads, the unloads after the
//! flight), and per job, platform and possible previous job of that platform on it (none,
//! or each earlier job with no job between them on the same platform) a disjunction that
//! gives the job's duration from where that previous job ended and starts it after that
//! end. The tightest allocation of each case is found by enumerating every assignment with
//! the benchmark's rules ([`recompute`]), so a bound can be set at exactly the tightest.

use std::time::Instant;

use rade_constraints::discsp::{simulate, Awcs, Problem, SimError, Verdict};
use rade_constraints::model::{Cmp, Constraint, Linear, Var};
use rade_platforms::carrier::{canonical, recompute, Instance};
use serde::Serialize;

/// The case `Bx-Py`: the first `boxes` boxes of C1's pattern, the first `platforms`
/// canonical platforms, positions divided by 5 and speeds by 2.
pub fn case(boxes: usize, platforms: usize) -> Instance {
    let mut inst = canonical(1, platforms.max(1));
    inst.name = format!("B{boxes}-P{platforms}");
    let scale = |p: &mut [f64; 2]| {
        p[0] /= 5.0;
        p[1] /= 5.0;
    };
    for p in &mut inst.platforms {
        scale(&mut p.start);
        p.speed_empty /= 2.0;
        p.speed_box /= 2.0;
        p.speed_carrier /= 2.0;
    }
    for pat in &mut inst.patterns {
        pat.boxes.truncate(boxes);
        pat.survivors.truncate(boxes);
        scale(&mut pat.carrier);
        scale(&mut pat.destination);
        pat.boxes.iter_mut().for_each(scale);
        pat.survivors.iter_mut().for_each(scale);
    }
    inst
}

/// The tightest expected execution time of a small instance, by enumerating every
/// assignment of platforms to jobs (`platforms ^ jobs` of them).
pub fn tightest_by_enumeration(inst: &Instance) -> Option<i64> {
    let jobs = inst.jobs();
    let m = inst.platforms.len();
    let total = m.checked_pow(jobs.len() as u32)?;
    let mut best: Option<i64> = None;
    let mut a = vec![0usize; jobs.len()];
    for mut code in 0..total {
        for slot in a.iter_mut() {
            *slot = code % m;
            code /= m;
        }
        if let Ok((mk, _)) = recompute(inst, &a) {
            best = Some(best.map_or(mk, |b: i64| b.min(mk)));
        }
    }
    best
}

/// The formulation's size and its variables' meaning.
#[derive(Debug)]
pub struct Formulation {
    pub problem: Problem,
    /// The task selector of each job.
    pub selectors: Vec<Var>,
    /// Each job's start and end variables.
    pub starts: Vec<Var>,
    pub ends: Vec<Var>,
    pub horizon: i64,
}

fn lin(terms: &[(i64, Var)], constant: i64) -> Linear {
    Linear {
        terms: terms.to_vec(),
        constant,
    }
}

fn is(v: Var, cmp: Cmp, c: i64) -> Constraint {
    Constraint::Linear {
        expr: lin(&[(1, v)], -c),
        cmp,
    }
}

/// The DisCSP of `inst` with every end at most `bound` (the horizon if `None`).
pub fn formulate(inst: &Instance, bound: Option<i64>) -> Formulation {
    let jobs = inst.jobs();
    let m = inst.platforms.len();
    let n = jobs.len();
    let durations = super::Durations { inst, jobs: &jobs };
    let dur = |i: usize, p: usize, k: usize| durations.of(i, p, k);
    let horizon = durations.horizon();
    let hi = bound.unwrap_or(horizon).min(horizon);
    let mut problem = Problem::default();
    let mut agent = 0usize;
    let mut var = |problem: &mut Problem, name: String, lo: i64, hi: i64| {
        let v = problem.var(name, agent, lo, hi);
        agent += 1;
        v
    };
    let mut selectors = Vec::with_capacity(n);
    let mut start = Vec::with_capacity(n);
    let mut end = Vec::with_capacity(n);
    for (i, job) in jobs.iter().enumerate() {
        let name = format!("{}{}_{}", job.action.name(), job.pattern, job.index);
        selectors.push(var(&mut problem, format!("{name}.P"), 0, m as i64 - 1));
        start.push(var(&mut problem, format!("{name}.S"), 0, hi));
        end.push(var(&mut problem, format!("{name}.E"), 0, hi));
        let _ = i;
    }
    // Structure.
    for (i, ji) in jobs.iter().enumerate() {
        for (j, jj) in jobs.iter().enumerate() {
            if ji.pattern == jj.pattern && jj.action.phase() == ji.action.phase() + 1 {
                problem.constrain(Constraint::difference(end[i], start[j], 0));
            }
        }
    }
    // Booking and distance: job i on p with previous job k - 1 on p (k = 0: none).
    for i in 0..n {
        for p in 0..m {
            let p_val = p as i64;
            for k in 0..=i {
                let mut guard = vec![is(selectors[i], Cmp::Ne, p_val)];
                if k > 0 {
                    guard.push(is(selectors[k - 1], Cmp::Ne, p_val));
                }
                let between = if k == 0 { 0..i } else { k..i };
                for l in between {
                    guard.push(is(selectors[l], Cmp::Eq, p_val));
                }
                let d = dur(i, p, k);
                let mut long = guard.clone();
                long.push(Constraint::Linear {
                    expr: lin(&[(1, end[i]), (-1, start[i])], -d),
                    cmp: Cmp::Ge,
                });
                problem.constrain(Constraint::Or(long));
                if k > 0 {
                    let mut after = guard;
                    after.push(Constraint::difference(end[k - 1], start[i], 0));
                    problem.constrain(Constraint::Or(after));
                }
            }
        }
    }
    Formulation {
        problem,
        selectors,
        starts: start,
        ends: end,
        horizon,
    }
}

/// One run of AWCS on a case.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DisCspOutcome {
    pub case: String,
    pub bound: Option<i64>,
    pub variables: usize,
    pub constraints: usize,
    /// "solved", "no solution", or "gave up" (the delivery budget spent).
    pub verdict: String,
    /// AWCS found a solution (`verdict` "solved").
    pub allocated: bool,
    /// The solution's expected execution time: the last end of AWCS's own values.
    pub expected_execution_time: Option<i64>,
    /// The earliest schedule of AWCS's assignment, by the benchmark's rules
    /// ([`recompute`]): no later than the solution's.
    pub earliest_execution_time: Option<i64>,
    /// The solution as an allocation report lists it (action, pattern, index, platform,
    /// start, end: AWCS's values), for the study to re-validate.
    pub elementary: Vec<serde_json::Value>,
    /// AWCS messages between the virtual agents, by kind, and termination detection's.
    pub messages: u64,
    pub seconds: f64,
}

/// Runs AWCS with at most `budget` message deliveries.
pub fn run(inst: &Instance, bound: Option<i64>, budget: u64) -> DisCspOutcome {
    let f = formulate(inst, bound);
    let started = Instant::now();
    let result = simulate::<Awcs>(&f.problem, 1, budget);
    let seconds = started.elapsed().as_secs_f64();
    let jobs = inst.jobs();
    let mut elementary = Vec::new();
    let mut earliest = None;
    let (verdict, expected, messages) = match result {
        Ok(report) => {
            let messages = report.messages.algorithm() + report.messages.detection;
            match report.verdict {
                Verdict::Consistent(values) => {
                    let value = |v: &Var| values.get(v.0 as usize).copied().unwrap_or(-1);
                    let a: Vec<usize> = f.selectors.iter().map(|v| value(v) as usize).collect();
                    earliest = recompute(inst, &a).ok().map(|(mk, _)| mk);
                    for (i, job) in jobs.iter().enumerate() {
                        elementary.push(serde_json::json!({
                            "action": job.action,
                            "pattern": job.pattern,
                            "index": job.index,
                            "platform": inst.platforms.get(a[i]).map(|p| p.id.clone()),
                            "start": value(&f.starts[i]),
                            "end": value(&f.ends[i]),
                        }));
                    }
                    let mk = f.ends.iter().map(value).max();
                    ("solved".to_string(), mk, messages)
                }
                _ => ("no solution".to_string(), None, messages),
            }
        }
        Err(SimError::Budget(_)) => ("gave up".to_string(), None, budget),
        Err(e) => (format!("error: {e}"), None, 0),
    };
    DisCspOutcome {
        case: inst.name.clone(),
        bound,
        variables: f.problem.vars.len(),
        constraints: f.problem.constraints.len(),
        allocated: verdict == "solved",
        verdict,
        expected_execution_time: expected,
        earliest_execution_time: earliest,
        elementary,
        messages,
        seconds,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_box_on_two_platforms_is_solved_within_the_bound_awcs_was_given() {
        let inst = case(1, 2);
        let tight = tightest_by_enumeration(&inst).expect("a tightest");
        let out = run(&inst, Some(tight), 2_000_000);
        assert_eq!(out.verdict, "solved", "{out:?}");
        // AWCS's assignment's earliest schedule meets the bound it was given.
        assert!(out.expected_execution_time.is_some_and(|mk| mk <= tight));
        let below = run(&inst, Some(tight - 1), 2_000_000);
        assert_ne!(below.verdict, "solved", "{below:?}");
    }
}
