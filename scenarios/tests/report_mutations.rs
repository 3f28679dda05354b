//! The report checker against mutated genuine reports (issue 24): the reports of the
//! three chapter 6 missions and of C2-P3, each mutated in every way below, one record at a
//! time. A mutation that breaks a rule by construction (a record dropped or doubled, a
//! status or outcome that is not rade's, a time out of range, an end before its start, a
//! wrong makespan) must be refused; one that may or may not keep the report valid (a record
//! moved, shortened, or done by another platform; every time shifted) must get the verdict
//! of an independent recomputation written here, from the TST's constraint network
//! (`rade_tst::derive`) and the platform model, not from `rade_platforms::checks`.

mod common;

use std::collections::HashMap;

use common::{carrier, repo};
use rade_tst::{Node, PlatformModel, Task};
use serde_json::{json, Value};

/// A genuine report and what it was a run of.
struct Genuine {
    name: &'static str,
    report: Value,
    mission: Mission,
}

enum Mission {
    Scenario(Box<rade_platforms::scenario::Loaded>),
    Carrier(rade_platforms::carrier::Instance),
}

impl Mission {
    fn bound(&self) -> Option<i64> {
        match self {
            Mission::Scenario(l) => l.scenario.bound,
            Mission::Carrier(i) => i.bound,
        }
    }
    /// The checker under test: the rules it says are broken.
    fn check(&self, report: &Value) -> Vec<String> {
        let r = match self {
            Mission::Scenario(l) => {
                rade::report_check::check_scenario_executed(l, report, self.bound(), &[])
            }
            Mission::Carrier(i) => rade::report_check::check_executed(i, report, self.bound(), &[]),
        };
        r.unwrap_or_else(|e| vec![e])
    }
    /// The independent recomputation: `Ok` if the report is valid, else the first rule broken.
    fn oracle(&self, report: &Value) -> Result<(), String> {
        match self {
            Mission::Scenario(l) => oracle(l.as_ref(), &l.tst, self.bound(), report),
            Mission::Carrier(i) => oracle(
                &rade_platforms::carrier::Model::new(i),
                &i.tst(),
                i.bound,
                report,
            ),
        }
    }
}

