//! Monitoring an execution (thesis section 4.2, step 4: "while executing the mission,
//! constraints are monitored and their parameterization might be changed to avoid
//! violations on the fly") as a plain value: [`Monitor`], kept by whoever started the
//! mission (the operator's delegation agent), asked by an execution agent whose action will
//! end past its booked end even at its best ([`rade_tst::LeafRun::Late`]).
//!
//! A late action has already done what its own platform can (flown faster within its speed
//! range). What is left is a later end, and with it a later start for what follows. The
//! monitor lets the delay stand when the mission's constraints still hold on the schedule
//! it predicts: every node from the mission's start by the execution's own semantics (a
//! sequence's children one after the other, a concurrent node's at once, a composite ending
//! with its last child, each platform's elementary nodes in booking order, none before its
//! booked start), with the actual times of the delays it let stand in the late action's
//! past, the late action at its asked end, and every other action at its booked duration.
//! Every `where` relation and structural constraint of the TST ([`rade_tst::derive`]) is
//! evaluated on those times;
//! the first one broken refuses the delay, with the relation and its values, and the action
//! fails at its booked end as before (the mission is then repaired). What follows a delay
//! that stood asks again when it in turn ends past its booked end: it is predicted with
//! the delays already let stand in its past (what happened before it started). Delays in
//! branches that run beside it are not counted: whether their question came first is the
//! order of arrival, and counting them would make the answer, and with it the repair,
//! depend on it (`--threads`, processes). Sound for what the TSTs' constraints are made
//! of: precedences and containment the execution keeps by itself, and deadlines on a
//! composite's end, which is the latest of its branches' ends, each branch's delay judged
//! with the others at their plan and what follows both judged with both when it in turn
//! is late. A relation between two side-by-side branches' times (not used by any shipped
//! mission) is judged for each delay alone, and the independent check says if together
//! they broke it. The allocation's bound is not a constraint here: a repair does not keep
//! it either (`delegation/repair.rs`), so a delay past it stands, and says so.
//!
//! Why not a decoupled slack per node, given to each platform at hand-over: a composite's
//! times are the maximum of its children's, so a box of independent windows is either
//! empty or lets one platform's delay break another's constraint; and an action that ends
//! early (a disturbance runs both ways) would invalidate any window built on planned
//! ends. A prediction per late action costs one request and a walk of the TST.
//!
//! What is not monitored: relations over names other than the nodes' times (a platform's
//! speed, say: its own resource model keeps those), and the actual times of actions that
//! ended early or on time, which the monitor is not told (they are predicted at their
//! booked durations, which starts nothing earlier: an action never starts before its booked
//! start). The independent check (`rade report check`) re-validates every relation on the
//! actual times afterwards.

use std::collections::HashMap;

use rade_constraints::expr::{evaluate, Env, Relation};
use rade_constraints::Cmp;
use rade_tst::{Node, Task};

use crate::Entry;

/// One late action and what was done about it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Deviation {
    pub node: String,
    pub platform: String,
    /// Its booked start and end.
    pub planned_start: i64,
    pub planned_end: i64,
    /// When it started and when it ends (at its best).
    pub start: i64,
    pub end: i64,
    /// The delay let stand (the rest shifted later) or refused (the action fails at its
    /// booked end and the mission is repaired).
    pub absorbed: bool,
    /// What the prediction found: the new end of the mission, or the relation it breaks.
    pub why: String,
}

impl Deviation {
    /// How much later than booked it ends.
    pub fn late_by(&self) -> i64 {
        self.end - self.planned_end
    }
}

/// The monitor of one mission's execution.
#[derive(Debug, Clone)]
pub struct Monitor {
    nodes: Vec<Info>,
    index: HashMap<String, usize>,
    /// The relations to keep, with the node whose clause or structure they come from.
    relations: Vec<(Relation, String)>,
    /// The time name (`TS2`) → (node index, start?).
    times: HashMap<String, (usize, bool)>,
    at: i64,
    /// Actual (start, end) of the actions whose delay stood.
    facts: HashMap<usize, (i64, i64)>,
    log: Vec<Deviation>,
    /// The allocation's bound: a delay past it stands (a repair would not keep it
    /// either), and its deviation says so.
    bound: Option<i64>,
}

