//! The mission commands as a user runs them (issue 14): `rade execute` (carrier and
//! scenario missions, faults and repair, loops), `victim-search`, `supply-delivery` and
//! `comm-relay`: exit statuses, reports the benchmark's checker accepts, traces that pass
//! `rade trace check`.

use std::path::Path;

mod common;

use common::{carrier, check_report, rade, repo, run, succeeded, TempFile};

#[test]
fn execute_completes_a_carrier_mission_whose_report_and_trace_check() {
    let trace = TempFile::new("execute-trace.jsonl", "");
    let out = succeeded(
        rade()
            .args(["execute", "--json", "--trace"])
            .arg(&trace.0)
            .arg("--instance")
            .arg(carrier("C2-P3.json"))
            .output()
            .expect("runs"),
    );
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(r["mission"], "completed", "{r}");
    assert_eq!(r["repairs"], serde_json::json!([]));
    let executed = r["executed"].as_array().expect("executed");
    assert_eq!(executed.len(), 18);
    for e in executed {
        assert_eq!(e["status"], "done", "{e}");
        assert_eq!(
            e["actual_start"], e["planned_start"],
            "no fault: as planned"
        );
        assert!(e["pattern"].is_number() && e["index"].is_number(), "{e}");
    }
    // The planned schedule and the executed one both keep the benchmark's rules.
    check_report(&carrier("C2-P3.json"), &out.stdout);
    let mut actual = r.clone();
    actual["elementary"] = r["actual_elementary"].clone();
    actual["expected_execution_time"] = r["actual_makespan"].clone();
    check_report(&carrier("C2-P3.json"), actual.to_string().as_bytes());
    // Every conversation of the run conforms.
    succeeded(run(&["trace", "check"], &trace.0));
}

#[test]
fn execute_repairs_a_lost_uav_and_reports_a_mission_no_repair_can_save() {
    let trace = TempFile::new("rade-repair-trace.json", "");
    let lose = |fault: &str, trace: Option<&Path>| {
        let mut cmd = rade();
        cmd.args(["execute", "--json", "--fault", fault, "--instance"])
            .arg(carrier("C2-P3.json"));
        if let Some(t) = trace {
            cmd.arg("--trace").arg(t);
        }
        cmd.output().expect("runs")
    };
    // P2 lost at 100: what it had not done (and what it held) goes to P0 and P1.
    let out = lose("lose:P2@100", Some(&trace.0));
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(r["mission"], "completed", "{r}");
    let repairs = r["repairs"].as_array().expect("repairs");
    assert_eq!(repairs.len(), 1, "{r}");
    let fix = &repairs[0];
    assert_eq!(fix["lost"], serde_json::json!(["P2"]));
    assert_eq!(fix["outcome"], "completed");
    let at = fix["at"].as_i64().expect("at");
    let executed = r["executed"].as_array().expect("executed");
    assert_eq!(executed.len(), 18);
    for e in executed {
        assert_eq!(e["status"], "done", "{e}");
        if e["repair"] == 1 {
            assert_ne!(e["platform"], "P2", "{e}");
            assert!(e["actual_start"].as_i64() >= Some(at), "{e}");
        }
    }
    assert!(r["actual_makespan"].as_i64() > r["planned_makespan"].as_i64());
    // The first allocation is reported, and keeps the benchmark's rules.
    check_report(&carrier("C2-P3.json"), &out.stdout);
    succeeded(run(&["trace", "check"], &trace.0));
    // What was executed, before and after the repair, keeps the rules too; a report whose
    // action took less than its least duration does not.
    let report = TempFile::new("repaired.json", &out.stdout);
    let check = |file: &Path| {
        rade()
            .args(["report", "check", "--fault", "lose:P2@100", "--instance"])
            .arg(carrier("C2-P3.json"))
            .arg(file)
            .output()
            .expect("runs")
    };
    succeeded(check(&report.0));
    let mut bad = r.clone();
    let e = bad["executed"]
        .as_array_mut()
        .and_then(|v| v.iter_mut().find(|e| e["repair"] == 1))
        .expect("a repaired action");
    e["actual_end"] = e["actual_start"].clone();
    let bad = TempFile::new("too-fast.json", bad.to_string());
    let out = check(&bad.0);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stdout).contains("it takes at least"));

    // P0 lost: the only platform that can coordinate. No repair exists; the report says
    // which nodes were not done and why.
    let out = lose("lose:P0@100", None);
    assert_eq!(out.status.code(), Some(4));
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(r["mission"], "failed");
    let why = r["reason"].as_str().unwrap_or("");
    assert!(why.contains("no repair without P0"), "{why}");
    assert_eq!(r["repairs"][0]["outcome"], "no-allocation");
    let undone: Vec<&serde_json::Value> = r["executed"]
        .as_array()
        .expect("executed")
        .iter()
        .filter(|e| e["status"] != "done")
        .collect();
    assert!(!undone.is_empty());
    for e in undone {
        assert!(
            e["reason"]
                .as_str()
                .is_some_and(|w| w.contains("no repair")),
            "{e}"
        );
    }
}

