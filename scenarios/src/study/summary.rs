//! The study's Markdown summary: one section per experiment, rade's figures in tables
//! beside what the thesis reported (Table 7.1 and the text of sections 7.3-7.7), the
//! plots embedded, and the checks the results must pass (every allocation re-validated,
//! every tightest proven, the centralized optimum equal to rade's).

use std::collections::BTreeMap;
use std::fmt::Write;

use serde_json::Value;

use super::exec::Row;

/// Every experiment's rows.
#[derive(Debug, Default)]
pub struct Results(BTreeMap<&'static str, Vec<Row>>);

impl Results {
    pub fn insert(&mut self, experiment: &'static str, rows: Vec<Row>) {
        self.0.insert(experiment, rows);
    }

    pub fn get(&self, experiment: &str) -> Option<&Vec<Row>> {
        self.0.get(experiment)
    }

    /// The proven tightest expected execution time of each instance: rade's (the tightest
    /// experiment, or its tightest search by agents) or the centralized solver's.
    pub fn tightest_by_instance(&self) -> BTreeMap<String, i64> {
        let mut out = BTreeMap::new();
        for e in ["central", "tightest"] {
            for r in self.get(e).into_iter().flatten() {
                if r.get("tightest_proven") == Some(&Value::Bool(true)) {
                    if let Some(t) = r.get("expected_execution_time").and_then(Value::as_i64) {
                        out.insert(str_of(r, "instance").to_string(), t);
                    }
                }
            }
        }
        out
    }

    /// Results that contradict each other or the rules: an allocation that did not
    /// re-validate, two proven tightest values that differ, a best allocation better than
    /// a proven tightest.
    pub fn contradictions(&self) -> Vec<String> {
        let mut out = Vec::new();
        for (e, rows) in &self.0 {
            for r in rows {
                if r.get("valid") == Some(&Value::Bool(false)) {
                    out.push(format!(
                        "{e} {}: the allocation does not re-validate: {}",
                        str_of(r, "key"),
                        str_of(r, "invalid")
                    ));
                }
            }
        }
        let mut proven: BTreeMap<String, Vec<(String, i64)>> = BTreeMap::new();
        let mut best: BTreeMap<String, Vec<(String, i64)>> = BTreeMap::new();
        for e in ["central", "tightest"] {
            for r in self.get(e).into_iter().flatten() {
                let Some(t) = r.get("expected_execution_time").and_then(Value::as_i64) else {
                    continue;
                };
                let who = format!("{e} {}", str_of(r, "key"));
                let inst = str_of(r, "instance").to_string();
                best.entry(inst.clone()).or_default().push((who.clone(), t));
                if r.get("tightest_proven") == Some(&Value::Bool(true)) {
                    proven.entry(inst).or_default().push((who, t));
                }
            }
        }
        for (inst, ps) in &proven {
            if let Some((who, t)) = ps.iter().find(|(_, t)| *t != ps[0].1) {
                out.push(format!(
                    "{inst}: {} proved {} tightest, {who} proved {t}",
                    ps[0].0, ps[0].1
                ));
            }
            for (who, b) in best.get(inst).into_iter().flatten() {
                if *b < ps[0].1 {
                    out.push(format!(
                        "{inst}: {who} found {b}, below the proven tightest {}",
                        ps[0].1
                    ));
                }
            }
        }
        out
    }
}

impl Results {
    /// Per instance with a proven tightest: its value, the solvers that proved it and those
    /// that ran on it without proving it (rade alone: the tightest experiment; rade by
    /// agents and pumpkin: the central experiment).
    pub fn provers(&self) -> BTreeMap<String, (i64, Vec<String>, Vec<String>)> {
        let mut out: BTreeMap<String, (i64, Vec<String>, Vec<String>)> = BTreeMap::new();
        let mut tried: BTreeMap<String, Vec<String>> = BTreeMap::new();
        for e in ["tightest", "central"] {
            for r in self.get(e).into_iter().flatten() {
                let inst = str_of(r, "instance").to_string();
                let who = match (e, str_of(r, "solver")) {
                    ("tightest", _) => "rade alone".to_string(),
                    (_, "") => str_of(r, "key").to_string(),
                    (_, solver) => solver.to_string(),
                };
                let t = r.get("expected_execution_time").and_then(Value::as_i64);
                match t.filter(|_| r.get("tightest_proven") == Some(&Value::Bool(true))) {
                    Some(t) => {
                        let entry = out.entry(inst).or_insert((t, Vec::new(), Vec::new()));
                        entry.1.push(who);
                    }
                    None => tried.entry(inst).or_default().push(who),
                }
            }
        }
        for (inst, whos) in tried {
            if let Some(e) = out.get_mut(&inst) {
                e.2.extend(whos);
            }
        }
        out
    }
}

/// A row's number.
pub fn num(r: &Row, key: &str) -> Option<f64> {
    r.get(key).and_then(Value::as_f64)
}

/// A row's string ("" if absent).
pub fn str_of<'a>(r: &'a Row, key: &str) -> &'a str {
    r.get(key).and_then(Value::as_str).unwrap_or("")
}

