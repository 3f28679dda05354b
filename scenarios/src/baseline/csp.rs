//! The centralized baseline of thesis section 7.5: a carrier instance as one constraint
//! model, solved by pumpkin-solver (a lazy-clause-generation CP solver from crates.io), not
//! by rade's own search, so that `rade study` can set AllocateTST beside a well-kept
//! centralized solver on the same instances and the same time limit.
//!
//! The model follows the section's four kinds of constraints, with the benchmark's exact
//! rules (shared/benchmarks/carrier/README.md):
//!
//! * **task selectors**: `a_i`, the platform of elementary job `i` (depth-first order),
//!   over the platforms capable of it; `x_ip` the literal `a_i = p`;
//! * **structural constraints**: a pattern's carrier flies after its four loads end, its
//!   unloads start after the flight ends; the root starts at 0; the objective `M` is the
//!   latest end;
//! * **booking constraints**: a platform does its jobs in depth-first order, one at a time;
//! * **distance constraints**: the empty leg of job `i` on `p` starts where `p`'s previous
//!   job ended (or at `p`'s start).
//!
//! The section writes the last two as one implication per route; here they are channelled
//! through two helper arrays per platform, which keep the model linear in size: `L_ip`,
//! which of the jobs before `i` was `p`'s last (0 for none, `j + 1` for job `j`), and
//! `F_ip`, when it ended. `x_ip → L_{i+1,p} = i + 1 ∧ F_{i+1,p} = e_i`, `¬x_ip →` both
//! carried over; `x_ip → s_i ≥ F_ip ∧ e_i = s_i + D_ip` with `D_ip = element(L_ip,
//! durations of i on p from each place)`. Composite nodes take no time and use no resource,
//! so they only need a coordinator to exist. An optimal solution is the tightest
//! allocation; every solution found is recomputed by [`recompute`], the benchmark's rules
//! written out independently, before it is reported.

use std::ops::ControlFlow;
use std::time::{Duration, Instant};

use pumpkin_solver::conflict_resolvers::resolvers::ResolutionResolver;
use pumpkin_solver::core::optimisation::linear_sat_unsat::LinearSatUnsat;
use pumpkin_solver::core::optimisation::OptimisationDirection;
use pumpkin_solver::core::predicate;
use pumpkin_solver::core::results::{OptimisationResult, ProblemSolution, SolutionReference};
use pumpkin_solver::core::termination::TimeBudget;
use pumpkin_solver::core::variables::{DomainId, TransformableVariable};
use pumpkin_solver::core::DefaultBrancher;
use pumpkin_solver::Solver;
use rade_platforms::carrier::{recompute, Instance, COORDINATE};
use serde::Serialize;

/// The solver's name and version, as reports print it.
pub const SOLVER: &str = "pumpkin-solver 0.5.0";

/// Why the model could not be built.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum CspError {
    #[error("times reach {0}, beyond what pumpkin-solver's 32-bit integers hold")]
    TooLarge(i64),
    #[error("job {job} ({action}): no platform has the capability")]
    Incapable { job: usize, action: &'static str },
    #[error("the solver returned an allocation the benchmark's rules reject: {0}")]
    Wrong(String),
}

/// An improving solution: when it was found and its expected execution time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Improvement {
    pub seconds: f64,
    pub expected_execution_time: i64,
}

/// What the solver found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CspOutcome {
    /// The best allocation's platform index per job (depth-first order), if any.
    pub assignment: Option<Vec<usize>>,
    pub expected_execution_time: Option<i64>,
    /// The best is the tightest (optimality proven), or no allocation exists.
    pub proven: bool,
    /// Every improving solution, in the order found.
    pub improvements: Vec<Improvement>,
    pub seconds: f64,
    /// The model's size: integer variables and literals created, constraints posted.
    pub variables: usize,
    pub constraints: usize,
}

