//! The constraint model: integer variables with interval domains, linear constraints,
//! quotient (duration = amount / speed) constraints, disjunctions and implications.

use serde::{Deserialize, Serialize};

/// A variable of a [`crate::Solver`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Var(pub u32);

/// A comparison against zero.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Cmp {
    Le,
    Lt,
    Eq,
    Ne,
    Ge,
    Gt,
}

impl Cmp {
    /// The comparison that holds exactly when this one does not.
    pub fn negated(self) -> Cmp {
        match self {
            Cmp::Le => Cmp::Gt,
            Cmp::Lt => Cmp::Ge,
            Cmp::Eq => Cmp::Ne,
            Cmp::Ne => Cmp::Eq,
            Cmp::Ge => Cmp::Lt,
            Cmp::Gt => Cmp::Le,
        }
    }

    /// Does `v cmp 0` hold?
    pub fn holds(self, v: i64) -> bool {
        match self {
            Cmp::Le => v <= 0,
            Cmp::Lt => v < 0,
            Cmp::Eq => v == 0,
            Cmp::Ne => v != 0,
            Cmp::Ge => v >= 0,
            Cmp::Gt => v > 0,
        }
    }

    /// The operator's text.
    pub fn symbol(self) -> &'static str {
        match self {
            Cmp::Le => "<=",
            Cmp::Lt => "<",
            Cmp::Eq => "=",
            Cmp::Ne => "!=",
            Cmp::Ge => ">=",
            Cmp::Gt => ">",
        }
    }
}

/// `Σ coefficient·variable + constant`.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub struct Linear {
    pub terms: Vec<(i64, Var)>,
    pub constant: i64,
}

impl Linear {
    /// `x`.
    pub fn var(x: Var) -> Linear {
        Linear {
            terms: vec![(1, x)],
            constant: 0,
        }
    }

    /// A constant.
    pub fn constant(c: i64) -> Linear {
        Linear {
            terms: Vec::new(),
            constant: c,
        }
    }

    /// `self + k·other`, merging terms of the same variable, or `None` if a coefficient or
    /// the constant would overflow.
    pub fn checked_plus(mut self, k: i64, other: &Linear) -> Option<Linear> {
        for &(a, x) in &other.terms {
            let ka = k.checked_mul(a)?;
            match self.terms.iter_mut().find(|(_, y)| *y == x) {
                Some(t) => t.0 = t.0.checked_add(ka)?,
                None => self.terms.push((ka, x)),
            }
        }
        self.terms.retain(|(a, _)| *a != 0);
        self.constant = self.constant.checked_add(k.checked_mul(other.constant)?)?;
        Some(self)
    }

    /// `self + k·other`, merging terms of the same variable, saturating. For constraints
    /// already within [`crate::limits`] (instantiation checks them), where it is exact.
    pub fn plus(mut self, k: i64, other: &Linear) -> Linear {
        // Saturating: coefficients come from user text, and must not overflow.
        for &(a, x) in &other.terms {
            let ka = k.saturating_mul(a);
            match self.terms.iter_mut().find(|(_, y)| *y == x) {
                Some(t) => t.0 = t.0.saturating_add(ka),
                None => self.terms.push((ka, x)),
            }
        }
        self.terms.retain(|(a, _)| *a != 0);
        self.constant = self
            .constant
            .saturating_add(k.saturating_mul(other.constant));
        self
    }

    /// The value under an assignment, clamped to `i64` (computed exactly in `i128`, so
    /// its sign, which is what a comparison with zero asks, is always right).
    pub fn eval(&self, value: impl Fn(Var) -> i64) -> i64 {
        let v = self
            .terms
            .iter()
            .fold(i128::from(self.constant), |acc, &(a, x)| {
                acc.saturating_add(i128::from(a) * i128::from(value(x)))
            });
        v.clamp(i128::from(i64::MIN), i128::from(i64::MAX)) as i64
    }

    /// The variables.
    pub fn vars(&self) -> impl Iterator<Item = Var> + '_ {
        self.terms.iter().map(|(_, x)| *x)
    }
}

/// A constraint over solver variables.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub enum Constraint {
    /// `expr cmp 0`.
    Linear { expr: Linear, cmp: Cmp },
    /// `end - start = ceil(amount / speed)`, with `speed ≥ 1`: a duration set by a speed.
    Quotient {
        end: Var,
        start: Var,
        amount: i64,
        speed: Var,
    },
    /// At least one holds.
    Or(Vec<Constraint>),
    /// If the first holds, so does the second.
    Implies(Box<Constraint>, Box<Constraint>),
}

impl Constraint {
    /// `lhs cmp rhs`.
    pub fn cmp(lhs: Linear, cmp: Cmp, rhs: Linear) -> Constraint {
        Constraint::Linear {
            expr: lhs.plus(-1, &rhs),
            cmp,
        }
    }

    /// `x - y ≤ c`, the difference constraint.
    pub fn difference(x: Var, y: Var, c: i64) -> Constraint {
        Constraint::Linear {
            expr: Linear {
                terms: vec![(1, x), (-1, y)],
                constant: -c,
            },
            cmp: Cmp::Le,
        }
    }

