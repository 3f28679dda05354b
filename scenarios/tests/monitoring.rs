//! Actions that deviate, and the mission's monitor (issue 27; thesis section 4.2, step 4),
//! as a user runs them: `--disturb SEED:SPREAD` on `rade execute` and the mission binaries,
//! late actions whose delay stands or is refused, reports the independent checker accepts
//! with the disturbance's spread and refuses without it.

mod common;

use common::{carrier, rade, repo, succeeded, TempFile};

fn json(out: &std::process::Output) -> serde_json::Value {
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "{e}: {}\n{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        )
    })
}

/// The report without what differs from run to run (ids, wall times).
fn comparable(mut r: serde_json::Value) -> serde_json::Value {
    if let Some(o) = r.as_object_mut() {
        for k in ["mission_id", "wall_ms", "took_ms", "messages", "elapsed_ms"] {
            o.remove(k);
        }
    }
    r
}

fn check(args: &[&str], report: &serde_json::Value) -> std::process::Output {
    let file = TempFile::new("monitoring-report.json", report.to_string());
    rade()
        .args(["report", "check"])
        .args(args)
        .arg(&file.0)
        .output()
        .expect("runs")
}

#[test]
fn a_disturbed_carrier_mission_completes_with_its_delays_standing_and_checks() {
    let gen = succeeded(
        rade()
            .args(["carrier", "generate", "10", "4"])
            .output()
            .expect("runs"),
    );
    let inst = TempFile::new("monitoring-C10-P4.json", &gen.stdout);
    let run = |extra: &[&str]| {
        rade()
            .args(["execute", "--json", "--instance"])
            .arg(&inst.0)
            .args(extra)
            .output()
            .expect("runs")
    };
    let out = succeeded(run(&["--disturb", "7:0.3"]));
    let r = json(&out);
    assert_eq!(r["mission"], "completed", "{r}");
    let executed = r["executed"].as_array().expect("executed");
    let moved = executed
        .iter()
        .filter(|e| e["actual_end"] != e["planned_end"])
        .count();
    assert!(moved * 2 > executed.len(), "most actions deviate: {moved}");
    let deviations = r["deviations"].as_array().expect("late actions listed");
    assert!(!deviations.is_empty());
    for d in deviations {
        // No bound on C10-P4: every delay can stand.
        assert_eq!(d["absorbed"], true, "{d}");
        assert!(d["late_by"].as_i64().is_some_and(|l| l > 0), "{d}");
        let rec = executed
            .iter()
            .find(|e| e["node"] == d["node"])
            .expect("a record");
        assert_eq!(rec["actual_end"], d["end"], "the record keeps the late end");
    }
    assert_eq!(r["repairs"], serde_json::json!([]), "nothing repaired");
    let inst_arg = inst.0.to_str().expect("utf-8");
    let ok = check(&["--instance", inst_arg, "--disturb", "7:0.3"], &r);
    assert_eq!(
        ok.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&ok.stdout)
    );
    // The check can fail: without the disturbance, the fast actions are too fast.
    let bad = check(&["--instance", inst_arg], &r);
    assert_eq!(bad.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&bad.stdout).contains("it takes at least"),
        "{}",
        String::from_utf8_lossy(&bad.stdout)
    );
    // Reproducible, and a spread of 0 is the run without a disturbance.
    assert_eq!(
        comparable(json(&succeeded(run(&["--disturb", "7:0.3"])))),
        comparable(r)
    );
    assert_eq!(
        comparable(json(&succeeded(run(&["--disturb", "7:0"])))),
        comparable(json(&succeeded(run(&[])))),
    );
}

#[test]
fn a_delay_past_the_bound_stands_and_says_so() {
    let scenario = repo("platforms/data/scenarios/victim_search_6_2.json");
    // tau3 draws 1.26x: 268 late. The bound (1300 here) is the allocation's target, which a
    // repair would not keep either: the delay stands, and its deviation says so.
    let out = succeeded(
        rade()
            .args(["execute", "--json", "--disturb", "3:0.5", "--bound", "1300"])
            .arg(&scenario)
            .output()
            .expect("runs"),
    );
    let r = json(&out);
    assert_eq!(r["mission"], "completed", "{r}");
    assert_eq!(r["repairs"], serde_json::json!([]), "nothing repaired: {r}");
    let deviations = r["deviations"].as_array().expect("late actions listed");
    assert!(deviations.iter().all(|d| d["absorbed"] == true), "{r}");
    assert!(
        deviations.iter().any(|d| d["why"]
            .as_str()
            .is_some_and(|w| w.contains("past its bound 1300"))),
        "{r}"
    );
}

