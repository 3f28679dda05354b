//! Constraint expressions, as TST `where` clauses and capability resource models write
//! them, and their instantiation into model constraints.
//!
//! An expression may name variables, named constants, and *functions of platform state*
//! such as `distance(pos, Dest4)` or `area(AreaA)`: a constraint with such calls is an
//! *abstract* constraint (thesis section 5.3.1). [`instantiate`] evaluates the calls and
//! constants through an [`Env`] (the platform's current state), and turns the result into a
//! *concrete* [`Constraint`]: linear, or the duration form `te = ts + amount / speed`.

use std::fmt;

use serde::{Deserialize, Serialize};

use crate::limits::{MAX_COEFFICIENT, MAX_TIME};
use crate::model::{Cmp, Constraint, Linear, Var};

/// An arithmetic operator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Op {
    Add,
    Sub,
    Mul,
    Div,
}

impl Op {
    /// The operator's text.
    pub fn symbol(self) -> char {
        match self {
            Op::Add => '+',
            Op::Sub => '-',
            Op::Mul => '*',
            Op::Div => '/',
        }
    }
}

/// An arithmetic expression.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Expr {
    Num(i64),
    /// A variable or named constant (`TS2`, `Speed`, `N1.TE`).
    Name(String),
    Neg(Box<Expr>),
    Bin(Op, Box<Expr>, Box<Expr>),
    /// A function of platform state.
    Call(String, Vec<Expr>),
}

/// `lhs cmp rhs`.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Relation {
    pub lhs: Expr,
    pub cmp: Cmp,
    pub rhs: Expr,
}

impl Expr {
    /// `a op b`.
    pub fn bin(op: Op, a: Expr, b: Expr) -> Expr {
        Expr::Bin(op, Box::new(a), Box::new(b))
    }

    /// A name.
    pub fn name(s: impl Into<String>) -> Expr {
        Expr::Name(s.into())
    }

    /// Every name it mentions (function names excluded).
    pub fn names(&self, out: &mut Vec<String>) {
        match self {
            Expr::Num(_) => {}
            Expr::Name(n) => out.push(n.clone()),
            Expr::Neg(e) => e.names(out),
            Expr::Bin(_, a, b) => {
                a.names(out);
                b.names(out);
            }
            Expr::Call(_, args) => args.iter().for_each(|a| a.names(out)),
        }
    }

    /// Renames every name `n` for which `f(n)` gives a new one (a plan's variables made the
    /// goal's, a loop body's made an iteration's).
    pub fn rename(&mut self, f: &dyn Fn(&str) -> Option<String>) {
        match self {
            Expr::Num(_) => {}
            Expr::Name(n) => {
                if let Some(m) = f(n) {
                    *n = m;
                }
            }
            Expr::Neg(e) => e.rename(f),
            Expr::Bin(_, a, b) => {
                a.rename(f);
                b.rename(f);
            }
            Expr::Call(_, args) => args.iter_mut().for_each(|a| a.rename(f)),
        }
    }

    /// Does it contain a function call (is it abstract)?
    pub fn is_abstract(&self) -> bool {
        match self {
            Expr::Call(..) => true,
            Expr::Num(_) | Expr::Name(_) => false,
            Expr::Neg(e) => e.is_abstract(),
            Expr::Bin(_, a, b) => a.is_abstract() || b.is_abstract(),
        }
    }

    fn prec(&self) -> u8 {
        match self {
            Expr::Bin(Op::Add | Op::Sub, ..) => 1,
            Expr::Bin(Op::Mul | Op::Div, ..) => 2,
            _ => 3,
        }
    }
}