#[test]
fn execute_runs_a_loop_whose_conditions_the_scenario_answers() {
    let out = rade()
        .args(["execute", "--json"])
        .arg(repo("tests/data/scenarios/victim_loop.json"))
        .output()
        .expect("runs");
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(r["mission"], "completed", "{r}");
    let nodes: Vec<&str> = r["executed"]
        .as_array()
        .expect("executed")
        .iter()
        .filter_map(|e| e["node"].as_str())
        .collect();
    for n in ["sweep_1", "sweep_2", "sweep_3", "tau4"] {
        assert!(nodes.contains(&n), "{n}: {r}");
    }
    let holds: Vec<bool> = r["expansions"]
        .as_array()
        .expect("expansions")
        .iter()
        .filter_map(|e| e["holds"].as_bool())
        .collect();
    assert_eq!(holds, [true, true, true, false]);
    let text = rade()
        .arg("execute")
        .arg(repo("tests/data/scenarios/victim_loop.json"))
        .output()
        .expect("runs");
    let text = String::from_utf8_lossy(&text.stdout);
    assert!(
        text.contains("tau1_more's condition, asked of cond@rade: false (the loop ends)"),
        "{text}"
    );
}

#[test]
fn execute_reports_a_failed_mission_and_refuses_bad_faults() {
    let scenario = repo("platforms/data/scenarios/victim_search_6_2.json");
    // 1.3x: tau4 ends 64 late, inside the bound (1800): the monitor lets it stand.
    let out = rade()
        .args(["execute", "--json", "--fault", "slow:flyto:1.3"])
        .arg(&scenario)
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(0));
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(r["actual_makespan"], 1339, "{r}");
    assert_eq!(r["deviations"][0]["node"], "tau4", "{r}");
    assert_eq!(r["deviations"][0]["absorbed"], true, "{r}");
    // 4x: past the bound (the allocation's target, which a repair would not keep either):
    // the delay stands, and says so.
    let out = rade()
        .args(["execute", "--json", "--fault", "slow:flyto:4"])
        .arg(&scenario)
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(0));
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(r["actual_makespan"], 1911, "{r}");
    assert!(
        r["deviations"][0]["why"]
            .as_str()
            .is_some_and(|w| w.contains("past its bound 1800")),
        "{r}"
    );
    assert_eq!(r["repairs"], serde_json::json!([]));
    // Both scanners lost: nothing is left to repair with.
    let out = rade()
        .args([
            "execute",
            "--json",
            "--fault",
            "lose:P1@10",
            "--fault",
            "lose:P2@10",
        ])
        .arg(&scenario)
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(4), "a failed mission exits 4");
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(r["mission"], "failed");
    assert!(r["reason"].as_str().is_some_and(|w| !w.is_empty()), "{r}");
    let out = rade()
        .args(["execute", "--fault", "slow:flyto:fast"])
        .arg(&scenario)
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("slow:flyto:fast") && err.contains("F is not a number"),
        "{err}"
    );
}

