//! Repair as plain values (issue 14; thesis section 4.2 steps 4-5): what is known when a
//! mission failed (the records of the failure and of every platform's answer to the
//! abort, [`merge`]), the part of the TST still to do ([`remaining`]) from when
//! ([`plan`]), with what its constraints say about the nodes done restated on their actual
//! times ([`remaining_at`]), and what a repair did ([`Repair`], as the allocation result carries it).
//! The operator's delegation agent drives them (`delegation/repair.rs`): abort, plan,
//! re-allocate by AllocateTST among the platforms still able, delegate, execute.

use std::collections::{HashMap, HashSet};

use rade_constraints::expr::{Expr as CExpr, Relation};
use rade_constraints::model::Cmp;
use rade_tst::{Node, Task};

use crate::{Entry, Executed};

/// One repair of a mission: why, from when, what it re-allocated, and how it went.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Repair {
    /// The re-allocation's mission id (the failed one's, `/repair-K`).
    pub mission: String,
    /// Why the mission (or the previous repair) failed.
    pub failure: String,
    /// The re-allocated part starts no earlier than this: the latest time the records
    /// know of (the failure, or the latest end of a node done).
    pub at: i64,
    /// Platforms that did not answer the abort: lost, left out of the re-allocation.
    pub lost: Vec<String>,
    /// The elementary nodes re-allocated: every one not done.
    pub reallocated: Vec<String>,
    /// Their new allocation (every node of the remaining TST); empty if none was found.
    pub allocation: Vec<Entry>,
    /// `completed`, `failed` (it failed in turn) or `no-allocation` (with the reason).
    pub outcome: String,
    pub reason: Option<String>,
    /// Wall-clock milliseconds from the failure's arrival at the delegator to the
    /// re-allocation accepted (the abort, the allocation, its delegation and the platforms'
    /// DF updates; 0 if none was): the one figure here that is not deterministic.
    pub took_ms: u64,
}

/// The records gathered after a failure, one per elementary node: a `done` record over
/// any other (a node that ran in the end), then the latest attempt; in the order first
/// seen.
pub fn merge(records: impl IntoIterator<Item = Executed>) -> Vec<Executed> {
    let mut out: Vec<Executed> = Vec::new();
    let mut at: HashMap<String, usize> = HashMap::new();
    for r in records {
        match at.get(&r.node) {
            None => {
                at.insert(r.node.clone(), out.len());
                out.push(r);
            }
            Some(&i) => {
                if out[i].status != "done" {
                    out[i] = r;
                }
            }
        }
    }
    out
}

/// What a repair re-allocates.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// The elementary nodes done (their records say so).
    pub done: HashSet<String>,
    /// The re-allocated part starts no earlier than this.
    pub at: i64,
    /// The part of the TST still to do, its root constrained to start at `at` or later;
    /// `None` if every elementary node is done.
    pub tst: Option<Node>,
    /// The elementary nodes of `tst`.
    pub reallocated: Vec<String>,
}

/// The repair of `tst` given the records known (merged) and the earliest time it may
/// start (`not_before`: the previous repair's start, say).
pub fn plan(tst: &Node, records: &[Executed], not_before: i64) -> Plan {
    let done: HashSet<String> = records
        .iter()
        .filter(|r| r.status == "done")
        .map(|r| r.node.clone())
        .collect();
    let at = records
        .iter()
        .flat_map(|r| [r.actual_start, r.actual_end])
        .flatten()
        .chain([not_before])
        .max()
        .unwrap_or(0)
        .max(0);
    // What is done keeps its times: the constraints between it and what is left still hold.
    let times = done_times(tst, records);
    let tst = remaining_at(tst, &done, &times).map(|mut left| {
        if at > 0 {
            left.constraints.push(Relation {
                lhs: CExpr::name(left.start()),
                cmp: Cmp::Ge,
                rhs: CExpr::Num(at),
            });
        }
        left
    });
    let reallocated = tst
        .as_ref()
        .map(|t| {
            t.walk()
                .into_iter()
                .filter(|n| n.is_leaf())
                .map(|n| n.name.clone())
                .collect()
        })
        .unwrap_or_default();
    Plan {
        done,
        at,
        tst,
        reallocated,
    }
}