impl fmt::Display for Expr {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Expr::Num(n) if *n < 0 => write!(f, "({n})"),
            Expr::Num(n) => write!(f, "{n}"),
            Expr::Name(n) => f.write_str(n),
            Expr::Neg(e) => {
                if e.prec() < 3 {
                    write!(f, "-({e})")
                } else {
                    write!(f, "-{e}")
                }
            }
            Expr::Bin(op, a, b) => {
                let p = self.prec();
                if a.prec() < p {
                    write!(f, "({a})")?;
                } else {
                    write!(f, "{a}")?;
                }
                write!(f, " {} ", op.symbol())?;
                // Operators group to the left, so a right operand of equal precedence is
                // parenthesised: the printed text reads back as the same tree.
                if b.prec() <= p && matches!(**b, Expr::Bin(..)) {
                    write!(f, "({b})")
                } else {
                    write!(f, "{b}")
                }
            }
            Expr::Call(name, args) => {
                write!(f, "{name}(")?;
                for (i, a) in args.iter().enumerate() {
                    if i > 0 {
                        f.write_str(", ")?;
                    }
                    write!(f, "{a}")?;
                }
                f.write_str(")")
            }
        }
    }
}

impl fmt::Display for Relation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} {} {}", self.lhs, self.cmp.symbol(), self.rhs)
    }
}

/// An argument of a state function: a number, or a name that is neither a variable nor a
/// constant (an area, a destination).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Arg {
    Num(i64),
    Name(String),
}

/// What names and functions mean where a constraint is instantiated.
pub trait Env {
    /// The solver variable `name` denotes, if any.
    fn var(&self, name: &str) -> Option<Var>;
    /// The value of a named constant, if `name` is one.
    fn constant(&self, _name: &str) -> Option<i64> {
        None
    }
    /// Evaluates a function of platform state.
    fn call(&self, name: &str, _args: &[Arg]) -> Result<i64, String> {
        Err(format!("no state function `{name}` here"))
    }
}

/// Why a constraint could not be made concrete.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum InstantiateError {
    #[error("unknown name `{0}`: neither a variable nor a constant in scope")]
    UnknownName(String),
    #[error("`{call}` failed: {reason}")]
    Call { call: String, reason: String },
    #[error("`{0}` is not linear (only constant factors, and amount/speed in `te = ts + amount / speed`)")]
    NonLinear(String),
    #[error("division by zero in `{0}`")]
    DivisionByZero(String),
    #[error("`{0}` overflows 64-bit arithmetic")]
    Overflow(String),
    #[error("{what} {value} in `{expr}` is outside rade's limit of ±{limit}")]
    OutOfLimits {
        what: &'static str,
        value: i64,
        limit: i64,
        expr: String,
    },
}

#[derive(Debug, Clone)]
enum Term {
    Lin(Linear),
    /// `lin + sign·amount/speed`.
    WithQuotient {
        lin: Linear,
        sign: i64,
        amount: i64,
        speed: Var,
    },
}

fn constant_of(t: &Term) -> Option<i64> {
    match t {
        Term::Lin(l) if l.terms.is_empty() => Some(l.constant),
        _ => None,
    }
}

