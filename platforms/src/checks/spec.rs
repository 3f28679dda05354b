//! A scenario's platforms as the checker models them: read from the scenario file's
//! specification (places, platforms' start, attributes and capabilities, each capability's
//! `duration` expression, `ends_at` and `exclusive`) by code of its own, not the planner's
//! (`crate::scenario`). The expression language is the one the scenario format documents:
//! integers, attribute and parameter names, `+ - * /` (integer division rounding down),
//! parentheses, and the state functions `travel(Place)` (the distance from where the
//! platform is over its `max_speed`, rounded up), `distance(Place)`, `distance(A, B)`
//! (rounded up) and `size(Place)` (rounded). A checker that reused the planner's durations
//! would accept whatever the planner got wrong; this one must agree with the format.

use std::collections::BTreeMap;

use rade_tst::{Arg, Node, PlatformModel, Task};

use crate::scenario::Scenario;

/// An expression of a capability's `duration`.
#[derive(Debug, Clone, PartialEq)]
enum E {
    Num(i128),
    Name(String),
    Call(String, Vec<String>),
    Bin(char, Box<E>, Box<E>),
    Neg(Box<E>),
}

/// Reads an expression; the error says at which byte and what was there.
fn parse(text: &str) -> Result<E, String> {
    let mut p = Parser {
        s: text.as_bytes(),
        i: 0,
    };
    let e = p.sum()?;
    p.blank();
    if p.i < p.s.len() {
        return Err(format!("byte {}: unexpected {:?}", p.i, p.s[p.i] as char));
    }
    Ok(e)
}

struct Parser<'s> {
    s: &'s [u8],
    i: usize,
}

impl Parser<'_> {
    fn blank(&mut self) {
        while self.i < self.s.len() && self.s[self.i].is_ascii_whitespace() {
            self.i += 1;
        }
    }

    fn peek(&mut self) -> Option<u8> {
        self.blank();
        self.s.get(self.i).copied()
    }

    fn sum(&mut self) -> Result<E, String> {
        let mut e = self.product()?;
        while let Some(c @ (b'+' | b'-')) = self.peek() {
            self.i += 1;
            e = E::Bin(c as char, Box::new(e), Box::new(self.product()?));
        }
        Ok(e)
    }

    fn product(&mut self) -> Result<E, String> {
        let mut e = self.atom()?;
        while let Some(c @ (b'*' | b'/')) = self.peek() {
            self.i += 1;
            e = E::Bin(c as char, Box::new(e), Box::new(self.atom()?));
        }
        Ok(e)
    }

    fn word(&mut self) -> String {
        let start = self.i;
        while self.i < self.s.len()
            && (self.s[self.i].is_ascii_alphanumeric() || self.s[self.i] == b'_')
        {
            self.i += 1;
        }
        String::from_utf8_lossy(&self.s[start..self.i]).into_owned()
    }

    fn atom(&mut self) -> Result<E, String> {
        match self.peek() {
            Some(b'(') => {
                self.i += 1;
                let e = self.sum()?;
                if self.peek() != Some(b')') {
                    return Err(format!("byte {}: expected )", self.i));
                }
                self.i += 1;
                Ok(e)
            }
            Some(b'-') => {
                self.i += 1;
                Ok(E::Neg(Box::new(self.atom()?)))
            }
            Some(c) if c.is_ascii_digit() => {
                let w = self.word();
                w.parse()
                    .map(E::Num)
                    .map_err(|_| format!("{w:?} is not an integer"))
            }
            Some(c) if c.is_ascii_alphabetic() || c == b'_' => {
                let name = self.word();
                if self.peek() != Some(b'(') {
                    return Ok(E::Name(name));
                }
                self.i += 1;
                let mut args = Vec::new();
                loop {
                    self.blank();
                    args.push(self.word());
                    match self.peek() {
                        Some(b',') => self.i += 1,
                        Some(b')') => {
                            self.i += 1;
                            break;
                        }
                        _ => return Err(format!("byte {}: expected , or )", self.i)),
                    }
                }
                Ok(E::Call(name, args))
            }
            other => Err(format!(
                "byte {}: expected a number, a name or (, found {:?}",
                self.i,
                other.map(|c| c as char)
            )),
        }
    }
}