/// Solves `instance` (its bound, if any, as `M <= bound`) for at most `limit`.
pub fn solve(instance: &Instance, limit: Duration) -> Result<CspOutcome, CspError> {
    let started = Instant::now();
    let jobs = instance.jobs();
    let m = instance.platforms.len();
    let n = jobs.len();
    for (i, job) in jobs.iter().enumerate() {
        if !(0..m).any(|p| instance.capable(p, job)) {
            return Err(CspError::Incapable {
                job: i,
                action: job.action.name(),
            });
        }
    }
    let coordinators = instance
        .platforms
        .iter()
        .any(|p| p.capabilities.iter().any(|c| c == COORDINATE));
    let durations = super::Durations {
        inst: instance,
        jobs: &jobs,
    };
    let duration = |i: usize, p: usize, k: usize| durations.of(i, p, k);
    let horizon = durations.horizon();
    if horizon > i64::from(i32::MAX / 4) {
        return Err(CspError::TooLarge(horizon));
    }
    let h = horizon as i32;
    let cap = match instance.bound {
        Some(b) => b.clamp(-1, horizon) as i32,
        None => h,
    };
    let mut solver = Solver::default();
    let tag = solver.new_constraint_tag();
    let mut constraints = 0usize;
    let mut variables = 0usize;
    let a: Vec<DomainId> = (0..n)
        .map(|_| solver.new_bounded_integer(0, m as i32 - 1))
        .collect();
    let s: Vec<DomainId> = (0..n).map(|_| solver.new_bounded_integer(0, h)).collect();
    let e: Vec<DomainId> = (0..n).map(|_| solver.new_bounded_integer(0, h)).collect();
    variables += 3 * n;
    let mut x = vec![Vec::with_capacity(m); n];
    for i in 0..n {
        for p in 0..m {
            let ai = a[i];
            let lit = solver.new_literal_for_predicate(predicate![ai == p as i32], tag);
            variables += 1;
            if !instance.capable(p, &jobs[i]) {
                solver.add_clause([(!lit).get_true_predicate()], tag);
                constraints += 1;
            }
            x[i].push(lit);
        }
    }
    #[allow(clippy::needless_range_loop)] // p indexes x[i][p] for every job i
    for p in 0..m {
        let zero = solver.new_bounded_integer(0, 0);
        let mut last = zero; // L_ip
        let mut free = zero; // F_ip
        variables += 1;
        for i in 0..n {
            let lit = x[i][p];
            if instance.capable(p, &jobs[i]) {
                let table: Vec<DomainId> = (0..=i)
                    .map(|k| {
                        let d = duration(i, p, k) as i32;
                        solver.new_bounded_integer(d, d)
                    })
                    .collect();
                let d = solver.new_bounded_integer(0, h);
                variables += table.len() + 1;
                solver
                    .add_constraint(pumpkin_solver::element(last, table, d, tag))
                    .post();
                solver
                    .add_constraint(pumpkin_solver::binary_less_than_or_equals(free, s[i], tag))
                    .implied_by(lit);
                solver
                    .add_constraint(pumpkin_solver::equals(
                        vec![s[i].scaled(1), d.scaled(1), e[i].scaled(-1)],
                        0,
                        tag,
                    ))
                    .implied_by(lit);
                constraints += 3;
            }
            let next_last = solver.new_bounded_integer(0, i as i32 + 1);
            let next_free = solver.new_bounded_integer(0, h);
            variables += 2;
            solver
                .add_constraint(pumpkin_solver::equals(vec![next_last], i as i32 + 1, tag))
                .implied_by(lit);
            solver
                .add_constraint(pumpkin_solver::binary_equals(next_last, last, tag))
                .implied_by(!lit);
            solver
                .add_constraint(pumpkin_solver::binary_equals(next_free, e[i], tag))
                .implied_by(lit);
            solver
                .add_constraint(pumpkin_solver::binary_equals(next_free, free, tag))
                .implied_by(!lit);
            constraints += 4;
            last = next_last;
            free = next_free;
        }
    }
    // Structure: within a pattern, each phase after the previous one.
    for (i, ji) in jobs.iter().enumerate() {
        for (j, jj) in jobs.iter().enumerate() {
            if ji.pattern == jj.pattern && jj.action.phase() == ji.action.phase() + 1 {
                solver
                    .add_constraint(pumpkin_solver::binary_less_than_or_equals(e[i], s[j], tag))
                    .post();
                constraints += 1;
            }
        }
    }
    let objective = solver.new_bounded_integer(0, cap.max(0));
    variables += 1;
    solver
        .add_constraint(pumpkin_solver::maximum(e.clone(), objective, tag))
        .post();
    constraints += 1;
    let infeasible = !coordinators || cap < 0;

    let mut improvements = Vec::new();
    let mut best: Option<Vec<usize>> = None;
    let result_proven;
    if !infeasible {
        let mut brancher = solver.default_brancher();
        let mut resolver = ResolutionResolver::default();
        let mut termination = TimeBudget::starting_now(limit.saturating_sub(started.elapsed()));
        let found = std::cell::RefCell::new((Vec::new(), None::<Vec<usize>>));
        let callback = |_: &Solver,
                        sol: SolutionReference,
                        _: &DefaultBrancher,
                        _: &ResolutionResolver|
         -> ControlFlow<()> {
            let assignment: Vec<usize> = a
                .iter()
                .map(|&v| sol.get_integer_value(v) as usize)
                .collect();
            let mut f = found.borrow_mut();
            // The solver's M bounds every end from above; what the benchmark's rules give
            // for the assignment (its earliest schedule) is at most that.
            let mk = recompute(instance, &assignment)
                .map(|(mk, _)| mk)
                .unwrap_or(i64::MAX);
            if f.0.last().is_none_or(|&(_, best)| mk < best) {
                f.0.push((started.elapsed().as_secs_f64(), mk));
                f.1 = Some(assignment);
            }
            ControlFlow::Continue(())
        };
        let result = solver.optimise(
            &mut brancher,
            &mut termination,
            &mut resolver,
            LinearSatUnsat::new(OptimisationDirection::Minimise, objective, callback),
        );
        result_proven = matches!(
            result,
            OptimisationResult::Optimal(_) | OptimisationResult::Unsatisfiable
        );
        let (log, last) = found.into_inner();
        best = last;
        for (seconds, mk) in log {
            improvements.push(Improvement {
                seconds,
                expected_execution_time: mk,
            });
        }
    } else {
        result_proven = true;
    }
    let expected = match &best {
        Some(assignment) => {
            let (mk, _) = recompute(instance, assignment).map_err(CspError::Wrong)?;
            if instance.bound.is_some_and(|b| mk > b) {
                return Err(CspError::Wrong(format!("makespan {mk} breaks the bound")));
            }
            Some(mk)
        }
        None => None,
    };
    Ok(CspOutcome {
        assignment: best,
        expected_execution_time: expected,
        proven: result_proven,
        improvements,
        seconds: started.elapsed().as_secs_f64(),
        variables,
        constraints,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rade_platforms::carrier::canonical;

    #[test]
    fn the_centralized_optimum_of_small_instances_is_proven_and_recomputes() {
        // C1-P2's tightest is 115 (proven by rade's search; docs/performance.md).
        let out = solve(&canonical(1, 2), Duration::from_secs(30)).expect("a model");
        assert!(out.proven);
        let a = out.assignment.expect("an allocation");
        let (mk, _) = recompute(&canonical(1, 2), &a).expect("valid");
        assert_eq!(Some(mk), out.expected_execution_time);
        assert!(out
            .improvements
            .windows(2)
            .all(|w| w[1].expected_execution_time < w[0].expected_execution_time));
    }

    #[test]
    fn a_bound_below_the_optimum_is_proven_infeasible() {
        let mut inst = canonical(1, 2);
        let tight = solve(&inst, Duration::from_secs(30))
            .expect("a model")
            .expected_execution_time
            .expect("an allocation");
        inst.bound = Some(tight - 1);
        let out = solve(&inst, Duration::from_secs(30)).expect("a model");
        assert!(out.proven);
        assert_eq!(out.assignment, None);
    }
}
