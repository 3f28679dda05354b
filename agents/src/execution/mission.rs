//! What one platform executes of one mission, as a plain machine: the sub-TSTs it was
//! delegated, executed by the node semantics in virtual time. The execution agent drives it
//! ([`super::ExecutionAgent`]); tests drive it with plain values.
//!
//! Semantics (thesis section 3.1, in virtual time): a node is started at a *ready* time (the
//! mission's start for the root, the end of the previous child in a sequence, the parent's
//! start in a concurrent node). A sequence starts its children one after the other, a
//! concurrent node all at once, and each ends when its last child has ended. A child
//! allocated to another platform is started there ([`Command::StartRemote`]) and answers
//! with its end. An elementary action on this platform runs when it is ready, not before
//! its booked start, and after this platform's previous task in booking order (a platform
//! does one task at a time, in the order it booked them): [`Command::RunLeaf`], answered by
//! [`Mission::leaf_ran`] with what the legacy system did. The platform agreed to its booked
//! interval: an action that cannot end by its booked end (even at its fastest) fails. A
//! failure fails its parent at once; a held root's end or failure is reported to whoever
//! started it ([`Command::Report`]), with the record of every elementary node executed
//! below it.
//!
//! Times come in as arguments: the outcome depends on the answers only, never on the order
//! messages happen to arrive in, so executions are deterministic.

use std::collections::{HashMap, HashSet};

pub use rade_tst::LeafRun;
use rade_tst::{Node, Task};

use rade_allocate::{Entry, Executed};

/// What the machine wants done.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Command {
    /// Run elementary `node` on this platform from `start`, with `window` time steps left
    /// until its booked end; answer with [`Mission::leaf_ran`].
    RunLeaf {
        node: String,
        start: i64,
        window: i64,
    },
    /// Start `node` (delegated to `platform`) at `at`; answer with
    /// [`Mission::remote_done`].
    StartRemote {
        node: String,
        platform: String,
        at: i64,
    },
    /// Held root `node` ended (`Ok((start, end))`) or failed: tell whoever started it.
    Report {
        node: String,
        outcome: Result<(i64, i64), String>,
        executed: Vec<Executed>,
    },
}

/// Why the machine refuses an event.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum MissionError {
    #[error("{0} is not the root of a sub-TST this platform holds")]
    NotHeld(String),
    #[error("{0} was started already")]
    Started(String),
    #[error("the allocation has no entry for {0}")]
    NoEntry(String),
    #[error("{0} is not waited for")]
    NotWaiting(String),
}

#[derive(Debug, Clone)]
struct Info {
    parent: Option<String>,
    children: Vec<String>,
    sequence: bool,
    leaf: bool,
    action: String,
    task: Node,
}

#[derive(Debug, Clone, Default)]
struct Running {
    start: i64,
    next: usize,
    pending: usize,
    end: i64,
    failed: bool,
}

/// One platform's part of one mission.
#[derive(Debug, Clone)]
pub struct Mission {
    me: String,
    entries: HashMap<String, Entry>,
    info: HashMap<String, Info>,
    /// Roots of the sub-TSTs held, and whether each was started.
    roots: HashMap<String, bool>,
    /// This platform's elementary nodes in booking order.
    leaves: Vec<String>,
    next_leaf: usize,
    ready: HashMap<String, i64>,
    in_flight: Option<(String, i64)>,
    free: i64,
    running: HashMap<String, Running>,
    /// Records of elementary nodes executed below each node (own and reported).
    records: HashMap<String, Vec<Executed>>,
    history: Vec<Node>,
    /// The records of this platform's own elementary nodes, in the order they ran (kept
    /// after they are reported: an abort answers with them).
    ran: Vec<Executed>,
    /// Nodes started on other platforms whose answer is awaited.
    remote: HashSet<String>,
}

impl Mission {
    /// Nothing held yet, on platform `me`.
    pub fn new(me: &str) -> Mission {
        Mission {
            me: me.to_string(),
            entries: HashMap::new(),
            info: HashMap::new(),
            roots: HashMap::new(),
            leaves: Vec::new(),
            next_leaf: 0,
            ready: HashMap::new(),
            in_flight: None,
            free: i64::MIN,
            running: HashMap::new(),
            records: HashMap::new(),
            history: Vec::new(),
            ran: Vec::new(),
            remote: HashSet::new(),
        }
    }