#[derive(Debug, Clone)]
struct Info {
    name: String,
    parent: Option<usize>,
    /// The previous sibling in a sequence.
    previous: Option<usize>,
    children: Vec<usize>,
    leaf: bool,
    entry: Option<Entry>,
    /// The platform's elementary node before this one in booking order.
    before: Option<usize>,
}

/// Why a delay cannot stand, or a request is not about this mission.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum MonitorError {
    #[error("{0} is not an elementary node of the mission")]
    Unknown(String),
    #[error("{node} is {holder}'s, not {asker}'s")]
    NotTheirs {
        node: String,
        holder: String,
        asker: String,
    },
    #[error("{node} would end at {end}, before it starts at {start}")]
    Backwards { node: String, start: i64, end: i64 },
    #[error("ending {node} at {end} breaks {relation} ({detail})")]
    Breaks {
        node: String,
        end: i64,
        relation: String,
        detail: String,
    },
    #[error("the schedule cannot be predicted: {0}")]
    Unpredictable(String),
}

impl Monitor {
    /// The monitor of `tst` executed from virtual time `at` with allocation `entries`;
    /// `bound`, the allocation's target if it had one, is reported when a delay passes it.
    pub fn new(tst: &Node, entries: &[Entry], at: i64, bound: Option<i64>) -> Monitor {
        let by: HashMap<&str, &Entry> = entries.iter().map(|e| (e.node.as_str(), e)).collect();
        let walk = tst.walk();
        let index: HashMap<String, usize> = walk
            .iter()
            .enumerate()
            .map(|(i, n)| (n.name.clone(), i))
            .collect();
        let mut nodes: Vec<Info> = walk
            .iter()
            .map(|n| Info {
                name: n.name.clone(),
                parent: None,
                previous: None,
                children: n.children().iter().map(|c| index[&c.name]).collect(),
                leaf: n.is_leaf(),
                entry: by.get(n.name.as_str()).map(|e| (*e).clone()),
                before: None,
            })
            .collect();
        for (i, n) in walk.iter().enumerate() {
            let kids = nodes[i].children.clone();
            let sequence = matches!(n.task, Task::Sequence(_));
            for (k, &c) in kids.iter().enumerate() {
                nodes[c].parent = Some(i);
                if sequence && k > 0 {
                    nodes[c].previous = Some(kids[k - 1]);
                }
            }
        }
        // Booking order, as the execution agents order their own nodes.
        let mut order: HashMap<String, Vec<usize>> = HashMap::new();
        for (i, n) in nodes.iter().enumerate() {
            if let (true, Some(e)) = (n.leaf, &n.entry) {
                order.entry(e.platform.clone()).or_default().push(i);
            }
        }
        for list in order.values_mut() {
            list.sort_by(|&a, &b| {
                let (x, y) = (nodes[a].entry.as_ref(), nodes[b].entry.as_ref());
                let key = |e: Option<&Entry>, n: &str| {
                    e.map(|e| (e.start, e.end, n.to_string()))
                        .unwrap_or_default()
                };
                key(x, &nodes[a].name).cmp(&key(y, &nodes[b].name))
            });
            for w in list.windows(2) {
                nodes[w[1]].before = Some(w[0]);
            }
        }
        let mut times = HashMap::new();
        for (i, n) in walk.iter().enumerate() {
            times.insert(n.start(), (i, true));
            times.insert(n.end(), (i, false));
        }
        let relations: Vec<(Relation, String)> = rade_tst::derive(tst)
            .constraints
            .into_iter()
            .map(|c| {
                let from = match c.origin {
                    rade_tst::Origin::Structure { node, .. }
                    | rade_tst::Origin::Node { node }
                    | rade_tst::Origin::Resource { node, .. } => node,
                };
                (c.relation, from)
            })
            .collect();
        Monitor {
            nodes,
            index,
            relations,
            times,
            at,
            facts: HashMap::new(),
            log: Vec::new(),
            bound,
        }
    }

