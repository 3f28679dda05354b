//! The study summary's section on the thesis's profile (`rade study --profile thesis`):
//! its bounded and scalability runs beside rade's, and each of section 7.4's findings
//! checked against the rows, with the reason where the rows do not reproduce it.

use std::fmt::Write;

use serde_json::Value;

use super::exec::Row;
use super::summary::{cell, num, str_of, Results};

/// The thesis's profile beside rade's: the bounded sweeps point by point (tries, messages,
/// seconds, backjumps), what the bounds allocate from, and the small end of the
/// scalability sweep, with the thesis's published figures.
pub fn beside_rade(s: &mut String, results: &Results) {
    let thesis = results.get("thesis-bounded").filter(|r| !r.is_empty());
    let thesis_scal = results.get("thesis-scalability").filter(|r| !r.is_empty());
    if thesis.is_none() && thesis_scal.is_none() {
        return;
    }
    let _ = writeln!(
        s,
        "## The thesis's algorithm beside rade's
"
    );
    let _ = writeln!(
        s,
        "`rade study --profile thesis` reruns the sweeps with `rade allocate --profile thesis`: \
         marginal-cost auctions tried in bid order, no pruning beyond the TST's constraints \
         (`--prune none`: no least durations of unallocated leaves, no energy, chain or \
         dominance cuts), platforms publishing their capabilities only, and the DisCSP check \
         by AWCS after every allocation step, whose no fails the step. rade's profile adds \
         the pruning (which makes a bounded search fail as early as the structure allows, \
         and cuts states no better than one that failed), publication of specifications \
         (delegators model the platforms exactly, so the DisCSP check rarely has anything to \
         add) and the check once per allocation by bounds propagation. The thesis (section \
         7.4, Figures 7.5-7.13): a hill of work peaking just below the tightest, TSTs of \
         about 25 nodes allocated from about 110% compactness, backjumping sending fewer \
         messages than chronological backtracking below the tightest.\n"
    );
    if let Some(thesis) = thesis {
        findings(
            s,
            thesis,
            results.get("bounded").map_or(&[], |r| r.as_slice()),
        );
        // rade's own sweep, if this study ran it too (else its column stays empty).
        let rade: &[Row] = results.get("bounded").map_or(&[], |r| r.as_slice());
        let _ = writeln!(
            s,
            "| instance | bound (% of tightest) | backtracking | rade: tries / messages / s | thesis: tries / messages / s / backjumps / AWCS |\n|---|---|---|---|---|"
        );
        let pick = [100.0, 110.0, 150.0];
        let triple = |r: &Row| {
            if str_of(r, "status") != "ok" {
                return str_of(r, "status").to_string();
            }
            format!(
                "{} / {} / {}",
                cell(Some(r), "tries"),
                cell(Some(r), "messages_total"),
                cell(Some(r), "wall_seconds")
            )
        };
        if rade.is_empty() {
            let _ = writeln!(
                s,
                "rade's columns are empty: this --out holds no rade-profile sweep. Run `rade \
                 study` with the same --out and settings first (or after) to fill them.\n"
            );
        }
        for t in thesis.iter().filter(|r| {
            num(r, "compactness").is_some_and(|c| pick.iter().any(|p| (p - c).abs() < 0.5))
        }) {
            let twin = rade.iter().find(|r| {
                str_of(r, "instance") == str_of(t, "instance")
                    && num(r, "bound") == num(t, "bound")
                    && str_of(r, "backtracking") == str_of(t, "backtracking")
            });
            let theirs = if str_of(t, "status") == "ok" {
                format!(
                    "{} / {} / {}",
                    triple(t),
                    cell(Some(t), "backjumps"),
                    cell(Some(t), "awcs_invocations")
                )
            } else {
                // A stopped run: what it had done when it stopped, if it said.
                format!(
                    "{} (backjumps {}, AWCS {})",
                    str_of(t, "status"),
                    cell(Some(t), "backjumps"),
                    cell(Some(t), "awcs_invocations")
                )
            };
            let _ = writeln!(
                s,
                "| {} | {} ({}%) | {} | {} | {theirs} |",
                str_of(t, "instance"),
                cell(Some(t), "bound"),
                cell(Some(t), "compactness"),
                str_of(t, "backtracking"),
                twin.map_or("–".into(), triple),
            );
        }
        s.push('\n');
        // Where each profile first allocates, per instance, and whether backtracking
        // methods differ.
        let from = |rows: &[Row], inst: &str| {
            rows.iter()
                .filter(|r| str_of(r, "instance") == inst)
                .filter(|r| r.get("allocated") == Some(&Value::Bool(true)))
                .filter_map(|r| num(r, "compactness"))
                .fold(f64::INFINITY, f64::min)
        };
        let mut insts: Vec<&str> = thesis.iter().map(|r| str_of(r, "instance")).collect();
        insts.dedup();
        let mut seen = std::collections::BTreeSet::new();
        insts.retain(|i| seen.insert(*i));
        let show = |f: f64| {
            if f.is_finite() {
                format!("{f}%")
            } else {
                "–".into()
            }
        };
        let _ = writeln!(
            s,
            "| instance | rade allocates from | thesis profile allocates from | backjumps (thesis profile, backjumping) | chronological and backjumping differ (both finished) at |\n|---|---|---|---|---|"
        );
        for inst in insts {
            let mine: Vec<&Row> = thesis
                .iter()
                .filter(|r| str_of(r, "instance") == inst)
                .collect();
            let jumps: f64 = mine
                .iter()
                .filter(|r| str_of(r, "backtracking") == "backjumping")
                .filter_map(|r| num(r, "backjumps"))
                .sum();
            let mut differ = 0;
            for r in mine
                .iter()
                .filter(|r| str_of(r, "backtracking") == "backjumping")
            {
                let chrono = mine.iter().find(|c| {
                    str_of(c, "backtracking") == "chronological"
                        && num(c, "bound") == num(r, "bound")
                });
                let done = |r: &Row| str_of(r, "status") == "ok";
                if done(r)
                    && chrono.is_some_and(|c| {
                        done(c)
                            && (num(c, "tries") != num(r, "tries")
                                || num(c, "messages_total") != num(r, "messages_total"))
                    })
                {
                    differ += 1;
                }
            }
            let _ = writeln!(
                s,
                "| {inst} | {} | {} | {jumps} | {differ} of {} bounds |",
                show(from(rade, inst)),
                show(from(thesis, inst)),
                mine.iter()
                    .filter(|r| str_of(r, "backtracking") == "backjumping")
                    .count()
            );
        }
        s.push('\n');
    }
    if let Some(rows) = thesis_scal {
        let _ = writeln!(
            s,
            "The small end of the scalability sweep in the thesis's profile, unbounded, each \
             run within the study's time limit (the thesis, section 7.3 and Figure 7.2: TSTs \
             up to C10, 121 nodes, allocated; C11-P2, C12-P3 and C12-P4 failed on exhausted \
             memory, with no time limit stated; here AWCS after every step enumerates each \
             time point's values, and the status says where the time limit stopped a run; `alone` \
             is the search alone, in one thread, with no DisCSP check, hence no AWCS):\n"
        );
        let _ = writeln!(
            s,
            "| instance | mode | status | expected execution time | messages | constraint messages | AWCS invocations | seconds |\n|---|---|---|---|---|---|---|---|"
        );
        for r in rows {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} |",
                str_of(r, "instance"),
                str_of(r, "mode"),
                str_of(r, "status"),
                cell(Some(r), "expected_execution_time"),
                cell(Some(r), "messages_total"),
                cell(Some(r), "messages_constraint"),
                cell(Some(r), "awcs_invocations"),
                cell(Some(r), "wall_seconds"),
            );
        }
        s.push('\n');
    }
}