fn term(e: &Expr, env: &dyn Env) -> Result<Term, InstantiateError> {
    let nl = || InstantiateError::NonLinear(e.to_string());
    let over = || InstantiateError::Overflow(e.to_string());
    let plus = |x: Linear, k: i64, y: &Linear| x.checked_plus(k, y).ok_or_else(over);
    Ok(match e {
        Expr::Num(n) => Term::Lin(Linear::constant(*n)),
        Expr::Name(n) => match (env.var(n), env.constant(n)) {
            (Some(v), _) => Term::Lin(Linear::var(v)),
            (None, Some(c)) => Term::Lin(Linear::constant(c)),
            _ => return Err(InstantiateError::UnknownName(n.clone())),
        },
        Expr::Neg(a) => match term(a, env)? {
            Term::Lin(l) => Term::Lin(plus(Linear::default(), -1, &l)?),
            Term::WithQuotient {
                lin,
                sign,
                amount,
                speed,
            } => Term::WithQuotient {
                lin: plus(Linear::default(), -1, &lin)?,
                sign: -sign,
                amount,
                speed,
            },
        },
        Expr::Call(name, args) => {
            let mut vals = Vec::with_capacity(args.len());
            for a in args {
                match a {
                    Expr::Name(n) if env.var(n).is_none() && env.constant(n).is_none() => {
                        vals.push(Arg::Name(n.clone()))
                    }
                    other => match constant_of(&term(other, env)?) {
                        Some(c) => vals.push(Arg::Num(c)),
                        None => return Err(InstantiateError::NonLinear(e.to_string())),
                    },
                }
            }
            let v = env
                .call(name, &vals)
                .map_err(|reason| InstantiateError::Call {
                    call: e.to_string(),
                    reason,
                })?;
            Term::Lin(Linear::constant(v))
        }
        Expr::Bin(op, a, b) => {
            let (ta, tb) = (term(a, env)?, term(b, env)?);
            match op {
                Op::Add | Op::Sub => {
                    let k = if *op == Op::Add { 1 } else { -1 };
                    match (ta, tb) {
                        (Term::Lin(x), Term::Lin(y)) => Term::Lin(plus(x, k, &y)?),
                        (
                            Term::WithQuotient {
                                lin,
                                sign,
                                amount,
                                speed,
                            },
                            Term::Lin(y),
                        ) => Term::WithQuotient {
                            lin: plus(lin, k, &y)?,
                            sign,
                            amount,
                            speed,
                        },
                        (
                            Term::Lin(x),
                            Term::WithQuotient {
                                lin,
                                sign,
                                amount,
                                speed,
                            },
                        ) => Term::WithQuotient {
                            lin: plus(x, k, &lin)?,
                            sign: k * sign,
                            amount,
                            speed,
                        },
                        _ => return Err(nl()),
                    }
                }
                Op::Mul => match (constant_of(&ta), constant_of(&tb), ta, tb) {
                    (Some(c), _, _, Term::Lin(y)) | (_, Some(c), Term::Lin(y), _) => {
                        Term::Lin(plus(Linear::default(), c, &y)?)
                    }
                    _ => return Err(nl()),
                },
                Op::Div => match (ta, constant_of(&tb), tb) {
                    (_, Some(0), _) => return Err(InstantiateError::DivisionByZero(e.to_string())),
                    (Term::Lin(x), Some(c), _) => {
                        if x.terms.is_empty() {
                            // Rounds down; `i64::MIN / -1` is the one quotient that
                            // does not fit.
                            if x.constant == i64::MIN && c == -1 {
                                return Err(over());
                            }
                            Term::Lin(Linear::constant(crate::model::floor_div(x.constant, c)))
                        } else if x.terms.iter().all(|(a, _)| a.checked_rem(c) == Some(0))
                            && x.constant.checked_rem(c) == Some(0)
                        {
                            let mut terms = Vec::with_capacity(x.terms.len());
                            for &(a, v) in &x.terms {
                                terms.push((a.checked_div(c).ok_or_else(over)?, v));
                            }
                            Term::Lin(Linear {
                                terms,
                                constant: x.constant.checked_div(c).ok_or_else(over)?,
                            })
                        } else {
                            return Err(nl());
                        }
                    }
                    (Term::Lin(x), None, Term::Lin(y))
                        if x.terms.is_empty()
                            && y.terms.len() == 1
                            && y.terms[0].0 == 1
                            && y.constant == 0 =>
                    {
                        Term::WithQuotient {
                            lin: Linear::default(),
                            sign: 1,
                            amount: x.constant,
                            speed: y.terms[0].1,
                        }
                    }
                    _ => return Err(nl()),
                },
            }
        }
    })
}

/// Evaluates an expression that must come out as a number once its names and state
/// functions are looked up (a duration model, say). Integer division rounds down.
pub fn evaluate(e: &Expr, env: &dyn Env) -> Result<i64, InstantiateError> {
    match term(e, env)? {
        Term::Lin(l) if l.terms.is_empty() => within(e, "the value", l.constant, MAX_TIME),
        _ => Err(InstantiateError::NonLinear(format!(
            "{e} (it must be a number here, not depend on variables)"
        ))),
    }
}