/// The scenario's platforms, modelled from its specification.
#[derive(Debug)]
pub struct SpecModel<'a> {
    scenario: &'a Scenario,
    durations: BTreeMap<String, Result<E, String>>,
}

impl<'a> SpecModel<'a> {
    /// The model of `scenario`'s specification (a capability whose `duration` does not
    /// parse makes every action of it take forever, which no report can keep).
    pub fn new(scenario: &'a Scenario) -> Self {
        let durations = scenario
            .capabilities
            .iter()
            .map(|(name, c)| (name.clone(), parse(&c.duration)))
            .collect();
        SpecModel {
            scenario,
            durations,
        }
    }

    /// Where a platform is after `n`, if `n`'s capability names the place.
    fn end_place(&self, n: &Node) -> Option<[f64; 2]> {
        let cap = self.scenario.capabilities.get(n.kind())?;
        let param = cap.ends_at.as_ref()?;
        let at = cap.params.iter().position(|x| x == param)?;
        let Task::Action { args, .. } = &n.task else {
            return None;
        };
        match args.get(at)? {
            Arg::Name(place) | Arg::Str(place) => self.scenario.places.get(place).map(|p| p.at),
            Arg::Num(_) => None,
        }
    }

    fn position(&self, p: usize, history: &[&Node]) -> [f64; 2] {
        history
            .iter()
            .fold(self.scenario.platforms[p].start, |pos, n| {
                self.end_place(n).unwrap_or(pos)
            })
    }

    /// Leaf `n`'s least duration on `p` starting at `pos`; `None` if the specification
    /// cannot say (then nothing is least enough).
    fn duration_at(&self, p: usize, pos: [f64; 2], n: &Node) -> Option<i64> {
        let Some(expr) = self.durations.get(n.kind()) else {
            // No resource model: the action takes no time.
            return Some(0);
        };
        let expr = expr.as_ref().ok()?;
        let cap = self.scenario.capabilities.get(n.kind())?;
        let Task::Action { args, .. } = &n.task else {
            return Some(0);
        };
        let bound: BTreeMap<&str, &Arg> = cap.params.iter().map(String::as_str).zip(args).collect();
        let platform = &self.scenario.platforms[p];
        let place = |name: &str| {
            let name = match bound.get(name) {
                Some(Arg::Name(v) | Arg::Str(v)) => v.as_str(),
                Some(Arg::Num(_)) => return None,
                None => name,
            };
            self.scenario.places.get(name)
        };
        let up = |x: f64| (x - 1e-9).ceil().max(0.0) as i128;
        let hypot = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
        fn eval(
            e: &E,
            name: &dyn Fn(&str) -> Option<i128>,
            call: &dyn Fn(&str, &[String]) -> Option<i128>,
        ) -> Option<i128> {
            Some(match e {
                E::Num(x) => *x,
                E::Name(n) => name(n)?,
                E::Call(f, a) => call(f, a)?,
                E::Neg(x) => -eval(x, name, call)?,
                E::Bin(op, a, b) => {
                    let (a, b) = (eval(a, name, call)?, eval(b, name, call)?);
                    match op {
                        '+' => a.checked_add(b)?,
                        '-' => a.checked_sub(b)?,
                        '*' => a.checked_mul(b)?,
                        _ => a.checked_div_euclid(b).map(|q| {
                            // Rounding down for negative divisors too.
                            if b < 0 && a.rem_euclid(b) != 0 {
                                q - 1
                            } else {
                                q
                            }
                        })?,
                    }
                }
            })
        }
        let name = |n: &str| match bound.get(n) {
            Some(Arg::Num(x)) => Some(i128::from(*x)),
            _ => platform.attributes.get(n).map(|v| v.round() as i128),
        };
        let call = |f: &str, a: &[String]| match (f, a) {
            ("travel", [x]) => {
                let v = platform
                    .attributes
                    .get("max_speed")
                    .copied()
                    .filter(|v| *v > 0.0)?;
                Some(up(hypot(place(x)?.at, pos) / v))
            }
            ("distance", [x]) => Some(up(hypot(place(x)?.at, pos))),
            ("distance", [x, y]) => Some(up(hypot(place(x)?.at, place(y)?.at))),
            ("size", [x]) => Some(place(x)?.size.round() as i128),
            _ => None,
        };
        let d = eval(expr, &name, &call)?;
        i64::try_from(d.max(0)).ok()
    }
}