/// A row's value as a table cell ("–" if absent).
pub fn cell(r: Option<&Row>, key: &str) -> String {
    match r.and_then(|r| r.get(key)) {
        None | Some(Value::Null) => "–".into(),
        Some(Value::Number(n)) => match n.as_f64() {
            Some(f) if n.is_f64() => format!("{f:.2}"),
            _ => n.to_string(),
        },
        Some(Value::Bool(b)) => if *b { "yes" } else { "no" }.into(),
        Some(Value::String(s)) => s.clone(),
        Some(v) => v.to_string(),
    }
}

fn find(rows: &[Row], pred: impl Fn(&Row) -> bool) -> Option<&Row> {
    rows.iter().find(|r| pred(r))
}

/// The thesis's Table 7.1 (its own geometry, so the values differ from the canonical
/// instances'; the shape is what compares).
const TABLE_7_1: [[i64; 4]; 4] = [
    [90, 65, 59, 53],
    [189, 96, 82, 72],
    [317, 157, 106, 97],
    [427, 208, 142, 105],
];

/// The summary; `plots` are (title, PNG file name under `plots/`).
pub fn markdown(results: &Results, plots: &[(String, String)], settings: &Value) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# The chapter 7 study, rerun by rade\n");
    let _ = writeln!(
        s,
        "Made by `rade study` with settings `{settings}`. The counts of a run that ends \
         by itself (every run but those marked `time limit`) are deterministic for its \
         instance and settings; the tightest searches' counts are not, because their \
         probes run in time slices (their results, the tightest and its proof, are); times \
         are this machine's, one run each, on 2 noisy cores. Every allocation below was \
         re-validated against the benchmark's rules (shared/benchmarks/carrier/README.md) \
         from the platforms it chose.\n"
    );
    let bad = results.contradictions();
    if bad.is_empty() {
        let _ = writeln!(
            s,
            "**Checks:** every allocation re-validated; every proven tightest agrees among \
             the solvers that proved it; nothing found beats a proven tightest.\n"
        );
        let provers = results.provers();
        if !provers.is_empty() {
            let _ = writeln!(
                s,
                "Who proved each instance's tightest (an instance only one solver proves is \
                 checked by the others' allocations not beating it, not by a second proof):\n"
            );
            let _ = writeln!(
                s,
                "| instance | proven tightest | proved by | not proved by |\n|---|---|---|---|"
            );
            for (inst, (t, by, not)) in &provers {
                let _ = writeln!(
                    s,
                    "| {inst} | {t} | {} | {} |",
                    by.join(", "),
                    if not.is_empty() {
                        "–".to_string()
                    } else {
                        not.join(", ")
                    }
                );
            }
            s.push('\n');
        }
    } else {
        let _ = writeln!(s, "**Checks failed:**\n");
        for b in &bad {
            let _ = writeln!(s, "- {b}");
        }
        s.push('\n');
    }
    if let Some(rows) = results.get("repeat").filter(|r| !r.is_empty()) {
        let differ: Vec<&Row> = rows
            .iter()
            .filter(|r| r.get("same") != Some(&Value::Bool(true)))
            .collect();
        if differ.is_empty() {
            let _ = writeln!(
                s,
                "**Determinism:** {} runs spread over the experiments were run a second \
                 time; every count (messages by kind, tries, auctions, local CSP and AWCS \
                 invocations) and every allocation came out the same.\n",
                rows.len()
            );
        } else {
            let _ = writeln!(
                s,
                "**Determinism failed** on {} of {} repeated runs:\n",
                differ.len(),
                rows.len()
            );
            for r in differ {
                let _ = writeln!(s, "- {}: {}", str_of(r, "key"), str_of(r, "differences"));
            }
            s.push('\n');
        }
    }
    let tightest = results.tightest_by_instance();
    let plot = |s: &mut String, prefix: &str| {
        for (title, file) in plots.iter().filter(|(_, f)| f.starts_with(prefix)) {
            let _ = writeln!(s, "![{title}](plots/{file})\n");
        }
    };

    if let Some(rows) = results.get("tightest") {
        let _ = writeln!(
            s,
            "## The tightest allocations (reference of every ratio)\n"
        );
        let _ = writeln!(
            s,
            "Found and proven by rade's search alone (`rade allocate --tightest --central`). \
             The thesis's Table 7.1 is beside it; its geometry is its own, so compare the \
             shape (more platforms, tighter; the gain shrinking), not the values.\n"
        );
        let _ = writeln!(
            s,
            "| instance | tightest | proven | seconds | thesis Table 7.1 |\n|---|---|---|---|---|"
        );
        for r in rows {
            let thesis = match (num(r, "x"), num(r, "y")) {
                (Some(x), Some(y)) if (1.0..=4.0).contains(&x) && (1.0..=4.0).contains(&y) => {
                    TABLE_7_1[x as usize - 1][y as usize - 1].to_string()
                }
                _ => "–".into(),
            };
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {thesis} |",
                str_of(r, "instance"),
                cell(Some(r), "expected_execution_time"),
                cell(Some(r), "tightest_proven"),
                cell(Some(r), "search_seconds"),
            );
        }
        s.push('\n');
    }

    if let Some(rows) = results.get("scalability") {
        let _ = writeln!(s, "## Unbounded scalability (section 7.3)\n");
        let _ = writeln!(
            s,
            "The thesis allocated up to C10 (121 nodes); C11-P2, C12-P3 and C12-P4 ran out \
             of memory; the expected execution time was at most 2.16x the tightest, mostly \
             at most 1.5x. Settings as there: marginal cost, chronological backtracking, no \
             bound. Messages are section 7.1's (auction, delegation and constraint messages \
             between platforms); `lookup` are with the DF, `local` inside a platform. The \
             DisCSP check runs once per allocation with distributed bounds propagation (AWCS \
             per step, as the thesis, is `--discsp each-step --discsp-strategy awcs`, for \
             small networks).\n"
        );
        let _ = writeln!(
            s,
            "| instance | nodes | messages (in charge) | auction | delegation | constraint | lookup | local | messages (one delegator) | local CSP | s in charge | s one delegator | s alone | MB in charge | MB alone | expected | / tightest |\n|{}",
            "---|".repeat(17)
        );
        let mut instances: Vec<(i64, i64, String)> = rows
            .iter()
            .filter_map(|r| {
                Some((
                    num(r, "y")? as i64,
                    num(r, "x")? as i64,
                    str_of(r, "instance").to_string(),
                ))
            })
            .collect();
        instances.sort();
        instances.dedup();
        let shown = |x: i64| x <= 5 || [10, 20, 50, 100, 200, 300, 500, 1000].contains(&x);
        for (_, x, inst) in instances
            .iter()
            .filter(|(_, x, _)| shown(*x) || rows.len() < 60)
        {
            let by = |m: &str| {
                find(rows, |r| {
                    str_of(r, "instance") == inst && str_of(r, "mode") == m
                })
            };
            let (c, d, a) = (by("in-charge"), by("delegator"), by("alone"));
            let mb = |r: Option<&Row>| {
                r.and_then(|r| num(r, "peak_rss_kb"))
                    .map_or("–".into(), |k| format!("{:.0}", k / 1024.0))
            };
            let expected = c.or(a);
            let ratio = match (
                expected.and_then(|r| num(r, "expected_execution_time")),
                tightest.get(inst),
            ) {
                (Some(e), Some(t)) => format!("{:.2}", e / *t as f64),
                _ => "–".into(),
            };
            let _ = writeln!(
                s,
                "| {inst} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {ratio} |",
                12 * x + 1,
                cell(c, "messages_total"),
                cell(c, "messages_auction"),
                cell(c, "messages_delegation"),
                cell(c, "messages_constraint"),
                cell(c, "messages_lookup"),
                cell(c, "messages_local"),
                cell(d, "messages_total"),
                cell(c.or(a), "local_csp_invocations"),
                cell(c, "wall_seconds"),
                cell(d, "wall_seconds"),
                cell(a, "wall_seconds"),
                mb(c),
                mb(a),
                cell(expected, "expected_execution_time"),
            );
        }
        let failed: Vec<&Row> = rows
            .iter()
            .filter(|r| str_of(r, "status") != "ok")
            .collect();
        if failed.is_empty() {
            let _ = writeln!(s, "\nEvery run allocated its TST.\n");
        } else {
            let _ = writeln!(s, "\nRuns that did not end with an allocation:\n");
            for r in failed {
                let _ = writeln!(s, "- {}: {}", str_of(r, "key"), str_of(r, "status"));
            }
            s.push('\n');
        }
        plot(&mut s, "fig7_2");
        plot(&mut s, "fig7_3");
        plot(&mut s, "scalability_");
    }

    if let Some(rows) = results.get("bounded") {
        let _ = writeln!(s, "## Bounded sweeps (section 7.4)\n");
        let _ = writeln!(
            s,
            "The thesis: the work rises steeply towards the tightest bound and falls after it \
             (a hill); TSTs of about 25 nodes allocated at 110% compactness, 25-50 nodes at \
             130%; backjumping sends fewer messages than chronological backtracking below \
             the tightest; runs over 18000 s left gaps. Here: marginal cost in bid order, by \
             agents in charge, each backtracking method, the bound at each compactness \
             point; `limit` counts runs stopped by the time limit.\n"
        );
        let _ = writeln!(
            s,
            "| instance | tightest | backtracking | hardest bound (messages) | messages at tightest - 1 | at tightest | at 110% | allocated from | limit |\n|---|---|---|---|---|---|---|---|---|"
        );
        let mut keys: Vec<(String, String)> = rows
            .iter()
            .map(|r| {
                (
                    str_of(r, "instance").to_string(),
                    str_of(r, "backtracking").to_string(),
                )
            })
            .collect();
        keys.dedup();
        let mut seen = std::collections::BTreeSet::new();
        keys.retain(|k| seen.insert(k.clone()));
        for (inst, bt) in keys {
            let mine: Vec<&Row> = rows
                .iter()
                .filter(|r| str_of(r, "instance") == inst && str_of(r, "backtracking") == bt)
                .collect();
            let t = mine.iter().find_map(|r| num(r, "tightest")).unwrap_or(0.0);
            let hardest = mine
                .iter()
                .filter(|r| str_of(r, "status") == "ok")
                .max_by(|a, b| {
                    num(a, "messages_total")
                        .unwrap_or(0.0)
                        .partial_cmp(&num(b, "messages_total").unwrap_or(0.0))
                        .unwrap_or(std::cmp::Ordering::Equal)
                });
            let at = |b: f64| {
                mine.iter()
                    .find(|r| num(r, "bound") == Some(b))
                    .map_or("–".into(), |r| {
                        if str_of(r, "status") == "ok" {
                            cell(Some(r), "messages_total")
                        } else {
                            str_of(r, "status").to_string()
                        }
                    })
            };
            let at110 = (t * 1.1).round();
            let from = mine
                .iter()
                .filter(|r| r.get("allocated") == Some(&Value::Bool(true)))
                .filter_map(|r| num(r, "compactness"))
                .fold(f64::INFINITY, f64::min);
            let limit = mine.iter().filter(|r| str_of(r, "status") != "ok").count();
            let _ = writeln!(
                s,
                "| {inst} | {t} | {bt} | {} | {} | {} | {} | {} | {limit} |",
                hardest.map_or("–".into(), |r| format!(
                    "{} ({}%): {}",
                    cell(Some(r), "bound"),
                    cell(Some(r), "compactness"),
                    cell(Some(r), "messages_total")
                )),
                at(t - 1.0),
                at(t),
                at(at110),
                if from.is_finite() {
                    format!("{from}%")
                } else {
                    "–".into()
                },
            );
        }
        s.push('\n');
        // Where the backtracking methods part ways.
        let mut points: BTreeMap<(String, i64), Vec<(String, String)>> = BTreeMap::new();
        for r in rows.iter().filter(|r| str_of(r, "status") == "ok") {
            let sig = format!(
                "{} {} {}",
                cell(Some(r), "messages_total"),
                cell(Some(r), "tries"),
                cell(Some(r), "expected_execution_time")
            );
            points
                .entry((
                    str_of(r, "instance").to_string(),
                    num(r, "bound").unwrap_or(0.0) as i64,
                ))
                .or_default()
                .push((str_of(r, "backtracking").to_string(), sig));
        }
        let compared: Vec<_> = points.iter().filter(|(_, v)| v.len() > 1).collect();
        let differ: Vec<_> = compared
            .iter()
            .filter(|(_, v)| v.iter().any(|(_, sig)| *sig != v[0].1))
            .collect();
        let _ = writeln!(
            s,
            "Backtracking methods: at {} of {} (instance, bound) points where more than one \
             method finished, the methods differ in messages, tries or the allocation{}.\n",
            differ.len(),
            compared.len(),
            if differ.is_empty() {
                ". On the carrier instances rade's failures are bound, energy and dominance \
                 cuts, whose conflict sets reach back to the previous task (every duration \
                 depends on the platform's history), so conflict-directed backjumping has \
                 nothing to jump over and Search Upwards/Downwards asks no other platform (it costs \
                 more local consistency tests); the thesis's \
                 differences came from searches without those cuts"
            } else {
                ""
            }
        );
        plot(&mut s, "fig7_4");
        plot(&mut s, "fig7_11");
        plot(&mut s, "fig7_12");
        plot(&mut s, "fig7_13");
        let _ = writeln!(
            s,
            "Per instance (messages and local CSP invocations against the bound, each \
             backtracking method): `plots/bounded_<instance>_messages.png` and \
             `_local_csp.png`.\n"
        );
    }

    super::thesis::beside_rade(&mut s, results);

    if let Some(rows) = results.get("strategies") {
        let _ = writeln!(s, "## Auction strategies\n");
        let _ = writeln!(
            s,
            "Unbounded, by agents, no anytime improvement (`--improve 0`). Expected execution \
             time (ratio to the proven tightest where known) and wall seconds.\n"
        );
        let strategies = super::plan::STRATEGIES;
        let _ = writeln!(
            s,
            "| instance | {} |\n|---|{}",
            strategies.join(" | "),
            "---|".repeat(strategies.len())
        );
        let mut insts: Vec<String> = Vec::new();
        for r in rows {
            let n = str_of(r, "instance").to_string();
            if !insts.contains(&n) {
                insts.push(n);
            }
        }
        for inst in insts {
            let cells: Vec<String> = strategies
                .iter()
                .map(|st| {
                    let r = find(rows, |r| {
                        str_of(r, "instance") == inst && str_of(r, "strategy") == *st
                    });
                    match r.and_then(|r| num(r, "expected_execution_time")) {
                        Some(e) => {
                            let ratio = tightest
                                .get(&inst)
                                .map_or(String::new(), |t| format!(" ({:.2})", e / *t as f64));
                            format!("{e}{ratio}, {} s", cell(r, "wall_seconds"))
                        }
                        None => cell(r, "status"),
                    }
                })
                .collect();
            let _ = writeln!(s, "| {inst} | {} |", cells.join(" | "));
        }
        s.push('\n');
        plot(&mut s, "strategies");
    }

    if let Some(rows) = results.get("central") {
        let _ = writeln!(s, "## The centralized baseline (section 7.5)\n");
        let _ = writeln!(
            s,
            "The thesis solved its centralized formulation with Minion: C1-C2 proven in about \
             a second, C3-C4 up to hours, C4-P4 not proven in 5 hours, C5-C8 with more than \
             one platform not proven in 5 hours; finding *an* allocation was fast. Here the \
             centralized model (`scenarios/src/baseline/csp.rs`: task selectors, structural, \
             booking and distance constraints) is solved by pumpkin-solver 0.5.0 with its \
             default search, beside rade's tightest search alone and by agents, each with \
             the same time limit.\n"
        );
        let _ = writeln!(
            s,
            "| instance | model vars / constraints | pumpkin: first allocation | best | proven in s | rade alone: first allocation | tightest | proven in s | rade by agents: tightest | proven in s |\n|---|---|---|---|---|---|---|---|---|---|"
        );
        let mut insts: Vec<String> = Vec::new();
        for r in rows {
            let n = str_of(r, "instance").to_string();
            if !insts.contains(&n) {
                insts.push(n);
            }
        }
        let tight_rows = results.get("tightest").cloned().unwrap_or_default();
        for inst in insts {
            let p = find(rows, |r| {
                str_of(r, "instance") == inst && str_of(r, "solver") == "pumpkin"
            });
            let g = find(rows, |r| {
                str_of(r, "instance") == inst && str_of(r, "solver") == "rade by agents"
            });
            let a = find(&tight_rows, |r| str_of(r, "instance") == inst);
            let first_of = |r: Option<&Row>| {
                r.and_then(|r| r.get("improvements"))
                    .and_then(Value::as_array)
                    .and_then(|v| v.first())
                    .map_or("–".into(), |i| {
                        format!(
                            "{} at {:.3} s",
                            i["expected_execution_time"],
                            i["seconds"].as_f64().unwrap_or(0.0)
                        )
                    })
            };
            let first = first_of(p);
            let proof = |r: Option<&Row>| match r {
                Some(r) if r.get("tightest_proven") == Some(&Value::Bool(true)) => {
                    cell(Some(r), "search_seconds")
                }
                Some(_) => "not proven".into(),
                None => "–".into(),
            };
            let _ = writeln!(
                s,
                "| {inst} | {} / {} | {first} | {} | {} | {} | {} | {} | {} | {} |",
                cell(p, "variables"),
                cell(p, "constraints"),
                cell(p, "expected_execution_time"),
                proof(p),
                first_of(a),
                cell(a, "expected_execution_time"),
                proof(a),
                cell(g, "expected_execution_time"),
                proof(g),
            );
        }
        s.push('\n');
        plot(&mut s, "fig7_16");
        plot(&mut s, "fig7_19");
    }

    if let Some(rows) = results.get("discsp") {
        let _ = writeln!(s, "## The alternative DisCSP baseline (section 7.6)\n");
        let _ = writeln!(
            s,
            "One variable per virtual agent, every constraint in the problem from the start, \
             solved by rade's AWCS at the case's tightest bound (found by enumeration): the \
             C1 pattern with 1-3 boxes, 1-4 platforms, distances /5 and speeds /2, as the \
             thesis simplified it. The thesis (FRODO): ADOPT 2.2-8 s for 1 box, 492 s for 2 \
             boxes on 1 platform, nothing beyond; DPOP 15-740 s for 1 box on 1-3 platforms, \
             nothing beyond; SynchBB 0.6-1.7 s for 1 box, 148-2608 s for 2 boxes, nothing for \
             3. AllocateTST allocates the full four-box C1 on 1-4 platforms in milliseconds \
             (table above).\n"
        );
        let _ = writeln!(
            s,
            "| case | variables (agents) | constraints | tightest | verdict | expected | messages | seconds |\n|---|---|---|---|---|---|---|---|"
        );
        for r in rows {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} |",
                str_of(r, "instance"),
                cell(Some(r), "variables"),
                cell(Some(r), "constraints"),
                cell(Some(r), "tightest"),
                match r.get("verdict") {
                    Some(_) => cell(Some(r), "verdict"),
                    None => format!("no verdict: {}", str_of(r, "status")),
                },
                cell(Some(r), "expected_execution_time"),
                cell(Some(r), "messages_total"),
                cell(Some(r), "search_seconds").replace('–', &cell(Some(r), "wall_seconds")),
            );
        }
        s.push('\n');
    }
    s
}