/// `value` if its magnitude is at most `limit`.
fn within(
    e: &dyn fmt::Display,
    what: &'static str,
    value: i64,
    limit: i64,
) -> Result<i64, InstantiateError> {
    if (-limit..=limit).contains(&value) {
        Ok(value)
    } else {
        Err(InstantiateError::OutOfLimits {
            what,
            value,
            limit,
            expr: e.to_string(),
        })
    }
}

/// Checks a linear form against [`crate::limits`]: its constant within `±MAX_TIME`, its
/// coefficients within `±MAX_COEFFICIENT`.
fn linear_within(rel: &Relation, l: &Linear) -> Result<(), InstantiateError> {
    within(rel, "the constant", l.constant, MAX_TIME)?;
    for &(a, _) in &l.terms {
        within(rel, "a coefficient", a, MAX_COEFFICIENT)?;
    }
    Ok(())
}

/// Instantiates a relation into a concrete constraint. Arithmetic is exact: a step that
/// would overflow is [`InstantiateError::Overflow`], and a result outside
/// [`crate::limits`] is [`InstantiateError::OutOfLimits`], so every constraint it returns
/// can be summed and compared without overflow downstream.
pub fn instantiate(rel: &Relation, env: &dyn Env) -> Result<Constraint, InstantiateError> {
    let diff = Expr::bin(Op::Sub, rel.lhs.clone(), rel.rhs.clone());
    match term(&diff, env)? {
        Term::Lin(expr) => {
            linear_within(rel, &expr)?;
            Ok(Constraint::Linear { expr, cmp: rel.cmp })
        }
        Term::WithQuotient {
            lin,
            sign,
            amount,
            speed,
        } => {
            // lin + sign·amount/speed = 0 with lin = ±(end - start): end = start + amount/speed.
            let lin = if sign < 0 {
                lin
            } else {
                Linear::default()
                    .checked_plus(-1, &lin)
                    .ok_or_else(|| InstantiateError::Overflow(rel.to_string()))?
            };
            linear_within(rel, &lin)?;
            within(rel, "the amount", amount, MAX_TIME)?;
            let end = lin.terms.iter().find(|(a, _)| *a == 1).map(|t| t.1);
            let start = lin.terms.iter().find(|(a, _)| *a == -1).map(|t| t.1);
            match (rel.cmp, end, start, lin.terms.len(), lin.constant) {
                (Cmp::Eq, Some(end), Some(start), 2, 0) => Ok(Constraint::Quotient {
                    end,
                    start,
                    amount,
                    speed,
                }),
                _ => Err(InstantiateError::NonLinear(rel.to_string())),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    struct Uav {
        vars: HashMap<&'static str, Var>,
    }
    impl Env for Uav {
        fn var(&self, n: &str) -> Option<Var> {
            self.vars.get(n).copied()
        }
        fn constant(&self, n: &str) -> Option<i64> {
            (n == "scan_coverage").then_some(10)
        }
        fn call(&self, name: &str, args: &[Arg]) -> Result<i64, String> {
            match (name, args) {
                ("area", [Arg::Name(a)]) if a == "AreaA" => Ok(10_000),
                _ => Err("unknown area".into()),
            }
        }
    }

    #[test]
    fn abstract_scan_model_becomes_concrete() {
        // te = ts + area(AreaA) / (scan_coverage * speed) is written by rade as
        // te = ts + (area(AreaA) / scan_coverage) / speed.
        let env = Uav {
            vars: [("ts", Var(0)), ("te", Var(1)), ("speed", Var(2))].into(),
        };
        let rel = Relation {
            lhs: Expr::name("te"),
            cmp: Cmp::Eq,
            rhs: Expr::bin(
                Op::Add,
                Expr::name("ts"),
                Expr::bin(
                    Op::Div,
                    Expr::bin(
                        Op::Div,
                        Expr::Call("area".into(), vec![Expr::name("AreaA")]),
                        Expr::name("scan_coverage"),
                    ),
                    Expr::name("speed"),
                ),
            ),
        };
        assert!(rel.lhs.is_abstract() || rel.rhs.is_abstract());
        assert_eq!(
            instantiate(&rel, &env),
            Ok(Constraint::Quotient {
                end: Var(1),
                start: Var(0),
                amount: 1000,
                speed: Var(2)
            })
        );
        let bad = Relation {
            lhs: Expr::bin(Op::Mul, Expr::name("ts"), Expr::name("te")),
            cmp: Cmp::Le,
            rhs: Expr::Num(3),
        };
        assert!(matches!(
            instantiate(&bad, &env),
            Err(InstantiateError::NonLinear(_))
        ));
        let unknown = Relation {
            lhs: Expr::name("zz"),
            cmp: Cmp::Le,
            rhs: Expr::Num(3),
        };
        assert_eq!(
            instantiate(&unknown, &env),
            Err(InstantiateError::UnknownName("zz".into()))
        );
        let call = Relation {
            lhs: Expr::name("ts"),
            cmp: Cmp::Le,
            rhs: Expr::Call("area".into(), vec![Expr::name("Nowhere")]),
        };
        assert!(matches!(
            instantiate(&call, &env),
            Err(InstantiateError::Call { .. })
        ));
    }

    #[test]
    fn overflow_and_out_of_limit_numbers_are_errors() {
        struct NoEnv;
        impl Env for NoEnv {
            fn var(&self, n: &str) -> Option<Var> {
                (n == "x").then_some(Var(0))
            }
        }
        let n = |v: i64| Expr::Num(v);
        let sub = |a, b| Expr::bin(Op::Sub, a, b);
        let rel = |rhs| Relation {
            lhs: Expr::name("x"),
            cmp: Cmp::Le,
            rhs,
        };
        // The repro: (0 - MAX - MAX) / (0 - 1) used to panic in `%`.
        let m = i64::MAX;
        let e = Expr::bin(Op::Div, sub(sub(n(0), n(m)), n(m)), sub(n(0), n(1)));
        assert!(matches!(
            instantiate(&rel(e), &NoEnv),
            Err(InstantiateError::Overflow(_))
        ));
        let e = Expr::bin(Op::Div, sub(n(-m), n(1)), n(-1));
        assert!(matches!(
            instantiate(&rel(e), &NoEnv),
            Err(InstantiateError::Overflow(_))
        ));
        let e = Expr::bin(Op::Mul, n(m), Expr::name("x"));
        assert!(matches!(
            instantiate(&rel(e), &NoEnv),
            Err(InstantiateError::OutOfLimits {
                what: "a coefficient",
                ..
            })
        ));
        let big = crate::limits::MAX_TIME + 1;
        assert!(matches!(
            instantiate(&rel(n(big)), &NoEnv),
            Err(InstantiateError::OutOfLimits {
                what: "the constant",
                ..
            })
        ));
        assert!(matches!(
            evaluate(&n(big), &NoEnv),
            Err(InstantiateError::OutOfLimits { .. })
        ));
        assert!(instantiate(&rel(n(crate::limits::MAX_TIME)), &NoEnv).is_ok());
    }

    #[test]
    fn display_parenthesises_only_where_needed() {
        let e = Expr::bin(
            Op::Sub,
            Expr::name("a"),
            Expr::bin(Op::Sub, Expr::name("b"), Expr::Num(1)),
        );
        assert_eq!(e.to_string(), "a - (b - 1)");
        let e = Expr::bin(
            Op::Mul,
            Expr::bin(Op::Add, Expr::name("a"), Expr::Num(2)),
            Expr::name("b"),
        );
        assert_eq!(e.to_string(), "(a + 2) * b");
    }
}