/// The part of `tst` still to do when the elementary nodes named in `done` are: done leaves
/// are removed, and so are composite nodes left without children; the `where` constraints
/// that name a variable of a removed node (its start, end, parameters or platform) are
/// dropped, and so are such variables in the `with` lists. `None` if nothing is left.
///
/// What the dropped constraints said about the removed nodes' times (a sequence's order
/// after a done child, say) is the caller's to restate as "not before the failure", since
/// the done nodes ended before it.
pub fn remaining(tst: &Node, done: &HashSet<String>) -> Option<Node> {
    remaining_at(tst, done, &HashMap::new())
}

/// [`remaining`], keeping what the dropped constraints said between the removed nodes and
/// those left where `times` knows the removed nodes' starts and ends (variable name to
/// actual time): those variables become their values (Figure 6.11's relays: a hold left to
/// do must still have started by the send's actual start, `HS3 <= 500`). A constraint left
/// naming no variable at all (it is about the past only) is dropped.
pub fn remaining_at(
    tst: &Node,
    done: &HashSet<String>,
    times: &HashMap<String, i64>,
) -> Option<Node> {
    let mut removed = HashSet::new();
    let kept = prune(tst, done, &mut removed)?;
    // A composite that lost some of its nodes starts again when the rest does: what its
    // start said about the nodes done (it began before them) is not restated.
    let leaves = |n: &Node| n.walk().iter().filter(|m| m.is_leaf()).count();
    let restarted: HashSet<String> = kept
        .walk()
        .into_iter()
        .filter(|n| !n.is_leaf())
        .filter(|n| tst.find(&n.name).is_some_and(|o| leaves(o) != leaves(n)))
        .map(|n| n.start())
        .collect();
    let known = Known {
        times: times.clone(),
        restarted,
    };
    Some(drop_names(kept, &removed, &known))
}

/// What [`drop_names`] may restate: the removed nodes' actual times, and the starts of
/// the composites that start again (constraints between those and removed nodes go).
#[derive(Debug, Default)]
pub(crate) struct Known {
    pub times: HashMap<String, i64>,
    pub restarted: HashSet<String>,
}

/// The actual start and end of every node whose elementary nodes are all done, by its
/// start and end variables: an action's from its record, a composite's the span of its
/// actions.
pub fn done_times(tst: &Node, records: &[Executed]) -> HashMap<String, i64> {
    let leaf: HashMap<&str, (i64, i64)> = records
        .iter()
        .filter(|r| r.status == "done")
        .filter_map(|r| Some((r.node.as_str(), (r.actual_start?, r.actual_end?))))
        .collect();
    // Bottom up, once: a node's span if every action under it is done.
    fn span(
        n: &Node,
        leaf: &HashMap<&str, (i64, i64)>,
        out: &mut HashMap<String, i64>,
    ) -> Option<(i64, i64)> {
        let t = if n.is_leaf() {
            leaf.get(n.name.as_str()).copied()
        } else {
            // Every child is visited, so that done subtrees get their spans.
            let (mut t, mut all) = (None, true);
            for c in n.children() {
                match span(c, leaf, out) {
                    Some((a, b)) => {
                        t = Some(t.map_or((a, b), |(x, y): (i64, i64)| (x.min(a), y.max(b))))
                    }
                    None => all = false,
                }
            }
            t.filter(|_| all)
        }?;
        out.insert(n.start(), t.0);
        out.insert(n.end(), t.1);
        Some(t)
    }
    let mut out = HashMap::new();
    span(tst, &leaf, &mut out);
    out
}

/// `e` with the names `times` has replaced by their values.
fn substitute(e: &mut CExpr, times: &HashMap<String, i64>) {
    match e {
        CExpr::Num(_) => {}
        CExpr::Name(n) => {
            if let Some(&v) = times.get(n.as_str()) {
                *e = CExpr::Num(v);
            }
        }
        CExpr::Neg(a) => substitute(a, times),
        CExpr::Bin(_, a, b) => {
            substitute(a, times);
            substitute(b, times);
        }
        CExpr::Call(_, args) => args.iter_mut().for_each(|a| substitute(a, times)),
    }
}

/// Every variable of `n` and its subtree.
pub(crate) fn variables(n: &Node, out: &mut HashSet<String>) {
    out.extend(n.params.iter().cloned());
    out.extend(n.with.iter().cloned());
    out.insert(n.start());
    out.insert(n.end());
    out.insert(n.platform_var());
    for c in n.children() {
        variables(c, out);
    }
}

