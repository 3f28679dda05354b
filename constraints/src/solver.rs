//! The local CSP solver: bounds propagation to a fixpoint and depth-first search.
//!
//! Constraints are added and removed by id in O(1); [`Solver::check`] propagates from the
//! declared domains and searches, so the state after `add` then `remove` is exactly the
//! state without that constraint (no residue of the removed constraint survives a check).
//! Search picks the unfixed variable with the smallest domain, tries values in increasing
//! order for small domains and bisects large ones, so a returned solution is the
//! lexicographically smallest in that order and the solver is deterministic. Every
//! candidate solution is re-checked by evaluating every constraint before it is returned.

use crate::model::{ceil_div, floor_div, Cmp, Constraint, Linear, Var};

/// A constraint in a solver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ConstraintId(pub u32);

/// The result of a check.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Outcome {
    /// A solution: one value per variable, by variable index.
    Satisfiable(Vec<i64>),
    Unsatisfiable,
    /// The node limit was reached first.
    Unknown,
}

/// Work counters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SolverStats {
    /// Calls of [`Solver::check`] (the thesis counts local CSP invocations).
    pub checks: u64,
    /// Constraint propagations.
    pub propagations: u64,
    /// Search nodes.
    pub nodes: u64,
}

/// A local CSP solver.
#[derive(Debug, Clone, Default)]
pub struct Solver {
    names: Vec<String>,
    domains: Vec<(i64, i64)>,
    constraints: Vec<Option<Constraint>>,
    /// Search nodes allowed per check (`u64::MAX` by default).
    pub node_limit: u64,
    pub stats: SolverStats,
}

type Bounds = Vec<(i64, i64)>;

/// Propagation found an empty domain.
struct Empty;

impl Solver {
    /// An empty solver.
    pub fn new() -> Solver {
        Solver {
            node_limit: u64::MAX,
            ..Default::default()
        }
    }

    /// A variable with domain `lo..=hi`.
    pub fn new_var(&mut self, name: impl Into<String>, lo: i64, hi: i64) -> Var {
        self.names.push(name.into());
        self.domains.push((lo, hi));
        Var(self.domains.len() as u32 - 1)
    }

    /// A variable's name.
    pub fn name(&self, x: Var) -> &str {
        &self.names[x.0 as usize]
    }

    /// A variable's declared domain.
    pub fn domain(&self, x: Var) -> (i64, i64) {
        self.domains[x.0 as usize]
    }

    /// Narrows a variable's declared domain.
    pub fn set_domain(&mut self, x: Var, lo: i64, hi: i64) {
        self.domains[x.0 as usize] = (lo, hi);
    }

    /// How many variables.
    pub fn num_vars(&self) -> usize {
        self.domains.len()
    }

    /// Adds a constraint.
    pub fn add(&mut self, c: Constraint) -> ConstraintId {
        self.constraints.push(Some(c));
        ConstraintId(self.constraints.len() as u32 - 1)
    }

    /// Removes a constraint; false if it was not there.
    pub fn remove(&mut self, id: ConstraintId) -> bool {
        self.constraints
            .get_mut(id.0 as usize)
            .and_then(Option::take)
            .is_some()
    }

    /// The live constraints.
    pub fn constraints(&self) -> impl Iterator<Item = (ConstraintId, &Constraint)> {
        self.constraints
            .iter()
            .enumerate()
            .filter_map(|(i, c)| c.as_ref().map(|c| (ConstraintId(i as u32), c)))
    }

    /// Is the model consistent? Returns a solution if so.
    pub fn check(&mut self) -> Outcome {
        self.stats.checks += 1;
        let live: Vec<Constraint> = self.constraints.iter().flatten().cloned().collect();
        let mut b = self.domains.clone();
        if b.iter().any(|(lo, hi)| lo > hi) {
            return Outcome::Unsatisfiable;
        }
        let mut budget = self.node_limit;
        match self.search(&live, &mut b, &mut budget) {
            Some(Some(sol)) => Outcome::Satisfiable(sol),
            Some(None) => Outcome::Unsatisfiable,
            None => Outcome::Unknown,
        }
    }