/// What the monitor decides, and what it says, does not depend on which platform's
/// question arrives first: C10-P4's 70 late actions get the same answers, with the same
/// predicted ends, on one thread and on two, run after run. (Before, the prediction
/// counted every delay already decided, so its text, and with a deadline its answer,
/// followed the order of arrival.)
#[test]
fn the_monitors_decisions_are_the_same_on_any_number_of_threads() {
    let gen = succeeded(
        rade()
            .args(["carrier", "generate", "10", "4"])
            .output()
            .expect("runs"),
    );
    let inst = TempFile::new("monitoring-threads-C10-P4.json", &gen.stdout);
    let run = |threads: &str| {
        let out = rade()
            .args([
                "execute",
                "--json",
                "--disturb",
                "7:0.3",
                "--threads",
                threads,
            ])
            .arg("--instance")
            .arg(&inst.0)
            .output()
            .expect("runs");
        comparable(json(&succeeded(out)))
    };
    let one = run("1");
    let whys: std::collections::HashSet<&str> = one["deviations"]
        .as_array()
        .expect("deviations")
        .iter()
        .filter_map(|d| d["why"].as_str())
        .collect();
    assert!(whys.len() > 3, "the predictions differ by delay: {whys:?}");
    for _ in 0..3 {
        assert_eq!(run("2"), one);
    }
}

#[test]
fn the_three_missions_run_disturbed_and_their_reports_check() {
    for (bin, scenario) in [
        (
            env!("CARGO_BIN_EXE_victim-search"),
            Some("platforms/data/scenarios/victim_search_6_2.json"),
        ),
        (env!("CARGO_BIN_EXE_supply-delivery"), None),
        (
            env!("CARGO_BIN_EXE_comm-relay"),
            Some("platforms/data/scenarios/comm_relay_goal_6_4.json"),
        ),
    ] {
        let out = std::process::Command::new(bin)
            .args(["--json", "--disturb", "3:0.5"])
            .output()
            .expect("runs");
        let r = json(&out);
        let r = if r.get("execution").is_some() {
            r["execution"].clone()
        } else {
            r
        };
        assert_eq!(out.status.code(), Some(0), "{bin}: {r}");
        assert_eq!(r["mission"], "completed", "{bin}: {r}");
        let moved = r["executed"]
            .as_array()
            .expect("executed")
            .iter()
            .filter(|e| e["actual_end"] != e["planned_end"])
            .count();
        assert!(moved > 0, "{bin}: actual times differ from planned");
        if let Some(s) = scenario {
            let ok = check(
                &[
                    "--scenario",
                    repo(s).to_str().expect("utf-8"),
                    "--disturb",
                    "3:0.5",
                ],
                &r,
            );
            assert_eq!(
                ok.status.code(),
                Some(0),
                "{bin}: {}",
                String::from_utf8_lossy(&ok.stdout)
            );
        } else {
            let inst = carrier("supply_delivery_6_3.json");
            let ok = check(
                &[
                    "--instance",
                    inst.to_str().expect("utf-8"),
                    "--disturb",
                    "3:0.5",
                ],
                &r,
            );
            assert_eq!(
                ok.status.code(),
                Some(0),
                "{bin}: {}",
                String::from_utf8_lossy(&ok.stdout)
            );
        }
    }
    // comm-relay's relays hold until the data is sent: a late send they cannot outlast
    // is refused, and the mission fails saying which constraint.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_comm-relay"))
        .args(["--json", "--disturb", "7:0.2"])
        .output()
        .expect("runs");
    let r = json(&out);
    assert_eq!(out.status.code(), Some(4), "{r}");
    let d = &r["deviations"][0];
    assert_eq!(d["absorbed"], false, "{r}");
    // Each repair books the send again on the only platform that can, as late each
    // time (the disturbance is the node's): the most repairs a mission gets, then a
    // clean failure.
    assert_eq!(r["repairs"].as_array().map(Vec::len), Some(3), "{r}");
    assert!(
        r["reason"]
            .as_str()
            .is_some_and(|w| w.contains("after 3 repairs")),
        "{r}"
    );
    assert!(
        d["why"].as_str().is_some_and(|w| w.contains("breaks")),
        "{d}"
    );
}