    /// Every late action asked about so far, by when it started (then node and end):
    /// the order asked depends on which platform's message arrived first.
    pub fn deviations(&self) -> Vec<Deviation> {
        let mut v = self.log.clone();
        v.sort_by(|a, b| (a.start, &a.node, a.end).cmp(&(b.start, &b.node, b.end)));
        v
    }

    /// `platform`'s elementary `node` started at `start` ends at `end`, past its booked end:
    /// may it? `Ok` with the predicted end of the mission (the delay stands, and what follows
    /// starts later); `Err` with the constraint it breaks. Either way it is logged.
    pub fn absorb(
        &mut self,
        node: &str,
        platform: &str,
        start: i64,
        end: i64,
    ) -> Result<i64, MonitorError> {
        let &i = self
            .index
            .get(node)
            .filter(|&&i| self.nodes[i].leaf)
            .ok_or_else(|| MonitorError::Unknown(node.to_string()))?;
        let Some(entry) = self.nodes[i].entry.clone() else {
            return Err(MonitorError::Unknown(node.to_string()));
        };
        if entry.platform != platform {
            return Err(MonitorError::NotTheirs {
                node: node.to_string(),
                holder: entry.platform,
                asker: platform.to_string(),
            });
        }
        if end < start {
            return Err(MonitorError::Backwards {
                node: node.to_string(),
                start,
                end,
            });
        }
        let past = self.past(i);
        let verdict = self.predict_with(i, start, end, &past).and_then(|times| {
            self.broken(&times, &past)
                .map(|(relation, detail)| {
                    Err(MonitorError::Breaks {
                        node: node.to_string(),
                        end,
                        relation,
                        detail,
                    })
                })
                .unwrap_or(Ok(times[0].1))
        });
        let why = match (&verdict, self.bound) {
            (Ok(m), Some(b)) if *m > b => format!(
                "the TST's constraints hold with it; the mission now ends at {m}, past its bound {b} \
                 (the allocation's target, which a repair does not keep either)"
            ),
            (Ok(m), _) => format!("the constraints hold with it; the mission now ends at {m}"),
            (Err(e), _) => e.to_string(),
        };
        self.log.push(Deviation {
            node: node.to_string(),
            platform: platform.to_string(),
            planned_start: entry.start,
            planned_end: entry.end,
            start,
            end,
            absorbed: verdict.is_ok(),
            why,
        });
        if verdict.is_ok() {
            self.facts.insert(i, (start, end));
        }
        verdict
    }

    /// The predicted (start, end) of every node (in the TST's depth-first order), with
    /// node `late` at (`start`, `end`) and the delays that stood at their actual times.
    fn predict_with(
        &self,
        late: usize,
        start: i64,
        end: i64,
        past: &[bool],
    ) -> Result<Vec<(i64, i64)>, MonitorError> {
        let n = self.nodes.len();
        // Points 2i (start of node i) and 2i + 1 (its end), evaluated depth-first after
        // what each depends on; `state` 1 while on the stack (a cycle), 2 when done.
        let mut value = vec![0i64; 2 * n];
        let mut state = vec![0u8; 2 * n];
        let fact = |i: usize| {
            if i == late {
                Some((start, end))
            } else {
                self.facts.get(&i).copied().filter(|_| past[2 * i + 1])
            }
        };
        let deps = |p: usize| -> Vec<usize> {
            if fact(p / 2).is_some() && self.nodes[p / 2].leaf {
                return Vec::new();
            }
            self.deps(p)
        };
        for root in 0..2 * n {
            if state[root] == 2 {
                continue;
            }
            let mut stack = vec![root];
            while let Some(&p) = stack.last() {
                if state[p] == 2 {
                    stack.pop();
                    continue;
                }
                let d = deps(p);
                if state[p] == 0 {
                    state[p] = 1;
                    for &q in &d {
                        match state[q] {
                            0 => stack.push(q),
                            1 => {
                                return Err(MonitorError::Unpredictable(format!(
                                    "{} waits for itself (the booking order and the structure disagree)",
                                    self.nodes[q / 2].name
                                )))
                            }
                            _ => {}
                        }
                    }
                    continue;
                }
                stack.pop();
                let i = p / 2;
                let info = &self.nodes[i];
                value[p] = match (fact(i).filter(|_| info.leaf), p % 2 == 0) {
                    (Some((s, _)), true) => s,
                    (Some((_, e)), false) => e,
                    (None, true) => {
                        let ready = match (info.previous, info.parent) {
                            (Some(prev), _) => value[2 * prev + 1],
                            (None, Some(parent)) => value[2 * parent],
                            (None, None) => self.at,
                        };
                        if info.leaf {
                            let booked = info.entry.as_ref().map_or(i64::MIN, |e| e.start);
                            let free = info.before.map_or(i64::MIN, |b| value[2 * b + 1]);
                            ready.max(booked).max(free)
                        } else {
                            ready
                        }
                    }
                    (None, false) => {
                        if info.leaf {
                            let d = info.entry.as_ref().map_or(0, |e| e.end - e.start);
                            value[2 * i].saturating_add(d.max(0))
                        } else {
                            d.iter().map(|&q| value[q]).max().unwrap_or(value[2 * i])
                        }
                    }
                };
                state[p] = 2;
            }
        }
        Ok((0..n).map(|i| (value[2 * i], value[2 * i + 1])).collect())
    }