fn prune(n: &Node, done: &HashSet<String>, removed: &mut HashSet<String>) -> Option<Node> {
    let children = match &n.task {
        Task::Sequence(c) | Task::Concurrent(c) => c,
        _ => {
            if n.is_leaf() && done.contains(&n.name) {
                variables(n, removed);
                return None;
            }
            return Some(n.clone());
        }
    };
    let kept: Vec<Node> = children
        .iter()
        .filter_map(|c| prune(c, done, removed))
        .collect();
    if kept.is_empty() {
        variables(n, removed);
        return None;
    }
    let mut out = n.clone();
    out.task = match &n.task {
        Task::Sequence(_) => Task::Sequence(kept),
        _ => Task::Concurrent(kept),
    };
    Some(out)
}

/// `n` without the `with` variables that name a removed variable, and without the
/// constraints that do, except those whose removed variables `known.times` all knows and
/// that name no restarted composite's start: those variables become their values.
pub(crate) fn drop_names(mut n: Node, removed: &HashSet<String>, known: &Known) -> Node {
    let times = &known.times;
    n.with.retain(|v| !removed.contains(v));
    let constraints = std::mem::take(&mut n.constraints);
    for mut r in constraints {
        let mut names = Vec::new();
        r.lhs.names(&mut names);
        r.rhs.names(&mut names);
        let gone: Vec<&String> = names.iter().filter(|x| removed.contains(*x)).collect();
        if gone.is_empty() {
            n.constraints.push(r);
            continue;
        }
        if gone.len() == names.len()
            || gone.iter().any(|x| !times.contains_key(x.as_str()))
            || names.iter().any(|x| known.restarted.contains(x))
        {
            continue;
        }
        substitute(&mut r.lhs, times);
        substitute(&mut r.rhs, times);
        n.constraints.push(r);
    }
    n.task = match std::mem::replace(&mut n.task, Task::Sequence(Vec::new())) {
        Task::Sequence(c) => Task::Sequence(
            c.into_iter()
                .map(|c| drop_names(c, removed, known))
                .collect(),
        ),
        Task::Concurrent(c) => Task::Concurrent(
            c.into_iter()
                .map(|c| drop_names(c, removed, known))
                .collect(),
        ),
        other => other,
    };
    n
}

#[cfg(test)]
mod tests {
    use super::*;

    const FIGURE_3_1: &str = "tau0(TS0, TE0) = with TS1, TE1, TS4, TE4 sequence \
        tau1(TS1, TE1) = with TS2, TE2, TS3, TE3 concurrent \
          tau2(TS2, TE2) = scan(TS2, TE2, Speed2, AreaA); \
          tau3(TS3, TE3) = scan(TS3, TE3, Speed3, AreaB) \
        where TS1 <= TS2 and TS2 <= TE2 and TE2 <= TE1 and TS1 <= TS3 and TS3 <= TE3 and TE3 <= TE1; \
        tau4(TS4, TE4) = flyto(TS4, TE4, Speed4, Dest4) \
      where TS0 <= TS1 and TS1 <= TE1 and TE1 <= TS4 and TS4 <= TE4 and TE4 <= TE0";

    fn names(n: &Node) -> Vec<String> {
        n.walk().into_iter().map(|n| n.name.clone()).collect()
    }

    #[test]
    fn what_is_left_is_a_tst_again() {
        let tst = rade_tst::parse(FIGURE_3_1).expect("parses");
        let done: HashSet<String> = ["tau2".to_string()].into();
        let left = remaining(&tst, &done).expect("something is left");
        assert_eq!(names(&left), ["tau0", "tau1", "tau3", "tau4"]);
        // tau1's constraints on tau2 are gone, those on tau3 stay.
        let tau1 = left.find("tau1").expect("tau1");
        assert_eq!(tau1.constraints.len(), 3, "{:?}", tau1.constraints);
        assert!(!tau1.with.iter().any(|v| v == "TS2" || v == "TE2"));
        // It prints, parses back to itself, and has a constraint network.
        let text = rade_tst::print(&left);
        assert_eq!(rade_tst::parse(&text).expect("parses"), left);
        let net = rade_tst::derive(&left);
        assert!(
            !net.variables.iter().any(|v| v == "TS2" || v == "TE2"),
            "{:?}",
            net.variables
        );

        // Both scans done: tau1 goes, and the root's constraints on it.
        let done: HashSet<String> = ["tau2".to_string(), "tau3".into()].into();
        let left = remaining(&tst, &done).expect("tau4 is left");
        assert_eq!(names(&left), ["tau0", "tau4"]);
        assert_eq!(left.constraints.len(), 2, "{:?}", left.constraints);
        rade_tst::parse(&rade_tst::print(&left)).expect("parses");

        let all: HashSet<String> = ["tau2", "tau3", "tau4"].map(String::from).into();
        assert_eq!(remaining(&tst, &all), None);
        assert_eq!(remaining(&tst, &HashSet::new()).as_ref(), Some(&tst));
    }