fn output(cmd: &mut std::process::Command) -> Value {
    let o = cmd.output().expect("runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).expect("a JSON report")
}

fn genuine() -> Vec<Genuine> {
    let scenario = |f: &str| {
        let text = std::fs::read_to_string(repo(f)).expect("reads");
        Mission::Scenario(Box::new(
            rade_platforms::scenario::Scenario::load_planned(&text).expect("loads"),
        ))
    };
    let instance = |f: &std::path::Path| {
        let text = std::fs::read_to_string(f).expect("reads");
        Mission::Carrier(rade_platforms::carrier::Instance::from_json(&text).expect("loads"))
    };
    let bin = |b: &str| std::process::Command::new(b);
    vec![
        Genuine {
            name: "victim-search",
            report: output(bin(env!("CARGO_BIN_EXE_victim-search")).arg("--json")),
            mission: scenario("platforms/data/scenarios/victim_search_6_2.json"),
        },
        Genuine {
            name: "supply-delivery",
            report: output(bin(env!("CARGO_BIN_EXE_supply-delivery")).arg("--json")),
            mission: instance(&carrier("supply_delivery_6_3.json")),
        },
        Genuine {
            name: "comm-relay",
            report: output(bin(env!("CARGO_BIN_EXE_comm-relay")).arg("--json")),
            mission: scenario("platforms/data/scenarios/comm_relay_goal_6_4.json"),
        },
        Genuine {
            name: "C2-P3",
            report: output(
                common::rade()
                    .args(["execute", "--json", "--instance"])
                    .arg(carrier("C2-P3.json")),
            ),
            mission: instance(&carrier("C2-P3.json")),
        },
    ]
}

/// The recomputation. A report is valid when its outcome and every status are rade's; a
/// completed one has one done record per elementary node and its makespan is their last
/// end; every done time is in 0..=2^40, ends after it starts and within the bound; each
/// is done by a platform of the model capable of it, its duration at least the model's
/// after what that platform did before, exclusive actions of one platform disjoint; and
/// every constraint of the TST's network holds with the leaves at their actual times and
/// each composite at the span of what was done under it.
fn oracle(
    model: &dyn PlatformModel,
    tst: &Node,
    bound: Option<i64>,
    report: &Value,
) -> Result<(), String> {
    let mission = report["mission"].as_str().ok_or("no outcome")?;
    if !["completed", "failed", "not-allocated"].contains(&mission) {
        return Err(format!("outcome {mission}"));
    }
    let records = report["executed"].as_array().ok_or("no records")?;
    let leaves: Vec<&Node> = tst
        .walk()
        .into_iter()
        .filter(|n| matches!(n.task, Task::Action { .. }))
        .collect();
    let mut at: HashMap<String, (usize, i64, i64)> = HashMap::new();
    for r in records {
        let status = r["status"].as_str().ok_or("no status")?;
        match status {
            "done" => {}
            "failed" | "not-started" => continue,
            s => return Err(format!("status {s}")),
        }
        let node = r["node"].as_str().ok_or("no node")?;
        let who = r["platform"].as_str().ok_or("no platform")?;
        let p = (0..model.platforms())
            .find(|&p| model.name(p) == who)
            .ok_or("unknown platform")?;
        let (s, e) = (
            r["actual_start"].as_i64().ok_or("no start")?,
            r["actual_end"].as_i64().ok_or("no end")?,
        );
        let limit = 1i64 << 40;
        if s < 0 || e > limit || e < s {
            return Err(format!("{node} from {s} to {e}"));
        }
        if r["repair"] == 0 && bound.is_some_and(|b| e > b) {
            return Err(format!("{node} past the bound"));
        }
        if at.insert(node.to_string(), (p, s, e)).is_some() {
            return Err(format!("{node} twice"));
        }
    }
    if mission == "completed" {
        if let Some(n) = leaves.iter().find(|n| !at.contains_key(&n.name)) {
            return Err(format!("{} missing", n.name));
        }
        let last = at.values().map(|&(_, _, e)| e).max();
        if report["actual_makespan"].as_i64() != last {
            return Err("makespan".into());
        }
    }
    // Each platform's actions in the order they started, with what it did before.
    for p in 0..model.platforms() {
        let mut mine: Vec<(&Node, i64, i64)> = leaves
            .iter()
            .filter_map(|n| match at.get(&n.name) {
                Some(&(q, s, e)) if q == p => Some((*n, s, e)),
                _ => None,
            })
            .collect();
        mine.sort_by_key(|&(_, s, e)| (s, e));
        for (i, &(n, s, e)) in mine.iter().enumerate() {
            if !model.capable(p, n) {
                return Err(format!("{} incapable", n.name));
            }
            let before: Vec<&Node> = mine[..i].iter().map(|m| m.0).collect();
            if e - s < model.duration(p, &before, n) {
                return Err(format!("{} too short", n.name));
            }
            for &(m, _, me) in &mine[..i] {
                if model.exclusive(n) && model.exclusive(m) && me > s {
                    return Err(format!("{} overlaps {}", n.name, m.name));
                }
            }
        }
    }
    // The network, leaves at their times and composites at their spans.
    let mut value: HashMap<String, i64> = HashMap::new();
    fn span(
        n: &Node,
        at: &HashMap<String, (usize, i64, i64)>,
        v: &mut HashMap<String, i64>,
    ) -> Option<(i64, i64)> {
        let mut t = at.get(&n.name).map(|&(_, s, e)| (s, e));
        for c in n.children() {
            if let Some((s, e)) = span(c, at, v) {
                t = Some(t.map_or((s, e), |(a, b)| (a.min(s), b.max(e))));
            }
        }
        if let Some((s, e)) = t {
            v.insert(n.start(), s);
            v.insert(n.end(), e);
        }
        t
    }
    span(tst, &at, &mut value);
    struct Times<'a>(&'a HashMap<String, i64>);
    impl rade_constraints::expr::Env for Times<'_> {
        fn var(&self, _: &str) -> Option<rade_constraints::Var> {
            None
        }
        fn constant(&self, name: &str) -> Option<i64> {
            self.0.get(name).copied()
        }
    }
    for c in rade_tst::derive(tst).constraints {
        let r = &c.relation;
        let diff = rade_constraints::expr::Expr::bin(
            rade_constraints::expr::Op::Sub,
            r.lhs.clone(),
            r.rhs.clone(),
        );
        // A constraint on something not done (or on a parameter) says nothing here.
        if let Ok(d) = rade_constraints::expr::evaluate(&diff, &Times(&value)) {
            if !r.cmp.holds(d) {
                return Err(format!("{r} broken"));
            }
        }
    }
    Ok(())
}