    /// What point `p` (2i: node i's start, 2i + 1: its end) waits for by the execution's
    /// semantics: a start for its ready time (the previous sibling's end in a sequence,
    /// the parent's start otherwise) and, for an action, the platform's previous action in
    /// booking order; an action's end for its start, a composite's for its children's ends.
    fn deps(&self, p: usize) -> Vec<usize> {
        let i = p / 2;
        let info = &self.nodes[i];
        if p % 2 == 0 {
            let mut d = Vec::new();
            match (info.previous, info.parent) {
                (Some(prev), _) => d.push(2 * prev + 1),
                (None, Some(parent)) => d.push(2 * parent),
                (None, None) => {}
            }
            if let Some(b) = info.before {
                d.push(2 * b + 1);
            }
            d
        } else if info.leaf || info.children.is_empty() {
            vec![2 * i]
        } else {
            info.children.iter().map(|&c| 2 * c + 1).collect()
        }
    }

    /// The points that happened before node `i` started (its start included): fixed by
    /// now, whatever the monitor decides, and the only ones whose delays the prediction
    /// counts (a delay that stood in such a point's past was decided before `i` could
    /// start; one in a branch beside `i` may or may not have been asked yet, so counting it
    /// would make the answer depend on the order questions arrive in).
    fn past(&self, i: usize) -> Vec<bool> {
        let mut past = vec![false; 2 * self.nodes.len()];
        let mut stack = vec![2 * i];
        while let Some(p) = stack.pop() {
            if !std::mem::replace(&mut past[p], true) {
                stack.extend(self.deps(p));
            }
        }
        past
    }

