//! `rade report check --scenario FILE REPORT` (issue 14): a scenario mission's JSON report
//! re-validated against the scenario's platform models, independently of the agents that
//! ran it: the mission binaries' reports pass, a tampered one fails naming the rule, a
//! repaired run passes with who actually did each action, and a TST that expands at run
//! time is refused with the reason.

mod common;

use common::{rade, repo, TempFile};

fn check(scenario: &str, report: &[u8], extra: &[&str]) -> std::process::Output {
    let file = TempFile::new("report.json", report);
    rade()
        .args(["report", "check", "--scenario"])
        .arg(repo(scenario))
        .args(extra)
        .arg(&file.0)
        .output()
        .expect("runs")
}

fn stdout(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn the_mission_binaries_reports_re_validate_and_a_tampered_one_does_not() {
    let victim = std::process::Command::new(env!("CARGO_BIN_EXE_victim-search"))
        .arg("--json")
        .output()
        .expect("runs");
    assert!(victim.status.success());
    let scenario = "platforms/data/scenarios/victim_search_6_2.json";
    let o = check(scenario, &victim.stdout, &[]);
    assert!(o.status.success(), "{}", stdout(&o));
    assert!(stdout(&o).starts_with("ok"), "{}", stdout(&o));
    // The relay chain, planned from the goal node as the binary plans it.
    let relay = std::process::Command::new(env!("CARGO_BIN_EXE_comm-relay"))
        .arg("--json")
        .output()
        .expect("runs");
    assert!(relay.status.success());
    let o = check(
        "platforms/data/scenarios/comm_relay_goal_6_4.json",
        &relay.stdout,
        &[],
    );
    assert!(o.status.success(), "{}", stdout(&o));
    // A scan that took 1 step instead of its flight over the area.
    let mut r: serde_json::Value = serde_json::from_slice(&victim.stdout).expect("json");
    let first = &mut r["executed"][0];
    first["actual_end"] = (first["actual_start"].as_i64().expect("start") + 1).into();
    let o = check(scenario, r.to_string().as_bytes(), &[]);
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    assert!(
        stdout(&o).contains("tau2 took 1; it takes at least"),
        "{}",
        stdout(&o)
    );
    // The flight home started before the scans ended: the sequence is broken.
    let mut r: serde_json::Value = serde_json::from_slice(&victim.stdout).expect("json");
    for e in r["executed"].as_array_mut().expect("executed") {
        if e["node"] == "tau4" {
            let d =
                e["actual_end"].as_i64().expect("end") - e["actual_start"].as_i64().expect("start");
            e["actual_start"] = 0.into();
            e["actual_end"] = d.into();
        }
    }
    let o = check(scenario, r.to_string().as_bytes(), &[]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stdout(&o).contains("tau0: tau4 starts at 0, before tau1 ended"),
        "{}",
        stdout(&o)
    );
}

#[test]
fn a_repaired_scenario_mission_re_validates_with_who_did_each_action() {
    let o = rade()
        .args(["execute", "--json", "--fault", "lose:P1@10"])
        .arg(repo("platforms/data/scenarios/victim_search_6_2.json"))
        .output()
        .expect("runs");
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    assert_eq!(r["mission"], "completed", "{r}");
    assert_eq!(r["repairs"].as_array().map(Vec::len), Some(1), "{r}");
    let o = check(
        "platforms/data/scenarios/victim_search_6_2.json",
        &o.stdout,
        &["--fault", "lose:P1@10"],
    );
    assert!(o.status.success(), "{}", stdout(&o));
}

#[test]
fn a_mission_expanded_at_run_time_is_refused_with_the_reason() {
    let o = check(
        "tests/data/scenarios/victim_loop.json",
        b"{\"executed\": []}",
        &[],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("expanded at run time"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let o = rade()
        .args(["report", "check", "report.json"])
        .output()
        .expect("runs");
    assert_eq!(
        o.status.code(),
        Some(2),
        "neither --scenario nor --instance"
    );
}

/// Issue 24's forged reports (`tests/data/hostile/reports/`, written from genuine ones by
/// `scripts/forge_reports.py`): each was accepted with exit 0 before; each is refused with
/// exit 1 and the rule it breaks.
#[test]
fn forged_reports_are_refused_with_the_rule_they_break() {
    let victim = "platforms/data/scenarios/victim_search_6_2.json";
    let assigned = "tests/data/scenarios/victim_assigned.json";
    let cases: [(&str, &str, &str); 14] = [
        (
            "victim-missing-node.json",
            victim,
            "completed, but tau4 was not done",
        ),
        (
            "victim-no-records.json",
            victim,
            "completed, but tau2 was not done",
        ),
        (
            "victim-status-Done.json",
            victim,
            "status \"Done\" is not one of",
        ),
        (
            "victim-status-skipped.json",
            victim,
            "status \"skipped\" is not one of",
        ),
        ("victim-wrapping.json", victim, "times must be from 0 to"),
        ("victim-negative.json", victim, "tau2 runs from -10000"),
        (
            "victim-past-bound.json",
            victim,
            "after the mission's bound 1800",
        ),
        ("victim-makespan.json", victim, "actual_makespan is 100"),
        ("victim-repair-index.json", victim, "under repair 1"),
        (
            "assigned-tau4-on-P1.json",
            assigned,
            "the TST assigns it to P2",
        ),
        (
            "assigned-one-scanner.json",
            assigned,
            "tau2.P != tau3.P does not hold",
        ),
        (
            "C2-P3-missing-job.json",
            "",
            "completed, but unload-box 1 3 was not done",
        ),
        (
            "C2-P3-empty.json",
            "",
            "completed, but load-box 0 0 was not done",
        ),
        ("C2-P3-wrapping.json", "", "times must be from 0 to"),
    ];
    for (file, scenario, reason) in cases {
        let report = repo("tests/data/hostile/reports").join(file);
        let mut cmd = rade();
        cmd.args(["report", "check"]);
        if scenario.is_empty() {
            cmd.arg("--instance")
                .arg(repo("platforms/data/carrier/C2-P3.json"));
        } else {
            cmd.arg("--scenario").arg(repo(scenario));
        }
        let o = cmd.arg(&report).output().expect("runs");
        assert_eq!(o.status.code(), Some(1), "{file}: {}", stdout(&o));
        assert!(stdout(&o).contains(reason), "{file}: {}", stdout(&o));
    }
}