#[test]
fn supply_delivery_borrows_p3_rejects_adding_the_deadline_and_meets_it() {
    let bin = env!("CARGO_BIN_EXE_supply-delivery");
    let trace = TempFile::new("rade-supply-trace.json", "");
    let out = std::process::Command::new(bin)
        .args(["--json", "--trace"])
        .arg(&trace.0)
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(r["mission"], "completed", "{r}");
    assert_eq!(r["borrowed"]["platform"], "P3");
    assert_eq!(r["borrowed"]["answer"], "inform");
    let proposals = r["proposals"].as_array().expect("proposals");
    assert_eq!(proposals.len(), 2, "{r}");
    assert!(proposals[0]["makespan"].as_i64() > Some(1800));
    assert!(proposals[0]["verdict"]
        .as_str()
        .is_some_and(|v| v.contains("deadline 1800 added")));
    assert_eq!(proposals[1]["verdict"], "approved");
    let makespan = r["expected_execution_time"].as_i64().expect("a makespan");
    assert!(makespan <= 1800, "{makespan}");
    assert_eq!(r["actual_makespan"].as_i64(), Some(makespan));
    // The deadline needs the borrowed platform.
    assert!(
        r["executed"]
            .as_array()
            .expect("executed")
            .iter()
            .any(|e| e["platform"] == "P3"),
        "{r}"
    );
    check_report(
        &repo("platforms/data/carrier/supply_delivery_6_3.json"),
        &out.stdout,
    );
    let report = TempFile::new("supply.json", &out.stdout);
    succeeded(
        rade()
            .args(["report", "check", "--instance"])
            .arg(repo("platforms/data/carrier/supply_delivery_6_3.json"))
            .arg(&report.0)
            .output()
            .expect("runs"),
    );
    succeeded(run(&["trace", "check"], &trace.0));

    // Any carrier instance, a deadline of one's own; a bad deadline is refused.
    let out = std::process::Command::new(bin)
        .args(["--json", "--deadline", "200", "--instance"])
        .arg(carrier("C2-P3.json"))
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert!(r["expected_execution_time"].as_i64() <= Some(200), "{r}");
    assert_eq!(r["borrowed"], serde_json::Value::Null);
    let out = std::process::Command::new(bin)
        .args(["--deadline", "-5"])
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
    let out = std::process::Command::new(bin)
        .args(["--borrow", "P9"])
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no platform P9"));
}

#[test]
fn comm_relay_plans_a_chain_around_the_building_and_holds_it_while_the_data_goes() {
    let bin = env!("CARGO_BIN_EXE_comm-relay");
    let trace = TempFile::new("rade-relay-trace.json", "");
    let out = std::process::Command::new(bin)
        .args(["--json", "--trace"])
        .arg(&trace.0)
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(r["mission"], "completed", "{r}");
    let executed = r["executed"].as_array().expect("executed");
    let of = |action: &str| -> Vec<&serde_json::Value> {
        executed.iter().filter(|e| e["action"] == action).collect()
    };
    let send = of("send-data");
    let [send] = send.as_slice() else {
        panic!("one send: {r}")
    };
    let holds = of("relay");
    assert_eq!(holds.len(), 3, "three relays around the building: {r}");
    assert_eq!(of("flyto").len(), 3);
    let mut platforms: Vec<&str> = holds
        .iter()
        .filter_map(|h| h["platform"].as_str())
        .collect();
    platforms.sort();
    platforms.dedup();
    assert_eq!(platforms.len(), 3, "one platform per point: {r}");
    for h in &holds {
        assert!(
            h["actual_start"].as_i64() <= send["actual_start"].as_i64(),
            "{h}"
        );
        assert!(
            h["actual_end"].as_i64() >= send["actual_end"].as_i64(),
            "{h}"
        );
        // Each relay flew to its point itself.
        let k = h["node"]
            .as_str()
            .unwrap_or("")
            .trim_start_matches("tau1_hold");
        let fly = executed
            .iter()
            .find(|e| e["node"] == format!("tau1_fly{k}"))
            .expect("its flight");
        assert_eq!(fly["platform"], h["platform"]);
    }
    // Figure 6.22: the platform in the area wins the next relay's auction, but its flight
    // there would overlap its hold of the point it already relays: it refuses the subtree,
    // and the relay goes to the next candidate.
    let offers = r["subtree_offers"].as_array().expect("subtree_offers");
    let platform_of = |node: &str| {
        executed
            .iter()
            .find(|e| e["node"] == node)
            .and_then(|e| e["platform"].as_str())
            .unwrap_or("?")
    };
    let refused: Vec<&serde_json::Value> =
        offers.iter().filter(|o| o["answer"] == "refused").collect();
    assert!(!refused.is_empty(), "no refusal: {r}");
    for o in &refused {
        let (node, to) = (
            o["node"].as_str().unwrap_or(""),
            o["to"].as_str().unwrap_or(""),
        );
        let k: u32 = node
            .trim_start_matches("tau1_relay")
            .parse()
            .expect("a relay");
        // The refusing platform holds an earlier point, and its conflict names that hold.
        let held = (1..k).find(|j| platform_of(&format!("tau1_hold{j}")) == to);
        let j = held.unwrap_or_else(|| panic!("{to} refused {node} holding nothing: {r}"));
        let conflict = o["conflict"].as_array().expect("a conflict");
        assert!(
            conflict.iter().any(|c| c == &format!("tau1_hold{j}")),
            "{o}"
        );
    }
    for k in 1..=3 {
        let node = format!("tau1_relay{k}");
        let mine: Vec<&serde_json::Value> = offers.iter().filter(|o| o["node"] == node).collect();
        // Every candidate but the last refused; the last took it and flew and held.
        let (last, before) = mine.split_last().expect("offered");
        assert!(before.iter().all(|o| o["answer"] == "refused"), "{r}");
        assert_eq!(last["answer"], "allocated", "{r}");
        assert_eq!(last["to"], platform_of(&format!("tau1_hold{k}")), "{r}");
        assert_eq!(last["by"], "OBS");
    }
    succeeded(run(&["trace", "check"], &trace.0));
    let text = std::process::Command::new(bin).output().expect("runs");
    let text = String::from_utf8_lossy(&text.stdout);
    assert!(
        text.starts_with("relay chain: Station -> tau1_point1"),
        "{text}"
    );
    assert!(
        text.contains("OBS offered tau1_relay2 to R3: refused (conflict tau1_hold1"),
        "{text}"
    );
    // A relay lost on its way: the surveyor's send (at 500) went through without it, and
    // no repair from when the loss is known can hold the point by then (the send's actual
    // start still bounds the hold's): the mission fails and says why, and its report
    // re-validates (what was done keeps the rules).
    let lost = std::process::Command::new(bin)
        .args(["--json", "--fault", "lose:R2@100"])
        .output()
        .expect("runs");
    assert_eq!(
        lost.status.code(),
        Some(4),
        "{}",
        String::from_utf8_lossy(&lost.stderr)
    );
    let f: serde_json::Value = serde_json::from_slice(&lost.stdout).expect("json");
    assert_eq!(f["mission"], "failed", "{f}");
    let repair = &f["repairs"][0];
    assert_eq!(repair["outcome"], "no-allocation", "{f}");
    assert_eq!(repair["lost"][0], "R2", "{f}");
    let why = repair["reason"].as_str().unwrap_or("");
    assert!(why.contains("HS3 <= 500"), "{why}");
    let report = TempFile::new("rade-relay-lost.json", &lost.stdout);
    let scenario = repo("platforms/data/scenarios/comm_relay_goal_6_4.json");
    succeeded(
        rade()
            .args(["report", "check", "--fault", "lose:R2@100", "--scenario"])
            .arg(&scenario)
            .arg(&report.0)
            .output()
            .expect("runs"),
    );
    // Too few platforms for the chain: said before anything runs.
    let out = std::process::Command::new(bin)
        .args(["--max-platforms", "3"])
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("needs 3 relays and a surveyor"));
}