impl PlatformModel for SpecModel<'_> {
    fn platforms(&self) -> usize {
        self.scenario.platforms.len()
    }
    fn name(&self, p: usize) -> &str {
        &self.scenario.platforms[p].id
    }
    fn capabilities(&self, p: usize) -> Vec<String> {
        self.scenario.platforms[p].capabilities.clone()
    }
    fn capable(&self, p: usize, node: &Node) -> bool {
        let want = if node.is_leaf() {
            node.kind()
        } else {
            crate::carrier::COORDINATE
        };
        self.scenario.platforms[p]
            .capabilities
            .iter()
            .any(|c| c == want)
    }
    fn duration(&self, p: usize, history: &[&Node], node: &Node) -> i64 {
        self.duration_at(p, self.position(p, history), node)
            .unwrap_or(i64::MAX)
    }
    fn min_duration(&self, _node: &Node) -> i64 {
        0
    }
    fn exclusive(&self, node: &Node) -> bool {
        self.scenario
            .capabilities
            .get(node.kind())
            .is_none_or(|c| c.exclusive)
    }
    fn exact_duration_after(&self, p: usize, prev: &Node, node: &Node) -> Option<i64> {
        self.duration_at(p, self.end_place(prev)?, node)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn expressions_read_and_refuse_as_the_format_says() {
        assert_eq!(
            parse("travel(Area) + size(Area) / (coverage * max_speed)"),
            Ok(E::Bin(
                '+',
                Box::new(E::Call("travel".into(), vec!["Area".into()])),
                Box::new(E::Bin(
                    '/',
                    Box::new(E::Call("size".into(), vec!["Area".into()])),
                    Box::new(E::Bin(
                        '*',
                        Box::new(E::Name("coverage".into())),
                        Box::new(E::Name("max_speed".into()))
                    ))
                ))
            ))
        );
        assert!(parse("travel(Area").is_err());
        assert!(parse("1 +").is_err());
        assert!(parse("2 3").is_err());
    }

    #[test]
    fn durations_follow_the_specification_not_the_planner() {
        let text = include_str!("../../data/scenarios/section_5_4_9.json");
        let loaded = Scenario::load(text).expect("loads");
        let spec = SpecModel::new(&loaded.scenario);
        let order = loaded.tst.walk();
        let leaf = |n: &str| *order.iter().find(|x| x.name == n).expect("node");
        // P1 (speed 1, coverage 5) at AreaB: AreaA is 100 away, its size 10: 100 + 10/5.
        assert_eq!(spec.duration(1, &[], leaf("tau2")), 102);
        // P0 (speed 10, coverage 1) from 1025: AreaB is 925 away (93 rounded up) + 90/10.
        assert_eq!(spec.duration(0, &[], leaf("tau3")), 93 + 9);
        // After scanning AreaB, Dest4 is 120 away: 12 at speed 10.
        assert_eq!(spec.duration(0, &[leaf("tau3")], leaf("tau4")), 12);
        assert_eq!(
            spec.exact_duration_after(0, leaf("tau3"), leaf("tau4")),
            Some(12)
        );
        // The planner agrees on every leaf, platform and previous task here.
        for p in 0..2 {
            for n in order.iter().filter(|n| n.is_leaf()) {
                assert_eq!(
                    spec.duration(p, &[], n),
                    loaded.duration(p, &[], n),
                    "{}",
                    n.name
                );
                for prev in order.iter().filter(|n| n.is_leaf()) {
                    assert_eq!(spec.duration(p, &[prev], n), loaded.duration(p, &[prev], n));
                }
            }
        }
    }
}