    /// The first relation `times` break, with its values. Relations over other names than
    /// the nodes' times are not the monitor's, nor those over `past` points only: what
    /// happened before the late action started is decided (and, for actions that ended
    /// early, only predicted here); the execution's order kept it.
    fn broken(&self, times: &[(i64, i64)], past: &[bool]) -> Option<(String, String)> {
        struct Times<'a>(&'a HashMap<String, (usize, bool)>, &'a [(i64, i64)]);
        impl Env for Times<'_> {
            fn var(&self, _: &str) -> Option<rade_constraints::Var> {
                None
            }
            fn constant(&self, name: &str) -> Option<i64> {
                self.0
                    .get(name)
                    .map(|&(i, s)| if s { self.1[i].0 } else { self.1[i].1 })
            }
        }
        let env = Times(&self.times, times);
        for (rel, _) in &self.relations {
            let mut names = Vec::new();
            rel.lhs.names(&mut names);
            rel.rhs.names(&mut names);
            let decided = names.iter().all(|n| {
                self.times
                    .get(n)
                    .is_some_and(|&(i, s)| past[2 * i + usize::from(!s)])
            });
            if decided {
                continue;
            }
            let (Ok(l), Ok(r)) = (evaluate(&rel.lhs, &env), evaluate(&rel.rhs, &env)) else {
                continue;
            };
            let holds = match rel.cmp {
                Cmp::Le => l <= r,
                Cmp::Lt => l < r,
                Cmp::Eq => l == r,
                Cmp::Ne => l != r,
                Cmp::Ge => l >= r,
                Cmp::Gt => l > r,
            };
            if !holds {
                let mut names = Vec::new();
                rel.lhs.names(&mut names);
                rel.rhs.names(&mut names);
                names.dedup();
                let values: Vec<String> = names
                    .iter()
                    .filter_map(|n| env.constant(n).map(|v| format!("{n} = {v}")))
                    .collect();
                return Some((rel.to_string(), values.join(", ")));
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entry(node: &str, platform: &str, start: i64, end: i64) -> Entry {
        Entry {
            node: node.into(),
            platform: platform.into(),
            start,
            end,
            parameters: Vec::new(),
        }
    }

    /// t1 then t2 on A, then t3 on B, all by 50; t4 on B at once with the sequence.
    fn mission() -> (Node, Vec<Entry>) {
        let tst = rade_tst::parse(
            "t0(TS0, TE0) = with TS5, TE5, TS4, TE4 concurrent \
               t5(TS5, TE5) = with TS1, TE1, TS2, TE2, TS3, TE3 sequence \
                 t1(TS1, TE1) = a(TS1, TE1); t2(TS2, TE2) = a(TS2, TE2); \
                 t3(TS3, TE3) = a(TS3, TE3) \
               where TS5 <= TS1 and TE1 <= TS2 and TE2 <= TS3 and TE3 <= TE5; \
               t4(TS4, TE4) = a(TS4, TE4) \
             where TS0 <= TS5 and TE5 <= TE0 and TS0 <= TS4 and TE4 <= TE0 and TE0 <= 50",
        )
        .expect("parses");
        let entries = vec![
            entry("t0", "A", 0, 40),
            entry("t5", "A", 0, 40),
            entry("t1", "A", 0, 10),
            entry("t2", "A", 10, 20),
            entry("t4", "B", 0, 15),
            entry("t3", "B", 20, 40),
        ];
        (tst, entries)
    }

    #[test]
    fn a_delay_the_deadline_allows_stands_and_shifts_what_follows() {
        let (tst, entries) = mission();
        let mut m = Monitor::new(&tst, &entries, 0, None);
        // t1 ends at 15, not 10: t2 and t3 move 5 later, the mission ends at 45 ≤ 50.
        assert_eq!(m.absorb("t1", "A", 0, 15), Ok(45));
        // Then t2 (started at 15) ends at 28: t3 from 28 to 48.
        assert_eq!(m.absorb("t2", "A", 15, 28), Ok(48));
        // t3 itself late by 3 more: 51 > 50.
        let e = m.absorb("t3", "B", 28, 51).expect_err("past the deadline");
        assert!(
            matches!(&e, MonitorError::Breaks { relation, .. } if relation.contains("50")),
            "{e}"
        );
        assert!(e.to_string().contains("TE0 = 51"), "{e}");
        let d = m.deviations();
        assert_eq!(d.len(), 3);
        assert_eq!(
            (d[0].late_by(), d[0].absorbed, d[2].absorbed),
            (5, true, false)
        );
        assert!(d[0].why.contains("now ends at 45"), "{}", d[0].why);
    }

    #[test]
    fn a_delay_counts_the_platforms_booking_order_and_earlier_delays() {
        let (tst, entries) = mission();
        // t4 on B is late to 30: t3 (B's next, booked at 20) waits for it: 30..50 holds.
        let mut m = Monitor::new(&tst, &entries, 0, None);
        assert_eq!(m.absorb("t4", "B", 0, 30), Ok(50));
        // t4 runs beside t1: whether its question came first is the order of arrival, so
        // t1's answer does not count it (t3, after both, counts both when it asks).
        assert_eq!(m.absorb("t1", "A", 0, 11), Ok(41));
        // t3 started at 30 (after t4 on B) ends at 50: both delays are in its past.
        assert_eq!(m.absorb("t3", "B", 30, 50), Ok(50));
        assert!(m.absorb("t3", "B", 30, 51).is_err());
        // But t4 at 31 would push t3 to 51: refused, whoever asks.
        let mut m = Monitor::new(&tst, &entries, 0, None);
        assert!(m.absorb("t4", "B", 0, 31).is_err());
        // A refused delay does not stand: the next prediction ignores it.
        assert_eq!(m.absorb("t1", "A", 0, 12), Ok(42));
    }

    #[test]
    fn questions_about_other_nodes_or_platforms_are_refused() {
        let (tst, entries) = mission();
        let mut m = Monitor::new(&tst, &entries, 0, None);
        assert_eq!(
            m.absorb("t9", "A", 0, 15),
            Err(MonitorError::Unknown("t9".into()))
        );
        assert_eq!(
            m.absorb("t5", "A", 0, 15),
            Err(MonitorError::Unknown("t5".into())),
            "a composite is not an action"
        );
        assert!(matches!(
            m.absorb("t1", "B", 0, 15),
            Err(MonitorError::NotTheirs { .. })
        ));
        assert!(matches!(
            m.absorb("t1", "A", 10, 5),
            Err(MonitorError::Backwards { .. })
        ));
        assert!(m.deviations().is_empty(), "only real questions are logged");
    }

    #[test]
    fn what_happened_before_a_late_action_is_not_judged_on_its_prediction() {
        let tst = rade_tst::parse(
            "t0(TS0, TE0) = with TS1, TE1, TS2, TE2, TS3, TE3 sequence \
               t1(TS1, TE1) = a(TS1, TE1); t2(TS2, TE2) = a(TS2, TE2); \
               t3(TS3, TE3) = a(TS3, TE3) \
             where TS0 <= TS1 and TE1 <= TS2 and TE2 <= TS3 and TE3 <= TE0 and TE0 <= 35",
        )
        .expect("parses");
        let entries = vec![
            entry("t0", "A", 0, 30),
            entry("t1", "A", 0, 10),
            entry("t2", "A", 10, 20),
            entry("t3", "B", 20, 30),
        ];
        let mut m = Monitor::new(&tst, &entries, 0, None);
        // t1 late to 12: t2 predicted 12..22, t3 22..32.
        assert_eq!(m.absorb("t1", "A", 0, 12), Ok(32));
        // t2 then ran fast and ended at 20 (the monitor is not told); t3 started at 20
        // and ends at 35. TE2 <= TS3 is predicted 22 <= 20, but both happened before t3
        // started: only the deadline is judged.
        assert_eq!(m.absorb("t3", "B", 20, 35), Ok(35));
        // Past the deadline it is still refused.
        assert!(m.absorb("t3", "B", 20, 36).is_err());
        // The allocation's bound is a target, not a constraint (a repair does not keep it
        // either): a delay past it stands, and says so.
        let mut m = Monitor::new(&tst, &entries, 0, Some(31));
        assert_eq!(m.absorb("t1", "A", 0, 12), Ok(32));
        let why = &m.deviations()[0].why;
        assert!(why.contains("past its bound 31"), "{why}");
    }

    #[test]
    fn a_repair_predicts_from_its_own_start() {
        let (tst, entries) = mission();
        // The same plan started at 8: everything 8 later would end at 48, but the booked
        // starts hold nothing back below them, so only what follows t1 moves.
        let shifted: Vec<Entry> = entries
            .iter()
            .map(|e| entry(&e.node, &e.platform, e.start + 8, e.end + 8))
            .collect();
        let mut m = Monitor::new(&tst, &shifted, 8, None);
        assert_eq!(m.absorb("t1", "A", 8, 20), Ok(50));
        let mut m = Monitor::new(&tst, &shifted, 8, None);
        assert!(m.absorb("t1", "A", 8, 21).is_err());
    }
}