    /// Does it hold under a full assignment?
    pub fn holds(&self, value: &impl Fn(Var) -> i64) -> bool {
        match self {
            Constraint::Linear { expr, cmp } => cmp.holds(expr.eval(value)),
            Constraint::Quotient {
                end,
                start,
                amount,
                speed,
            } => {
                let s = value(*speed);
                s >= 1 && value(*end).checked_sub(value(*start)) == Some(ceil_div(*amount, s))
            }
            Constraint::Or(cs) => cs.iter().any(|c| c.holds(value)),
            Constraint::Implies(a, b) => !a.holds(value) || b.holds(value),
        }
    }

    /// The variables it mentions (with repeats).
    pub fn vars(&self) -> Vec<Var> {
        match self {
            Constraint::Linear { expr, .. } => expr.vars().collect(),
            Constraint::Quotient {
                end, start, speed, ..
            } => vec![*end, *start, *speed],
            Constraint::Or(cs) => cs.iter().flat_map(Constraint::vars).collect(),
            Constraint::Implies(a, b) => a.vars().into_iter().chain(b.vars()).collect(),
        }
    }

    /// The constraint that holds exactly when this one does not, where one is linear.
    pub fn negated(&self) -> Option<Constraint> {
        match self {
            Constraint::Linear { expr, cmp } => Some(Constraint::Linear {
                expr: expr.clone(),
                cmp: cmp.negated(),
            }),
            _ => None,
        }
    }

    /// If this is a difference constraint `x - y ≤ c` (or a bound `x ≤ c`, `x ≥ c`), its
    /// parts as `(x, y, c)`, with `None` standing for the origin.
    pub fn as_difference(&self) -> Option<(Option<Var>, Option<Var>, i64)> {
        let Constraint::Linear { expr, cmp } = self else {
            return None;
        };
        let (expr, strict) = match cmp {
            Cmp::Le => (expr.clone(), 0),
            Cmp::Lt => (expr.clone(), 1),
            Cmp::Ge => (Linear::default().plus(-1, expr), 0),
            Cmp::Gt => (Linear::default().plus(-1, expr), 1),
            _ => return None,
        };
        let c = -expr.constant - strict;
        match expr.terms.as_slice() {
            [(1, x), (-1, y)] => Some((Some(*x), Some(*y), c)),
            [(-1, y), (1, x)] => Some((Some(*x), Some(*y), c)),
            [(1, x)] => Some((Some(*x), None, c)),
            [(-1, y)] => Some((None, Some(*y), c)),
            _ => None,
        }
    }
}

/// `ceil(a / b)` for `b != 0`, clamped to `i64` (only `i64::MIN / -1` leaves it); `b = 0`
/// gives `i64::MAX` for `a ≥ 0` and `i64::MIN` otherwise. Never panics.
pub fn ceil_div(a: i64, b: i64) -> i64 {
    let q = -floor_div_wide(-i128::from(a), i128::from(b));
    q.clamp(i128::from(i64::MIN), i128::from(i64::MAX)) as i64
}

/// `floor(a / b)` for `b != 0`, clamped to `i64` (only `i64::MIN / -1` leaves it); `b = 0`
/// gives `i64::MAX` for `a ≥ 0` and `i64::MIN` otherwise. Never panics.
pub fn floor_div(a: i64, b: i64) -> i64 {
    floor_div_wide(i128::from(a), i128::from(b)).clamp(i128::from(i64::MIN), i128::from(i64::MAX))
        as i64
}

/// `floor(a / b)` on values from `i64`, where nothing overflows.
fn floor_div_wide(a: i128, b: i128) -> i128 {
    if b == 0 {
        return if a >= 0 { i128::MAX } else { i128::MIN };
    }
    let q = a / b;
    if a % b != 0 && ((a < 0) != (b < 0)) {
        q - 1
    } else {
        q
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn divisions_are_exact_and_never_panic() {
        for (a, b) in [(7, 2), (-7, 2), (7, -2), (-7, -2), (6, 3), (-6, 3), (0, 5)] {
            let exact = (a as f64 / b as f64).floor() as i64;
            assert_eq!(floor_div(a, b), exact, "{a}/{b}");
            assert_eq!(
                ceil_div(a, b),
                (a as f64 / b as f64).ceil() as i64,
                "{a}/{b}"
            );
        }
        // The repros of issue 10: these used to panic.
        assert_eq!(floor_div(i64::MIN, -1), i64::MAX);
        assert_eq!(ceil_div(i64::MIN, -1), i64::MAX);
        assert_eq!(floor_div(i64::MIN, 1), i64::MIN);
        assert_eq!(ceil_div(i64::MAX, 2), i64::MAX / 2 + 1);
        assert_eq!(floor_div(5, 0), i64::MAX);
        assert_eq!(ceil_div(-5, 0), i64::MIN);
    }

    #[test]
    fn checked_plus_refuses_overflow_and_eval_keeps_the_sign() {
        let x = Var(0);
        let big = Linear {
            terms: vec![(i64::MAX, x)],
            constant: i64::MAX,
        };
        assert!(big.clone().checked_plus(1, &big).is_none());
        let min = Linear {
            terms: vec![(i64::MIN, x)],
            constant: 0,
        };
        assert!(Linear::default().checked_plus(-1, &min).is_none());
        let sum = Linear {
            terms: vec![(i64::MAX, x), (i64::MAX, Var(1))],
            constant: 0,
        };
        assert_eq!(sum.eval(|_| i64::MAX), i64::MAX);
        let diff = Linear {
            terms: vec![(i64::MAX, x), (-i64::MAX, Var(1))],
            constant: -1,
        };
        assert!(Cmp::Lt.holds(diff.eval(|_| i64::MAX)));
    }
}