    /// Takes sub-TST `tst` (accepted by delegation) with its allocation.
    pub fn hold(&mut self, tst: &Node, entries: &[Entry]) -> Result<(), MissionError> {
        let by: HashMap<&str, &Entry> = entries.iter().map(|e| (e.node.as_str(), e)).collect();
        let mut stack: Vec<(&Node, Option<String>)> = vec![(tst, None)];
        let mut infos = Vec::new();
        while let Some((n, parent)) = stack.pop() {
            let e = by
                .get(n.name.as_str())
                .ok_or_else(|| MissionError::NoEntry(n.name.clone()))?;
            let mine = e.platform == self.me;
            let children: Vec<String> = if mine {
                n.children().iter().map(|c| c.name.clone()).collect()
            } else {
                Vec::new()
            };
            infos.push((
                n.name.clone(),
                (*e).clone(),
                Info {
                    parent: parent.clone(),
                    children,
                    sequence: matches!(n.task, Task::Sequence(_)),
                    leaf: n.is_leaf(),
                    action: n.kind().to_string(),
                    task: Node::new(n.name.clone(), n.task.clone()),
                },
            ));
            if mine {
                for c in n.children().into_iter().rev() {
                    stack.push((c, Some(n.name.clone())));
                }
            }
        }
        for (name, e, info) in infos {
            if info.leaf && e.platform == self.me {
                self.leaves.push(name.clone());
            }
            self.entries.insert(name.clone(), e);
            self.info.insert(name, info);
        }
        self.roots.insert(tst.name.clone(), false);
        // Booking order: planned start, then planned end (zero-length tasks first), then
        // name, so that every platform orders alike.
        let entries = &self.entries;
        let done = self.next_leaf;
        self.leaves[done..].sort_by(|a, b| {
            let (x, y) = (&entries[a], &entries[b]);
            (x.start, x.end, a).cmp(&(y.start, y.end, b))
        });
        Ok(())
    }

    /// The sub-TST roots held.
    pub fn roots(&self) -> impl Iterator<Item = &str> {
        self.roots.keys().map(String::as_str)
    }

    /// Start held root `node` at virtual time `at`.
    pub fn start(&mut self, node: &str, at: i64) -> Result<Vec<Command>, MissionError> {
        match self.roots.get_mut(node) {
            None => return Err(MissionError::NotHeld(node.to_string())),
            Some(true) => return Err(MissionError::Started(node.to_string())),
            Some(s) => *s = true,
        }
        let mut out = Vec::new();
        self.begin(node, at, &mut out);
        self.run_leaves(&mut out);
        Ok(out)
    }

    /// The legacy system's answer to [`Command::RunLeaf`].
    pub fn leaf_ran(&mut self, node: &str, run: LeafRun) -> Result<Vec<Command>, MissionError> {
        let Some((n, start)) = self.in_flight.clone().filter(|(n, _)| n == node) else {
            return Err(MissionError::NotWaiting(node.to_string()));
        };
        self.in_flight = None;
        self.next_leaf += 1;
        let e = self.entries[&n].clone();
        let info = self.info[&n].clone();
        self.history.push(info.task.clone());
        let mut out = Vec::new();
        let (actual_end, status, reason, parameters, outcome) = match run {
            LeafRun::Done { end, parameters } => {
                self.free = end;
                (Some(end), "done", None, parameters, Ok((start, end)))
            }
            // Late without a monitor's leave: it fails when its booked end comes.
            LeafRun::Late { reason, .. } => {
                let at = self.entries[&n].end.max(start);
                self.free = at;
                let why = format!("{n} on {}: {reason}", self.me);
                (None, "failed", Some(reason), e.parameters.clone(), Err(why))
            }
            LeafRun::Failed { at, reason } => {
                self.free = at;
                let why = format!("{n} on {}: {reason}", self.me);
                (None, "failed", Some(reason), e.parameters.clone(), Err(why))
            }
        };
        let record = Executed {
            node: n.clone(),
            action: info.action.clone(),
            platform: self.me.clone(),
            planned_start: e.start,
            planned_end: e.end,
            actual_start: Some(start),
            actual_end,
            status: status.into(),
            reason,
            parameters,
        };
        self.ran.push(record.clone());
        self.records.entry(n.clone()).or_default().push(record);
        self.finished(&n, outcome, &mut out);
        self.run_leaves(&mut out);
        Ok(out)
    }