    fn record(node: &str, status: &str, start: Option<i64>, end: Option<i64>) -> Executed {
        Executed {
            node: node.into(),
            action: "scan".into(),
            platform: "P2".into(),
            planned_start: 0,
            planned_end: 100,
            actual_start: start,
            actual_end: end,
            status: status.into(),
            reason: None,
            parameters: Vec::new(),
        }
    }

    #[test]
    fn a_repair_plans_what_is_not_done_from_the_latest_time_known() {
        let tst = rade_tst::parse(FIGURE_3_1).expect("parses");
        let records = merge([
            record("tau3", "failed", Some(10), None),
            record("tau2", "done", Some(0), Some(120)),
            record("tau3", "done", Some(130), Some(300)),
            record("tau2", "failed", Some(5), None),
        ]);
        assert_eq!(records.len(), 2, "one per node: {records:?}");
        assert!(records.iter().all(|r| r.status == "done"));
        let p = plan(&tst, &records, 0);
        assert_eq!(p.at, 300);
        assert_eq!(p.reallocated, ["tau4"]);
        let left = p.tst.expect("tau4 is left");
        let text = rade_tst::print(&left);
        assert!(text.contains("TS0 >= 300"), "{text}");
        assert_eq!(rade_tst::parse(&text).expect("parses"), left);

        // Nothing done, a failure at 40: everything again, from 40.
        let p = plan(&tst, &[record("tau2", "failed", Some(0), Some(40))], 7);
        assert_eq!((p.at, p.reallocated.len()), (40, 3));
        // Everything done: nothing to re-allocate.
        let all = [
            record("tau2", "done", Some(0), Some(1)),
            record("tau3", "done", Some(0), Some(1)),
            record("tau4", "done", Some(1), Some(2)),
        ];
        assert_eq!(plan(&tst, &all, 0).tst, None);
    }

    /// Figure 6.11's relays in small: a hold that must cover a send. The send is done at
    /// 500..520 and the hold is not: what is left must still hold from 500 at the latest
    /// and past 520, which no repair from 520 can do; the root's start, which starts again,
    /// says nothing of the send.
    #[test]
    fn what_the_done_nodes_fixed_still_holds_in_a_repair() {
        let tst = rade_tst::parse(
            "root(TS0, TE0) = with YS, YE, HS, HE concurrent { \
               send(YS, YE) = scan(YS, YE, Speed1, AreaA); \
               hold(HS, HE) = scan(HS, HE, Speed2, AreaB) } \
             where TS0 <= YS and TS0 <= HS and HS <= YS and YE <= HE and YE <= TE0 and HE <= TE0",
        )
        .expect("parses");
        let records = [
            record("send", "done", Some(500), Some(520)),
            record("hold", "failed", Some(0), None),
        ];
        let p = plan(&tst, &records, 0);
        assert_eq!(
            (p.at, p.reallocated.clone()),
            (520, vec!["hold".to_string()])
        );
        let left = p.tst.expect("the hold is left");
        let text = rade_tst::print(&left);
        for kept in [
            "HS <= 500",
            "520 <= HE",
            "520 <= TE0",
            "TS0 <= HS",
            "TS0 >= 520",
        ] {
            assert!(text.contains(kept), "{kept}: {text}");
        }
        assert!(!text.contains("TS0 <= 500"), "{text}");
        assert_eq!(rade_tst::parse(&text).expect("parses"), left);
        // Without the times, the constraints on the send go, as before.
        let done: HashSet<String> = ["send".to_string()].into();
        let bare = rade_tst::print(&remaining(&tst, &done).expect("left"));
        assert!(
            !bare.contains("HS <= 500") && !bare.contains("YS"),
            "{bare}"
        );
    }

    #[test]
    fn nothing_left_when_all_is_done() {
        let tst = rade_tst::parse(FIGURE_3_1).expect("parses");
        let all: HashSet<String> = ["tau2", "tau3", "tau4"].map(String::from).into();
        assert_eq!(remaining(&tst, &all), None);
        assert_eq!(remaining(&tst, &HashSet::new()).as_ref(), Some(&tst));
    }
}