/// Section 7.4's findings, each checked against the thesis profile's bounded rows: what the
/// thesis says, what the rows show, and whether they reproduce it; where they do not, why
/// (runs the time limit stopped, or a method that never differed). Computed from the rows,
/// so a sweep that shows no hill, or a backjumping that never jumps, says "no".
fn findings(s: &mut String, thesis: &[Row], rade: &[Row]) {
    let ok = |r: &Row| str_of(r, "status") == "ok";
    let msgs = |r: &Row| num(r, "messages_total").unwrap_or(0.0);
    let comp = |r: &Row| num(r, "compactness").unwrap_or(0.0);
    let platforms = |r: &Row| num(r, "y").unwrap_or(0.0);
    let mut insts: Vec<&str> = Vec::new();
    for r in thesis.iter().filter(|r| platforms(r) >= 2.0) {
        if !insts.contains(&str_of(r, "instance")) {
            insts.push(str_of(r, "instance"));
        }
    }
    let of = |inst: &str, bt: &str| -> Vec<&Row> {
        thesis
            .iter()
            .filter(|r| str_of(r, "instance") == inst && str_of(r, "backtracking") == bt)
            .collect()
    };
    let stopped_near = |rows: &[&Row]| -> Vec<String> {
        rows.iter()
            .filter(|r| !ok(r) && (90.0..=110.0).contains(&comp(r)))
            .map(|r| format!("{}%", comp(r)))
            .collect()
    };
    let yes_no = |b: bool| if b { "yes" } else { "no" };
    // Where every counter-example is a run the time limit stopped, the rows cannot tell.
    let verdict = |shown: bool, only_limit: bool| {
        if shown {
            "yes"
        } else if only_limit {
            "not shown: the time limit (a longer --time-limit may show it)"
        } else {
            "no"
        }
    };
    let mut table: Vec<[String; 4]> = Vec::new();

    // 1. The hill: work peaks just below the tightest and falls after it.
    let (mut hills, mut why) = (Vec::new(), Vec::new());
    let mut hill_limited = true;
    for &inst in &insts {
        let rows = of(inst, "backjumping");
        let done: Vec<&&Row> = rows.iter().filter(|r| ok(r)).collect();
        let peak = done.iter().max_by(|a, b| {
            msgs(a)
                .total_cmp(&msgs(b))
                .then(comp(b).total_cmp(&comp(a)))
        });
        let far = done.iter().filter(|r| comp(r) >= 150.0).map(|r| msgs(r));
        let stopped = stopped_near(&rows);
        match peak {
            Some(p) if (90.0..=101.0).contains(&comp(p)) && far.clone().all(|m| m < msgs(p)) => {
                hills.push(inst.to_string())
            }
            Some(p) if !stopped.is_empty() => why.push(format!(
                "{inst} (the time limit stopped {}; the finished peak is at {}%)",
                stopped.join(", "),
                comp(p)
            )),
            Some(p) => {
                hill_limited = false;
                why.push(format!("{inst} (peak at {}%)", comp(p)))
            }
            None => why.push(format!("{inst} (no run finished)")),
        }
    }
    table.push([
        "A hill: messages rise steeply towards the tightest bound and level out above it \
         (section 7.4.6, Figures 7.5-7.13)"
            .into(),
        format!(
            "backjumping's most messages at 90-101% of the tightest, and fewer at 150% and \
             above: {} of {} instances with two platforms or more",
            hills.len(),
            insts.len()
        ),
        verdict(!insts.is_empty() && why.is_empty(), hill_limited).into(),
        if why.is_empty() {
            "–".into()
        } else {
            format!("not at {}", why.join("; "))
        },
    ]);

    // 2. How compact an allocation the algorithm finds, by TST size.
    for (xs, nodes, figure) in [(&[2.0][..], "25", 110.0), (&[3.0, 4.0][..], "37-49", 130.0)] {
        let mut found = Vec::new();
        let mut short = Vec::new();
        let mut limited = true;
        for &inst in &insts {
            let rows: Vec<&Row> = thesis
                .iter()
                .filter(|r| str_of(r, "instance") == inst)
                .filter(|r| num(r, "x").is_some_and(|x| xs.contains(&x)))
                .collect();
            if rows.is_empty() {
                continue;
            }
            let from = rows
                .iter()
                .filter(|r| ok(r) && r.get("allocated") == Some(&Value::Bool(true)))
                .map(|r| comp(r))
                .fold(f64::INFINITY, f64::min);
            if from <= figure {
                found.push(format!("{inst} {from}%"));
            } else {
                let limit = rows
                    .iter()
                    .filter(|r| !ok(r) && comp(r) >= 100.0 && comp(r) <= figure)
                    .count();
                limited &= limit > 0;
                short.push(if from.is_finite() {
                    format!("{inst} only from {from}% ({limit} runs at 100-{figure}% stopped by the time limit)")
                } else {
                    format!("{inst} nowhere ({limit} runs at 100-{figure}% stopped by the time limit)")
                });
            }
        }
        if found.is_empty() && short.is_empty() {
            continue;
        }
        table.push([
            format!(
                "TSTs of {nodes} nodes allocated with bounds of at most {figure}% compactness \
                 (section 7.4.6)"
            ),
            if found.is_empty() {
                "allocated from: none within the thesis's figure".to_string()
            } else {
                format!("allocated from: {}", found.join(", "))
            },
            verdict(short.is_empty(), limited).into(),
            if short.is_empty() {
                "–".into()
            } else {
                short.join("; ")
            },
        ]);
    }

    // 3. Backjumping against chronological backtracking below the tightest.
    let (mut fewer, mut same, mut more, mut stopped) = (0, 0, 0, 0);
    let mut jumps = 0.0;
    for r in thesis
        .iter()
        .filter(|r| str_of(r, "backtracking") == "backjumping" && comp(r) < 100.0)
    {
        jumps += num(r, "backjumps").unwrap_or(0.0);
        let chrono = thesis.iter().find(|c| {
            str_of(c, "backtracking") == "chronological"
                && str_of(c, "instance") == str_of(r, "instance")
                && num(c, "bound") == num(r, "bound")
        });
        match chrono {
            Some(c) if ok(c) && ok(r) => match msgs(r).total_cmp(&msgs(c)) {
                std::cmp::Ordering::Less => fewer += 1,
                std::cmp::Ordering::Equal => same += 1,
                std::cmp::Ordering::Greater => more += 1,
            },
            Some(_) => stopped += 1,
            None => {}
        }
    }
    table.push([
        "Below the tightest, backjumping sends fewer messages than chronological \
         backtracking where it can cancel the allocation early, similar elsewhere (section \
         7.4.5)"
            .into(),
        format!(
            "bounds below the tightest where both finished: backjumping fewer at {fewer}, \
             the same at {same}, more at {more}; {jumps} backjumps in all"
        ),
        if fewer == 0 && more == 0 && same > 0 && stopped == 0 {
            "partly: similar everywhere, never fewer".into()
        } else {
            verdict(fewer > 0, stopped > 0).into()
        },
        if fewer > 0 {
            "–".into()
        } else if jumps == 0.0 {
            format!(
                "backjumping never jumped where it finished ({stopped} points stopped by the \
                 time limit in one method or both)"
            )
        } else {
            format!("its jumps saved no messages ({stopped} points stopped by the time limit)")
        },
    ]);

    // 4. The DisCSP's work as section 7.1 counts it.
    let done: Vec<&Row> = thesis.iter().filter(|r| ok(r)).collect();
    let sum = |k: &str| done.iter().filter_map(|r| num(r, k)).sum::<f64>();
    let (awcs, tries, constraint) = (
        sum("awcs_invocations"),
        sum("tries"),
        sum("messages_constraint"),
    );
    table.push([
        "AllocateTST checks every allocation step with AWCS across the platforms (sections \
         5.4, 7.1): AWCS invocations and constraint messages grow with the search"
            .into(),
        format!(
            "over {} finished runs: {awcs} AWCS invocations for {tries} tries ({:.2} per try), \
             {constraint} constraint messages ({:.0} per invocation)",
            done.len(),
            if tries > 0.0 { awcs / tries } else { 0.0 },
            if awcs > 0.0 { constraint / awcs } else { 0.0 }
        ),
        yes_no(awcs > 0.0 && constraint > 0.0).into(),
        if awcs > 0.0 {
            "–".into()
        } else {
            "no finished run invoked AWCS".into()
        },
    ]);

    // What rade's additions change, where both profiles finished the same point.
    let mut pairs = 0;
    let (mut t_thesis, mut t_rade) = (0.0, 0.0);
    for t in thesis.iter().filter(|r| ok(r)) {
        if let Some(r) = rade.iter().find(|r| {
            ok(r)
                && str_of(r, "instance") == str_of(t, "instance")
                && num(r, "bound") == num(t, "bound")
                && str_of(r, "backtracking") == str_of(t, "backtracking")
        }) {
            pairs += 1;
            t_thesis += num(t, "tries").unwrap_or(0.0);
            t_rade += num(r, "tries").unwrap_or(0.0);
        }
    }

    let _ = writeln!(
        s,
        "Section 7.4's findings against the thesis profile's runs (computed from the rows):\n\n\
         | the thesis | here | reproduced | where not, and why |\n|---|---|---|---|"
    );
    for [a, b, c, d] in table {
        let _ = writeln!(s, "| {a} | {b} | {c} | {d} |");
    }
    if pairs > 0 {
        let _ = writeln!(
            s,
            "\nWhat rade's additions change, at the {pairs} points both profiles finished: \
             {t_thesis} tries in the thesis's profile, {t_rade} in rade's (pruning cuts what \
             cannot fit the bound before it is tried; rade's profile checks the DisCSP once \
             per allocation, by bounds propagation, instead of AWCS after every step)."
        );
    }
    s.push('\n');
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    /// A finished bounded row of C2-P2 (tightest 200) at `compactness`%.
    fn row(bt: &str, compactness: f64, messages: u64, allocated: bool) -> Row {
        let v = json!({
            "instance": "C2-P2", "x": 2, "y": 2, "backtracking": bt, "status": "ok",
            "compactness": compactness, "bound": (compactness * 2.0) as i64,
            "messages_total": messages, "allocated": allocated, "tries": messages / 10,
            "backjumps": if bt == "backjumping" { 1 } else { 0 },
            "awcs_invocations": messages / 20, "messages_constraint": messages / 2,
        });
        v.as_object().expect("an object").clone()
    }

    fn sweep(peak_at: f64) -> Vec<Row> {
        let mut rows = Vec::new();
        for (c, m) in [
            (80.0, 50),
            (99.0, 400),
            (100.0, 300),
            (110.0, 100),
            (150.0, 40),
        ] {
            let m = if c == peak_at { 900 } else { m };
            rows.push(row("backjumping", c, m, c >= 100.0));
            // Chronological backtracking: more messages below the tightest.
            rows.push(row(
                "chronological",
                c,
                if c < 100.0 { m * 2 } else { m },
                c >= 100.0,
            ));
        }
        rows
    }

    fn findings_of(rows: &[Row]) -> Vec<String> {
        let mut s = String::new();
        findings(&mut s, rows, &[]);
        s.lines()
            .filter(|l| l.starts_with("| ") && !l.starts_with("| the thesis"))
            .map(str::to_string)
            .collect()
    }

    #[test]
    fn the_findings_say_yes_where_the_rows_show_them() {
        let lines = findings_of(&sweep(99.0));
        assert!(
            lines[0].contains("1 of 1 instances with two platforms or more | yes"),
            "{lines:?}"
        );
        assert!(lines[1].contains("C2-P2 100% | yes"), "{lines:?}");
        assert!(
            lines[2].contains("fewer at 2, the same at 0, more at 0"),
            "{lines:?}"
        );
        assert!(lines[2].contains("| yes |"), "{lines:?}");
    }

    #[test]
    fn the_findings_say_no_with_the_reason_where_the_rows_do_not() {
        // The peak above the tightest: no hill.
        let lines = findings_of(&sweep(150.0));
        assert!(
            lines[0].contains("| no | not at C2-P2 (peak at 150%)"),
            "{lines:?}"
        );
        // Runs the time limit stopped near the tightest are named as the reason.
        let mut rows = sweep(150.0);
        for r in rows
            .iter_mut()
            .filter(|r| num(r, "compactness") == Some(100.0))
        {
            r.insert("status".into(), json!("time limit"));
        }
        // ... and the verdict is then that the rows cannot tell, not "no".
        let lines = findings_of(&rows);
        assert!(
            lines[0].contains("| not shown: the time limit")
                && lines[0].contains("the time limit stopped 100%"),
            "{lines:?}"
        );
        // Allocated only from 150% with nothing stopped: no; with runs stopped at
        // 100-110%: not shown.
        let mut late = sweep(99.0);
        for r in late
            .iter_mut()
            .filter(|r| num(r, "compactness") < Some(150.0))
        {
            r.insert("allocated".into(), json!(false));
        }
        let lines = findings_of(&late);
        assert!(lines[1].contains("C2-P2 only from 150%"), "{lines:?}");
        assert!(lines[1].contains("| no |"), "{lines:?}");
        for r in rows
            .iter_mut()
            .filter(|r| num(r, "compactness") == Some(110.0))
        {
            r.insert("allocated".into(), json!(false));
        }
        let lines = findings_of(&rows);
        assert!(lines[1].contains("C2-P2 only from 150%"), "{lines:?}");
        assert!(
            lines[1].contains("| not shown: the time limit"),
            "{lines:?}"
        );
        // Backjumping no better than chronological: no.
        let same: Vec<Row> = sweep(99.0)
            .into_iter()
            .map(|mut r| {
                if str_of(&r, "backtracking") == "chronological" {
                    let twin = r.get("compactness").cloned();
                    let m = sweep(99.0)
                        .into_iter()
                        .find(|b| {
                            str_of(b, "backtracking") == "backjumping"
                                && b.get("compactness") == twin.as_ref()
                        })
                        .and_then(|b| b.get("messages_total").cloned());
                    r.insert("messages_total".into(), m.unwrap_or(json!(0)));
                }
                r
            })
            .collect();
        let lines = findings_of(&same);
        assert!(lines[2].contains("fewer at 0"), "{lines:?}");
        assert!(
            lines[2].contains("| partly: similar everywhere, never fewer |"),
            "{lines:?}"
        );
        // No rows at all: nothing claimed.
        assert!(findings_of(&[])
            .iter()
            .all(|l| !l.contains("| yes |") || l.contains("AWCS")));
    }
}