    /// The answer to [`Command::StartRemote`]: its end or failure, with its records.
    pub fn remote_done(
        &mut self,
        node: &str,
        outcome: Result<(i64, i64), String>,
        executed: Vec<Executed>,
    ) -> Result<Vec<Command>, MissionError> {
        if !self.remote.remove(node) {
            return Err(MissionError::NotWaiting(node.to_string()));
        }
        self.records.insert(node.to_string(), executed);
        let mut out = Vec::new();
        self.finished(node, outcome, &mut out);
        self.run_leaves(&mut out);
        Ok(out)
    }

    /// When `node` started, if it is the one running now.
    pub fn in_flight_start(&self, node: &str) -> Option<i64> {
        self.in_flight
            .as_ref()
            .filter(|(n, _)| n == node)
            .map(|(_, s)| *s)
    }

    /// The records of this platform's own elementary nodes that ran, in order.
    pub fn own_records(&self) -> &[Executed] {
        &self.ran
    }

    /// When this platform's last task here ended (or failed), if one ran.
    pub fn last_end(&self) -> Option<i64> {
        (self.free != i64::MIN).then_some(self.free)
    }

    /// The history of this platform's tasks executed so far, in order.
    pub fn history(&self) -> &[Node] {
        &self.history
    }

    /// The task of a node held (without its children).
    pub fn task(&self, node: &str) -> Option<&Node> {
        self.info.get(node).map(|i| &i.task)
    }

    /// This platform's own nodes held, as planned.
    pub fn held_entries(&self) -> Vec<Entry> {
        self.entries
            .values()
            .filter(|e| e.platform == self.me)
            .cloned()
            .collect()
    }

    /// The planned entry of a node held.
    pub fn entry(&self, node: &str) -> Option<&Entry> {
        self.entries.get(node)
    }

    fn is_mine(&self, node: &str) -> bool {
        self.entries
            .get(node)
            .is_some_and(|e| e.platform == self.me)
    }

    fn begin(&mut self, node: &str, at: i64, out: &mut Vec<Command>) {
        let info = self.info[node].clone();
        if !self.is_mine(node) {
            self.remote.insert(node.to_string());
            out.push(Command::StartRemote {
                node: node.to_string(),
                platform: self.entries[node].platform.clone(),
                at,
            });
            return;
        }
        if info.leaf {
            self.ready.insert(node.to_string(), at);
            return;
        }
        if info.children.is_empty() {
            self.finished(node, Ok((at, at)), out);
            return;
        }
        self.running.insert(
            node.to_string(),
            Running {
                start: at,
                next: 1,
                pending: info.children.len(),
                end: at,
                failed: false,
            },
        );
        if info.sequence {
            self.begin(&info.children[0], at, out);
        } else {
            for c in &info.children {
                self.begin(c, at, out);
            }
        }
    }

    /// Runs this platform's next task in booking order if it is ready.
    fn run_leaves(&mut self, out: &mut Vec<Command>) {
        if self.in_flight.is_some() {
            return;
        }
        let n = loop {
            let Some(n) = self.leaves.get(self.next_leaf).cloned() else {
                return;
            };
            if !self.ready.contains_key(&n) {
                return;
            }
            // A sibling's failure failed its parent here: what is left of that part does
            // not start (the mission is aborted and repaired from the failure on).
            if self.under_failed(&n) {
                self.next_leaf += 1;
                continue;
            }
            break n;
        };
        let ready = self.ready[&n];
        let e = &self.entries[&n];
        let start = ready.max(e.start).max(self.free);
        self.in_flight = Some((n.clone(), start));
        out.push(Command::RunLeaf {
            window: e.end - start,
            node: n,
            start,
        });
    }

    /// Whether a composite above `node` on this platform has failed.
    fn under_failed(&self, node: &str) -> bool {
        let mut p = self.info.get(node).and_then(|i| i.parent.clone());
        while let Some(name) = p {
            if !self.is_mine(&name) {
                return false;
            }
            if self.running.get(&name).is_some_and(|r| r.failed) {
                return true;
            }
            p = self.info.get(&name).and_then(|i| i.parent.clone());
        }
        false
    }