#[test]
fn victim_search_runs_section_6_2s_mission_to_the_end() {
    let bin = env!("CARGO_BIN_EXE_victim-search");
    let out = std::process::Command::new(bin).output().expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).expect("utf-8");
    assert!(text.contains("completed at 1275"), "{text}");
    // The execution as it unfolds, before the report: each start, then each node as its
    // sub-TST's end comes back, planned beside actual.
    let unfold = text
        .find("execution as it unfolds:")
        .expect("the unfolding");
    let report = text.find("completed at 1275").expect("the report");
    assert!(unfold < report, "{text}");
    assert!(text.contains("at 0: OP starts tau0 on P1"), "{text}");
    assert!(
        text.contains("tau2 (scan) on P2: 0 .. 1030, planned 0 .. 1030, done"),
        "{text}"
    );
    // Section 6.2.2's allocation, as the thesis narrates it.
    assert!(text.contains("P1 was delegated tau0 tau1 tau3"), "{text}");
    assert!(text.contains("P2 was delegated tau2 tau4"), "{text}");
    assert!(
        text.contains("P1 plan |") && text.contains("P1 done |"),
        "{text}"
    );
    // A head wind on the way back: tau4 ends late, inside the bound. Both UAVs lost:
    // the mission fails.
    let out = std::process::Command::new(bin)
        .args(["--json", "--fault", "slow:flyto:1.5"])
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(0));
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(r["deviations"][0]["absorbed"], true, "{r}");
    let out = std::process::Command::new(bin)
        .args(["--json", "--fault", "lose:P1@10", "--fault", "lose:P2@10"])
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(4));
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(r["mission"], "failed");
    let out = std::process::Command::new(bin)
        .args(["--realtime", "0"])
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
}