/// One mutation: what it does, and whether it breaks a rule by construction (`Some`:
/// the reason the checker must give, in part) or needs the recomputation (`None`).
type Mutation = (String, Value, Option<&'static str>);

fn mutations(report: &Value) -> Vec<Mutation> {
    let n = report["executed"].as_array().map_or(0, Vec::len);
    let mut out: Vec<Mutation> = Vec::new();
    let with = |f: &dyn Fn(&mut Value)| {
        let mut r = report.clone();
        f(&mut r);
        r
    };
    // The makespan a report with moved records would have, so that moves can be valid.
    fn remake(r: &mut Value) {
        let last = r["executed"]
            .as_array()
            .into_iter()
            .flatten()
            .filter(|e| e["status"] == "done")
            .filter_map(|e| e["actual_end"].as_i64())
            .max();
        r["actual_makespan"] = json!(last);
    }
    let platforms: Vec<String> = {
        let mut p: Vec<String> = report["executed"]
            .as_array()
            .into_iter()
            .flatten()
            .filter_map(|e| e["platform"].as_str().map(str::to_string))
            .collect();
        p.sort();
        p.dedup();
        p
    };
    for k in 0..n {
        let node = report["executed"][k]["node"]
            .as_str()
            .unwrap_or("?")
            .to_string();
        out.push((
            format!("drop {node}"),
            with(&|r| {
                if let Some(x) = r["executed"].as_array_mut() {
                    x.remove(k);
                }
            }),
            Some("was not done"),
        ));
        out.push((
            format!("double {node}"),
            with(&|r| {
                let e = r["executed"][k].clone();
                if let Some(x) = r["executed"].as_array_mut() {
                    x.push(e);
                }
            }),
            Some("twice"),
        ));
        for status in ["Done", "skipped", "", "DONE"] {
            out.push((
                format!("{node} status {status:?}"),
                with(&|r| r["executed"][k]["status"] = json!(status)),
                Some("is not one of"),
            ));
        }
        out.push((
            format!("{node} failed in a completed mission"),
            with(&|r| r["executed"][k]["status"] = json!("failed")),
            Some("was not done"),
        ));
        for (what, s, e, why) in [
            ("starts at -1", Some(-1), None, "times must be from 0"),
            (
                "ends past 2^40",
                None,
                Some((1i64 << 40) + 1),
                "times must be from 0",
            ),
            (
                "wraps",
                Some(i64::MAX),
                Some(i64::MIN + 211),
                "times must be from 0",
            ),
        ] {
            out.push((
                format!("{node} {what}"),
                with(&|r| {
                    if let Some(s) = s {
                        r["executed"][k]["actual_start"] = json!(s);
                    }
                    if let Some(e) = e {
                        r["executed"][k]["actual_end"] = json!(e);
                    }
                }),
                Some(why),
            ));
        }
        out.push((
            format!("{node} ends before it starts"),
            with(&|r| {
                let s = r["executed"][k]["actual_start"].as_i64().unwrap_or(0);
                r["executed"][k]["actual_start"] = json!(s + 5);
                r["executed"][k]["actual_end"] = json!(s + 4);
                remake(r);
            }),
            Some("before it starts"),
        ));
        out.push((
            format!("{node} by nobody"),
            with(&|r| r["executed"][k]["platform"] = json!("nobody")),
            Some("no platform \"nobody\""),
        ));
        for d in [-1i64, 1, -25, 25] {
            out.push((
                format!("{node} moved by {d}"),
                with(&|r| {
                    let e = &mut r["executed"][k];
                    for f in ["actual_start", "actual_end"] {
                        e[f] = json!(e[f].as_i64().unwrap_or(0) + d);
                    }
                    remake(r);
                }),
                None,
            ));
        }
        for d in [1i64, 10] {
            out.push((
                format!("{node} shortened by {d}"),
                with(&|r| {
                    let e = &mut r["executed"][k];
                    e["actual_end"] = json!(e["actual_end"].as_i64().unwrap_or(0) - d);
                    remake(r);
                }),
                None,
            ));
        }
        for p in &platforms {
            out.push((
                format!("{node} by {p}"),
                with(&|r| r["executed"][k]["platform"] = json!(p)),
                None,
            ));
        }
    }
    for d in [1i64, 100, 1000] {
        out.push((
            format!("everything later by {d}"),
            with(&|r| {
                for e in r["executed"].as_array_mut().into_iter().flatten() {
                    for f in ["actual_start", "actual_end"] {
                        e[f] = json!(e[f].as_i64().unwrap_or(0) + d);
                    }
                }
                remake(r);
            }),
            None,
        ));
    }
    out.push((
        "makespan one later".into(),
        with(&|r| r["actual_makespan"] = json!(r["actual_makespan"].as_i64().unwrap_or(0) + 1)),
        Some("actual_makespan is"),
    ));
    out.push((
        "outcome \"Completed\"".into(),
        with(&|r| r["mission"] = json!("Completed")),
        Some("is not one of"),
    ));
    out.push((
        "no records".into(),
        with(&|r| r["executed"] = json!([])),
        Some("was not done"),
    ));
    out
}

#[test]
fn every_mutation_of_a_genuine_report_gets_the_recomputations_verdict() {
    let (mut refused, mut kept) = (0, 0);
    for g in genuine() {
        assert_eq!(g.report["mission"], "completed", "{}", g.name);
        assert_eq!(
            g.mission.check(&g.report),
            Vec::<String>::new(),
            "{}",
            g.name
        );
        assert_eq!(g.mission.oracle(&g.report), Ok(()), "{}", g.name);
        for (what, report, why) in mutations(&g.report) {
            let errors = g.mission.check(&report);
            match why {
                Some(why) => {
                    assert!(
                        errors.iter().any(|e| e.contains(why)),
                        "{}: {what} must be refused with {why:?}; the checker says {errors:?}",
                        g.name
                    );
                    assert!(g.mission.oracle(&report).is_err(), "{}: {what}", g.name);
                }
                None => {
                    let verdict = g.mission.oracle(&report);
                    assert_eq!(
                        errors.is_empty(),
                        verdict.is_ok(),
                        "{}: {what}: the recomputation says {verdict:?}, the checker {errors:?}",
                        g.name
                    );
                }
            }
            if errors.is_empty() {
                kept += 1;
            } else {
                refused += 1;
            }
        }
    }
    eprintln!("refused {refused}, kept {kept}");
    // Both verdicts occur: the comparison can fail either way.
    assert!(refused > 500 && kept > 20, "refused {refused}, kept {kept}");
}

#[test]
fn forgeries_of_whole_reports_are_refused_with_their_reason() {
    let gs = genuine();
    let c2 = gs.iter().find(|g| g.name == "C2-P3").expect("C2-P3");
    let n = c2.report["executed"].as_array().map_or(0, Vec::len);
    assert_eq!(n, 18, "C2-P3 has 18 elementary nodes");
    // Nothing at all: not a report.
    let errors = c2.mission.check(&json!({"executed": []}));
    assert!(
        errors.iter().any(|e| e.contains("no \"mission\"")),
        "{errors:?}"
    );
    // Completed, with no records, or cut to 3 of its 18.
    let empty = json!({"mission": "completed", "executed": [], "actual_makespan": 0});
    let errors = c2.mission.check(&empty);
    assert_eq!(
        errors.iter().filter(|e| e.contains("was not done")).count(),
        18,
        "{errors:?}"
    );
    let mut cut = c2.report.clone();
    if let Some(x) = cut["executed"].as_array_mut() {
        x.truncate(3);
    }
    let errors = c2.mission.check(&cut);
    assert_eq!(
        errors.iter().filter(|e| e.contains("was not done")).count(),
        15,
        "{errors:?}"
    );
    // Two records of one platform with their times swapped: one starts before the other
    // ended, or takes less than its least duration.
    let mut swapped = c2.report.clone();
    let recs = swapped["executed"].as_array().cloned().unwrap_or_default();
    let first = recs
        .iter()
        .position(|r| r["platform"] == recs[0]["platform"] && r != &recs[0])
        .expect("a platform with two records");
    for f in ["actual_start", "actual_end"] {
        let (a, b) = (recs[0][f].clone(), recs[first][f].clone());
        swapped["executed"][0][f] = b;
        swapped["executed"][first][f] = a;
    }
    assert!(!c2.mission.check(&swapped).is_empty());
    // A scenario report against a slower specification: the checker's durations come from
    // the file it is given, so the genuine report no longer keeps them.
    let vs = gs
        .iter()
        .find(|g| g.name == "victim-search")
        .expect("victim-search");
    let Mission::Scenario(l) = &vs.mission else {
        panic!("a scenario")
    };
    let mut slower = (**l).clone();
    for p in &mut slower.scenario.platforms {
        if let Some(v) = p.attributes.get_mut("max_speed") {
            *v /= 4.0;
        }
    }
    let errors = rade::report_check::check_scenario_executed(&slower, &vs.report, None, &[])
        .expect("a report");
    assert!(
        errors.iter().any(|e| e.contains("it takes at least")),
        "{errors:?}"
    );
}