    fn finished(
        &mut self,
        node: &str,
        outcome: Result<(i64, i64), String>,
        out: &mut Vec<Command>,
    ) {
        let parent = self.info[node].parent.clone();
        match parent {
            Some(p) if self.is_mine(&p) && self.running.contains_key(&p) => {
                let below = self.records.remove(node).unwrap_or_default();
                self.records.entry(p.clone()).or_default().extend(below);
                let info = self.info[&p].clone();
                let Some(r) = self.running.get_mut(&p) else {
                    return;
                };
                if r.failed {
                    return;
                }
                match outcome {
                    Err(why) => {
                        r.failed = true;
                        self.finished(&p, Err(why), out);
                    }
                    Ok((_, end)) => {
                        r.end = r.end.max(end);
                        r.pending -= 1;
                        if r.pending == 0 {
                            let span = (r.start, r.end);
                            self.finished(&p, Ok(span), out);
                        } else if info.sequence {
                            let next = info.children[r.next].clone();
                            r.next += 1;
                            self.begin(&next, end, out);
                        }
                    }
                }
            }
            _ => {
                // A held root: report it.
                let executed = self.records.remove(node).unwrap_or_default();
                out.push(Command::Report {
                    node: node.to_string(),
                    outcome,
                    executed,
                });
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rade_allocate::NodeOutcome;

    fn entry(node: &str, platform: &str, start: i64, end: i64) -> Entry {
        Entry {
            node: node.into(),
            platform: platform.into(),
            start,
            end,
            parameters: Vec::new(),
        }
    }

    fn tst() -> Node {
        rade_tst::parse(
            "t0(TS0, TE0) = with TS1, TE1, TS2, TE2, TS3, TE3 sequence \
               t1(TS1, TE1) = a(TS1, TE1); \
               t2(TS2, TE2) = with TS4, TE4, TS5, TE5 concurrent \
                 t4(TS4, TE4) = a(TS4, TE4); t5(TS5, TE5) = a(TS5, TE5) \
               where TS2 <= TS4 and TE4 <= TE2 and TS2 <= TS5 and TE5 <= TE2; \
               t3(TS3, TE3) = a(TS3, TE3) \
             where TS0 <= TS1 and TE1 <= TS2 and TE2 <= TS3 and TE3 <= TE0",
        )
        .expect("parses")
    }

    fn plan() -> Vec<Entry> {
        vec![
            entry("t0", "A", 0, 40),
            entry("t1", "A", 0, 10),
            entry("t2", "A", 10, 30),
            entry("t4", "B", 10, 30),
            entry("t5", "A", 10, 20),
            entry("t3", "A", 30, 40),
        ]
    }

    /// Runs every leaf of `m` as planned (each takes its planned duration), answering
    /// remote starts with `remote`; returns the reports.
    fn drive(
        m: &mut Mission,
        mut cmds: Vec<Command>,
        remote: &mut dyn FnMut(&str, i64) -> NodeOutcome,
    ) -> Vec<Command> {
        let mut reports = Vec::new();
        while let Some(c) = cmds.pop() {
            let more = match &c {
                Command::RunLeaf { node, start, .. } => {
                    let e = m.entry(node).expect("held").clone();
                    m.leaf_ran(
                        node,
                        LeafRun::Done {
                            end: start + (e.end - e.start),
                            parameters: Vec::new(),
                        },
                    )
                }
                Command::StartRemote { node, at, .. } => {
                    let o = remote(node, *at);
                    m.remote_done(node, o, Vec::new())
                }
                Command::Report { .. } => {
                    reports.push(c.clone());
                    Ok(Vec::new())
                }
            }
            .expect("a valid event");
            cmds.extend(more);
        }
        reports
    }

    #[test]
    fn nodes_run_by_their_semantics_in_booking_order() {
        let mut m = Mission::new("A");
        m.hold(&tst(), &plan()).expect("holds");
        let first = m.start("t0", 0).expect("starts");
        let reports = drive(&mut m, first, &mut |n, at| {
            assert_eq!(
                (n, at),
                ("t4", 10),
                "the concurrent child starts with its parent"
            );
            Ok((at, at + 20))
        });
        let [Command::Report {
            node,
            outcome,
            executed,
        }] = &reports[..]
        else {
            panic!("one report: {reports:?}");
        };
        assert_eq!(node, "t0");
        assert_eq!(outcome, &Ok((0, 40)));
        let names: Vec<&str> = executed.iter().map(|e| e.node.as_str()).collect();
        assert_eq!(
            names,
            ["t1", "t5", "t3"],
            "own leaves, in the order they ended"
        );
        assert_eq!(m.history().len(), 3);
        let own: Vec<&str> = m.own_records().iter().map(|e| e.node.as_str()).collect();
        assert_eq!(own, ["t1", "t5", "t3"], "kept after the report");
        assert_eq!(m.last_end(), Some(40));
        assert_eq!(m.start("t0", 0), Err(MissionError::Started("t0".into())));
        assert_eq!(m.start("t1", 0), Err(MissionError::NotHeld("t1".into())));
    }

    #[test]
    fn a_late_action_without_the_monitors_leave_fails_at_its_booked_end() {
        let mut m = Mission::new("A");
        m.hold(&tst(), &plan()).expect("holds");
        let cmds = m.start("t0", 0).expect("starts");
        let Some(Command::RunLeaf { node, start, .. }) = cmds.last().cloned() else {
            panic!("t1 runs first: {cmds:?}");
        };
        assert_eq!((node.as_str(), start), ("t1", 0));
        assert_eq!(m.in_flight_start("t1"), Some(0));
        assert_eq!(m.in_flight_start("t5"), None);
        let out = m
            .leaf_ran(
                "t1",
                LeafRun::Late {
                    end: 14,
                    parameters: Vec::new(),
                    reason: "it takes 14".into(),
                },
            )
            .expect("waited for");
        let [Command::Report {
            outcome, executed, ..
        }] = &out[..]
        else {
            panic!("the root fails at once: {out:?}");
        };
        assert!(
            outcome.as_ref().is_err_and(|w| w.contains("it takes 14")),
            "{outcome:?}"
        );
        assert_eq!(executed[0].status, "failed");
        assert_eq!(
            m.last_end(),
            Some(10),
            "failed at its booked end, not at 14"
        );
    }

    #[test]
    fn what_is_left_of_a_failed_part_does_not_start() {
        // t4 and t5 at once under t2; with t4 on A too, t5 fails: t4 does not start.
        let mut p = plan();
        p[3].platform = "A".into();
        p[3].end = 25;
        let mut m = Mission::new("A");
        m.hold(&tst(), &p).expect("holds");
        let mut cmds = m.start("t0", 0).expect("starts");
        let mut ran = Vec::new();
        while let Some(c) = cmds.pop() {
            let more = match c {
                Command::RunLeaf { node, start, .. } => {
                    ran.push(node.clone());
                    let e = m.entry(&node).expect("held").clone();
                    let run = if node == "t5" {
                        LeafRun::Failed {
                            at: 15,
                            reason: "broken".into(),
                        }
                    } else {
                        LeafRun::Done {
                            end: start + (e.end - e.start),
                            parameters: Vec::new(),
                        }
                    };
                    m.leaf_ran(&node, run).expect("waited for")
                }
                Command::Report { outcome, .. } => {
                    assert!(outcome.is_err());
                    Vec::new()
                }
                Command::StartRemote { .. } => panic!("all on A"),
            };
            cmds.extend(more);
        }
        // Booking order: t1 (0..10), t5 (10..20), t4 (10..25): t4 after t5's failure.
        assert_eq!(ran, ["t1", "t5"], "t4 and t3 do not start");
        assert_eq!(m.last_end(), Some(15));
    }

    #[test]
    fn a_late_remote_end_delays_the_sequence_and_a_failure_fails_the_root() {
        let mut m = Mission::new("A");
        m.hold(&tst(), &plan()).expect("holds");
        let first = m.start("t0", 0).expect("starts");
        let reports = drive(&mut m, first, &mut |_, at| Ok((at, at + 25)));
        let [Command::Report {
            outcome, executed, ..
        }] = &reports[..]
        else {
            panic!("{reports:?}");
        };
        // t4 ends at 35: t3 starts then, not at its planned 30.
        assert_eq!(outcome, &Ok((0, 45)));
        assert_eq!(executed.last().and_then(|e| e.actual_start), Some(35));

        let mut m = Mission::new("A");
        m.hold(&tst(), &plan()).expect("holds");
        let first = m.start("t0", 0).expect("starts");
        let reports = drive(&mut m, first, &mut |_, _| Err("B was lost".into()));
        let [Command::Report { outcome, .. }] = &reports[..] else {
            panic!("{reports:?}");
        };
        assert_eq!(outcome, &Err("B was lost".into()));
        assert_eq!(
            m.remote_done("t4", Ok((0, 1)), Vec::new()),
            Err(MissionError::NotWaiting("t4".into())),
            "a late answer is refused"
        );
    }
}