    /// `Some(Some(solution))`, `Some(None)` for no solution, `None` when out of budget.
    fn search(
        &mut self,
        cs: &[Constraint],
        b: &mut Bounds,
        budget: &mut u64,
    ) -> Option<Option<Vec<i64>>> {
        if *budget == 0 {
            return None;
        }
        *budget -= 1;
        self.stats.nodes += 1;
        if self.propagate(cs, b).is_err() {
            return Some(None);
        }
        let pick = (0..b.len())
            .filter(|&i| b[i].0 < b[i].1)
            .min_by_key(|&i| (b[i].1 - b[i].0, i));
        let Some(i) = pick else {
            let sol: Vec<i64> = b.iter().map(|d| d.0).collect();
            let ok = cs.iter().all(|c| c.holds(&|x: Var| sol[x.0 as usize]));
            return Some(if ok { Some(sol) } else { None });
        };
        let (lo, hi) = b[i];
        let branches: Vec<(i64, i64)> = if hi - lo < 16 {
            (lo..=hi).map(|v| (v, v)).collect()
        } else {
            let mid = lo + (hi - lo) / 2;
            vec![(lo, mid), (mid + 1, hi)]
        };
        for (l, h) in branches {
            let mut nb = b.clone();
            nb[i] = (l, h);
            match self.search(cs, &mut nb, budget) {
                Some(Some(sol)) => return Some(Some(sol)),
                Some(None) => {}
                None => return None,
            }
        }
        Some(None)
    }

    fn propagate(&mut self, cs: &[Constraint], b: &mut Bounds) -> Result<(), Empty> {
        loop {
            let before = b.clone();
            for c in cs {
                self.stats.propagations += 1;
                prop(c, b)?;
            }
            if *b == before {
                return Ok(());
            }
        }
    }
}

fn set_lo(b: &mut Bounds, x: Var, v: i64) -> Result<(), Empty> {
    let d = &mut b[x.0 as usize];
    if v > d.0 {
        d.0 = v;
    }
    if d.0 > d.1 {
        Err(Empty)
    } else {
        Ok(())
    }
}

fn set_hi(b: &mut Bounds, x: Var, v: i64) -> Result<(), Empty> {
    let d = &mut b[x.0 as usize];
    if v < d.1 {
        d.1 = v;
    }
    if d.0 > d.1 {
        Err(Empty)
    } else {
        Ok(())
    }
}

/// `Σ a·x + c ≤ 0` by bounds.
fn prop_le(e: &Linear, b: &mut Bounds) -> Result<(), Empty> {
    let min_of = |a: i64, x: Var, b: &Bounds| -> i128 {
        let (lo, hi) = b[x.0 as usize];
        if a >= 0 {
            a as i128 * lo as i128
        } else {
            a as i128 * hi as i128
        }
    };
    let total: i128 =
        e.terms.iter().map(|&(a, x)| min_of(a, x, b)).sum::<i128>() + e.constant as i128;
    if total > 0 {
        return Err(Empty);
    }
    for &(a, x) in &e.terms {
        if a == 0 {
            continue;
        }
        let rest = total - min_of(a, x, b);
        let rhs = (-rest).clamp(i64::MIN as i128 / 2, i64::MAX as i128 / 2) as i64;
        if a > 0 {
            set_hi(b, x, floor_div(rhs, a))?;
        } else {
            set_lo(b, x, ceil_div_any(rhs, a))?;
        }
    }
    Ok(())
}

/// `ceil(a / b)` for any non-zero `b`.
fn ceil_div_any(a: i64, b: i64) -> i64 {
    -floor_div(-a, b)
}

fn neg(e: &Linear) -> Linear {
    Linear::default().plus(-1, e)
}

fn fixed_value(e: &Linear, b: &Bounds) -> Option<i64> {
    let mut v = e.constant;
    for &(a, x) in &e.terms {
        let (lo, hi) = b[x.0 as usize];
        if lo != hi {
            return None;
        }
        v = v.saturating_add(a.saturating_mul(lo));
    }
    Some(v)
}

fn prop(c: &Constraint, b: &mut Bounds) -> Result<(), Empty> {
    match c {
        Constraint::Linear { expr, cmp } => match cmp {
            Cmp::Le => prop_le(expr, b),
            Cmp::Lt => prop_le(&expr.clone().plus(1, &Linear::constant(1)), b),
            Cmp::Ge => prop_le(&neg(expr), b),
            Cmp::Gt => prop_le(&neg(expr).plus(1, &Linear::constant(1)), b),
            Cmp::Eq => {
                prop_le(expr, b)?;
                prop_le(&neg(expr), b)
            }
            Cmp::Ne => {
                // Interval domains: only a value at a bound can go, once one variable is left.
                let open: Vec<&(i64, Var)> = expr
                    .terms
                    .iter()
                    .filter(|(_, x)| b[x.0 as usize].0 != b[x.0 as usize].1)
                    .collect();
                match open.as_slice() {
                    [] => {
                        if fixed_value(expr, b) == Some(0) {
                            Err(Empty)
                        } else {
                            Ok(())
                        }
                    }
                    [&(a, x)] => {
                        let rest: i64 = expr
                            .terms
                            .iter()
                            .filter(|(_, y)| *y != x)
                            .fold(expr.constant, |acc, &(k, y)| {
                                acc.saturating_add(k.saturating_mul(b[y.0 as usize].0))
                            });
                        let target = rest.saturating_neg();
                        if target.checked_rem(a) == Some(0) {
                            let forbidden = target / a;
                            let (lo, hi) = b[x.0 as usize];
                            if forbidden == lo {
                                set_lo(b, x, lo + 1)?;
                            } else if forbidden == hi {
                                set_hi(b, x, hi - 1)?;
                            }
                        }
                        Ok(())
                    }
                    _ => Ok(()),
                }
            }
        },
        Constraint::Quotient {
            end,
            start,
            amount,
            speed,
        } => {
            set_lo(b, *speed, 1)?;
            let (sl, sh) = b[speed.0 as usize];
            let dmin = ceil_div(*amount, sh);
            let dmax = ceil_div(*amount, sl);
            // end - start within [dmin, dmax].
            let d = Linear {
                terms: vec![(1, *end), (-1, *start)],
                constant: 0,
            };
            prop_le(&d.clone().plus(1, &Linear::constant(-dmax)), b)?;
            prop_le(&neg(&d).plus(1, &Linear::constant(dmin)), b)?;
            if let Some(v) = fixed_value(&d, b) {
                // Only speeds giving exactly this duration remain; tighten to their range.
                let ok: Vec<i64> = (sl..=sh.min(sl + 4096))
                    .filter(|&s| ceil_div(*amount, s) == v)
                    .collect();
                match (ok.first(), ok.last()) {
                    (Some(&lo), Some(&hi)) if sh <= sl + 4096 => {
                        set_lo(b, *speed, lo)?;
                        set_hi(b, *speed, hi)?;
                    }
                    (None, _) if sh <= sl + 4096 => return Err(Empty),
                    _ => {}
                }
            }
            Ok(())
        }
        Constraint::Or(cs) => {
            let mut alive: Vec<(usize, Bounds)> = Vec::new();
            for (i, d) in cs.iter().enumerate() {
                let mut nb = b.clone();
                if prop(d, &mut nb).is_ok() {
                    alive.push((i, nb));
                }
            }
            match alive.len() {
                0 => Err(Empty),
                1 => {
                    *b = alive.pop().map(|(_, nb)| nb).unwrap_or_default();
                    Ok(())
                }
                _ => {
                    // The hull of the surviving disjuncts' bounds.
                    for (k, d) in b.iter_mut().enumerate() {
                        d.0 = alive.iter().map(|(_, nb)| nb[k].0).min().unwrap_or(d.0);
                        d.1 = alive.iter().map(|(_, nb)| nb[k].1).max().unwrap_or(d.1);
                    }
                    Ok(())
                }
            }
        }
        Constraint::Implies(a, c) => {
            let a_true = a
                .vars()
                .iter()
                .all(|x| b[x.0 as usize].0 == b[x.0 as usize].1)
                && a.holds(&|x: Var| b[x.0 as usize].0);
            if a_true {
                return prop(c, b);
            }
            let mut nb = b.clone();
            if prop(c, &mut nb).is_err() {
                // The consequent cannot hold, so the antecedent must not.
                if let Some(na) = a.negated() {
                    return prop(&na, b);
                }
                let a_fixed = a
                    .vars()
                    .iter()
                    .all(|x| b[x.0 as usize].0 == b[x.0 as usize].1);
                if a_fixed && a.holds(&|x: Var| b[x.0 as usize].0) {
                    return Err(Empty);
                }
            }
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scan_model_from_the_thesis() {
        // t_e = t_s + 1000 / speed, 1 ≤ speed ≤ 10 (section 5.4.4), with t_e ≤ 150.
        let mut s = Solver::new();
        let ts = s.new_var("ts", 0, 1000);
        let te = s.new_var("te", 0, 2000);
        let speed = s.new_var("speed", 1, 10);
        s.add(Constraint::Quotient {
            end: te,
            start: ts,
            amount: 1000,
            speed,
        });
        let deadline = s.add(Constraint::cmp(
            Linear::var(te),
            Cmp::Le,
            Linear::constant(150),
        ));
        match s.check() {
            Outcome::Satisfiable(v) => {
                assert!(v[te.0 as usize] <= 150);
                assert_eq!(
                    v[te.0 as usize] - v[ts.0 as usize],
                    ceil_div(1000, v[speed.0 as usize])
                );
            }
            o => panic!("{o:?}"),
        }
        s.remove(deadline);
        s.add(Constraint::cmp(
            Linear::var(te),
            Cmp::Le,
            Linear::constant(99),
        ));
        assert_eq!(
            s.check(),
            Outcome::Unsatisfiable,
            "at most speed 10: 100 time units"
        );
        assert_eq!(s.stats.checks, 2);
    }

    #[test]
    fn disjunction_and_implication() {
        let mut s = Solver::new();
        let x = s.new_var("x", 0, 10);
        let y = s.new_var("y", 0, 10);
        // x ≤ 2 or x ≥ 8; x ≥ 3 → y = 0 ... with y ≥ 1 forces x ≤ 2.
        s.add(Constraint::Or(vec![
            Constraint::cmp(Linear::var(x), Cmp::Le, Linear::constant(2)),
            Constraint::cmp(Linear::var(x), Cmp::Ge, Linear::constant(8)),
        ]));
        s.add(Constraint::Implies(
            Box::new(Constraint::cmp(
                Linear::var(x),
                Cmp::Ge,
                Linear::constant(3),
            )),
            Box::new(Constraint::cmp(
                Linear::var(y),
                Cmp::Eq,
                Linear::constant(0),
            )),
        ));
        s.add(Constraint::cmp(
            Linear::var(y),
            Cmp::Ge,
            Linear::constant(1),
        ));
        assert_eq!(s.check(), Outcome::Satisfiable(vec![0, 1]));
        s.add(Constraint::cmp(
            Linear::var(x),
            Cmp::Ge,
            Linear::constant(1),
        ));
        s.add(Constraint::cmp(
            Linear::var(x),
            Cmp::Ne,
            Linear::constant(1),
        ));
        assert_eq!(s.check(), Outcome::Satisfiable(vec![2, 1]));
    }
}
