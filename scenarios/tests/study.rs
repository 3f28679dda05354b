//! `rade study` as a researcher runs it (issue 15): the experiments on their own instances
//! (`--instances`), every output written (CSV, JSON, plots as SVG and PNG, the summary),
//! the results checked against each other (every allocation re-validated, the centralized
//! solver's proven optimum equal to rade's, repeated runs giving the same counts),
//! resuming where a study stopped, and located errors for bad input.

use std::path::{Path, PathBuf};

mod common;

use common::{carrier, check_report, rade};

/// A results folder of its own, removed when dropped.
struct TempDir(PathBuf);

impl TempDir {
    fn new(name: &str) -> TempDir {
        let p = std::env::temp_dir().join(format!("rade-study-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).expect("mkdir");
        TempDir(p)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn rows(out: &Path, experiment: &str) -> Vec<serde_json::Value> {
    let text = std::fs::read_to_string(out.join(format!("{experiment}.json"))).expect("json");
    serde_json::from_str::<Vec<serde_json::Value>>(&text).expect("an array of rows")
}

#[test]
fn the_quick_study_runs_every_experiment_and_its_results_agree() {
    let dir = TempDir::new("quick");
    let out = dir.0.join("results");
    // The README's command with --quick, as CI runs it.
    let o = rade()
        .args(["study", "--quick", "--out"])
        .arg(&out)
        .output()
        .expect("runs");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    for f in [
        "scalability.csv",
        "scalability.json",
        "tightest.csv",
        "bounded.csv",
        "bounded.json",
        "strategies.csv",
        "central.csv",
        "discsp.csv",
        "summary.md",
        "plots/fig7_2_messages.png",
        "plots/fig7_2_messages.svg",
        "plots/fig7_3_ratio.png",
        "plots/fig7_4_time_p1.png",
        "plots/fig7_11_messages.png",
        "plots/fig7_16_central.svg",
        "plots/fig7_19_central_C1.png",
    ] {
        assert!(out.join(f).exists(), "{f} missing; {stderr}");
    }
    // Every tightest proven; the bounded sweep allocates at and above it and nowhere
    // below, every allocation re-validated.
    let tightest = rows(&out, "tightest");
    assert_eq!(tightest.len(), 6);
    let bounded = rows(&out, "bounded");
    for t in &tightest {
        assert_eq!(t["tightest_proven"], true, "{t}");
        let name = t["instance"].as_str().expect("instance");
        let optimum = t["expected_execution_time"].as_i64().expect("tightest");
        for r in bounded.iter().filter(|r| r["instance"] == name) {
            assert_eq!(r["status"], "ok", "{r}");
            let b = r["bound"].as_i64().expect("bound");
            assert_eq!(r["allocated"] == true, b >= optimum, "{r}");
            if r["allocated"] == true {
                assert_eq!(r["valid"], true, "{r}");
            }
        }
        // The centralized solver proves the same optimum as rade, by agents too.
        let central: Vec<_> = rows(&out, "central")
            .into_iter()
            .filter(|r| r["instance"] == name)
            .collect();
        assert_eq!(central.len(), 2);
        for c in central {
            assert_eq!(c["tightest_proven"], true, "{c}");
            assert_eq!(c["expected_execution_time"], optimum, "{c}");
            assert_eq!(c["valid"], true, "{c}");
        }
    }
    // Section 7.1's counts, by kind, for every run by agents.
    for r in rows(&out, "scalability")
        .iter()
        .filter(|r| r["mode"] != "alone")
    {
        assert_eq!(r["status"], "ok", "{r}");
        for k in [
            "messages_auction",
            "messages_delegation",
            "messages_constraint",
            "peak_rss_kb",
        ] {
            assert!(r[k].as_u64().is_some(), "{k} in {r}");
        }
    }
    // AWCS on one variable per agent solves the one-box cases at their tightest.
    for r in rows(&out, "discsp").iter().filter(|r| r["boxes"] == 1) {
        assert_eq!(r["verdict"], "solved", "{r}");
        assert_eq!(r["expected_execution_time"], r["tightest"], "{r}");
        // AWCS's own values, re-validated by the benchmark's rules like every allocation.
        assert_eq!(r["valid"], true, "{r}");
    }
    // Runs repeated give the same counts.
    let repeat: Vec<serde_json::Value> = std::fs::read_to_string(out.join("repeat.jsonl"))
        .expect("repeat.jsonl")
        .lines()
        .map(|l| serde_json::from_str(l).expect("row"))
        .collect();
    assert!(repeat.len() >= 8, "{repeat:?}");
    assert!(repeat.iter().all(|r| r["same"] == true), "{repeat:?}");
    let summary = std::fs::read_to_string(out.join("summary.md")).expect("summary");
    for text in [
        "**Checks:** every allocation re-validated",
        "**Determinism:**",
        "![Messages between platforms",
        "| C2-P3 | 181 | yes |",
        "| B1-P2 |",
        "| instance | proven tightest | proved by | not proved by |",
        "| C2-P3 | 181 | rade alone, pumpkin, rade by agents | – |",
    ] {
        assert!(summary.contains(text), "{text} missing from {summary}");
    }

    // Started again with the same settings, nothing runs again.
    let again = rade()
        .args(["study", "--quick", "--out"])
        .arg(&out)
        .output()
        .expect("runs");
    let stderr = String::from_utf8_lossy(&again.stderr);
    assert!(again.status.success(), "{stderr}");
    assert_eq!(stderr.matches(" 0 to run").count(), 6, "{stderr}");
    // A study cut short (its last row lost, a line half written) resumes with that run.
    let path = out.join("bounded.jsonl");
    let text = std::fs::read_to_string(&path).expect("rows");
    let kept: Vec<&str> = text.lines().collect();
    std::fs::write(
        &path,
        kept[..kept.len() - 1].join("\n") + "\n{\"key\": \"cut sh",
    )
    .expect("write");
    let resumed = rade()
        .args(["study", "--quick", "--out"])
        .arg(&out)
        .arg("bounded")
        .output()
        .expect("runs");
    let stderr = String::from_utf8_lossy(&resumed.stderr);
    assert!(resumed.status.success(), "{stderr}");
    let n = bounded.len();
    assert!(
        stderr.contains(&format!(
            "bounded: {n} runs, {} done before, 1 to run",
            n - 1
        )),
        "{stderr}"
    );
    // Other settings on the same folder are refused, not mixed in.
    let other = rade()
        .args(["study", "--quick", "--time-limit", "3", "--out"])
        .arg(&out)
        .arg("bounded")
        .output()
        .expect("runs");
    assert_eq!(other.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&other.stderr).contains("other settings"));
    // `--report-only` re-validates every stored row: a genuine folder reports, a row whose
    // expected execution time was forged, a line that is not a row, or a missing manifest
    // is refused with the file and the reason (issue 24).
    let report_only = |what: &str| {
        let o = rade()
            .args(["study", "--quick", "--report-only", "--out"])
            .arg(&out)
            .output()
            .expect("runs");
        (
            o.status.code(),
            format!("{what}: {}", String::from_utf8_lossy(&o.stderr)),
        )
    };
    let (code, err) = report_only("genuine");
    assert_eq!(code, Some(0), "{err}");
    let path = out.join("scalability.jsonl");
    let genuine = std::fs::read_to_string(&path).expect("rows");
    let mut lines: Vec<serde_json::Value> = genuine
        .lines()
        .map(|l| serde_json::from_str(l).expect("a row"))
        .collect();
    let forged = lines
        .iter_mut()
        .find(|r| r["valid"] == true)
        .expect("a valid row");
    forged["expected_execution_time"] = (forged["expected_execution_time"]
        .as_i64()
        .expect("a makespan")
        - 1)
    .into();
    let text: Vec<String> = lines.iter().map(|r| r.to_string()).collect();
    std::fs::write(&path, text.join("\n") + "\n").expect("write");
    let (code, err) = report_only("forged makespan");
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("scalability.jsonl: row 1") && err.contains("but the schedule ends at"),
        "{err}"
    );
    std::fs::write(&path, genuine.clone() + "not a row\n").expect("write");
    let (code, err) = report_only("garbage line");
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("not a row"), "{err}");
    std::fs::write(&path, &genuine).expect("write");
    std::fs::remove_file(out.join("study.json")).expect("remove");
    let (code, err) = report_only("no manifest");
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("study.json"), "{err}");
}

#[test]
fn a_study_of_given_instances_sweeps_their_bounds() {
    let dir = TempDir::new("given");
    let inst = dir.0.join("inst");
    std::fs::create_dir_all(&inst).expect("mkdir");
    // Any instance in the format, not only the canonical ones: C1-P3 with P2 slower.
    let mut c = serde_json::from_str::<serde_json::Value>(
        &std::fs::read_to_string(carrier("C1-P3.json")).expect("read"),
    )
    .expect("json");
    c["name"] = "slow-P2".into();
    c["platforms"][2]["speed_empty"] = 3.into();
    std::fs::write(inst.join("slow.json"), c.to_string()).expect("write");
    let out = dir.0.join("results");
    let o = rade()
        .args(["study", "--quick", "--out"])
        .arg(&out)
        .arg("--instances")
        .arg(&inst)
        .arg("bounded")
        .output()
        .expect("runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let t = &rows(&out, "tightest")[0];
    assert_eq!(t["instance"], "slow-P2");
    assert_eq!(t["tightest_proven"], true, "{t}");
    let optimum = t["expected_execution_time"].as_i64().expect("tightest");
    let bounded = rows(&out, "bounded");
    assert_eq!(bounded.len(), 21);
    for r in &bounded {
        assert_eq!(
            r["allocated"] == true,
            r["bound"].as_i64() >= Some(optimum),
            "{r}"
        );
    }
}

#[test]
fn the_centralized_baseline_reports_an_allocation_the_benchmark_checker_accepts() {
    let o = rade()
        .args([
            "baseline",
            "csp",
            "--json",
            "--time-limit",
            "20",
            "--instance",
        ])
        .arg(carrier("C2-P3.json"))
        .output()
        .expect("runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    assert_eq!(r["expected_execution_time"], 181, "{r}");
    assert_eq!(r["tightest_proven"], true, "{r}");
    assert!(r["improvements"].as_array().is_some_and(|v| !v.is_empty()));
    check_report(&carrier("C2-P3.json"), &o.stdout);
}

#[test]
fn bad_study_input_is_refused_with_the_file_and_the_reason() {
    let dir = TempDir::new("bad");
    let bad = dir.0.join("broken.json");
    std::fs::write(&bad, "{\"format\": \"carrier-benchmark/1\", \"name\": ").expect("write");
    let o = rade()
        .args(["study", "--quick", "--out"])
        .arg(dir.0.join("out"))
        .arg("--instances")
        .arg(&bad)
        .output()
        .expect("runs");
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("broken.json") && e.contains("JSON"), "{e}");
    let o = rade()
        .args(["study", "--quick", "--time-limit=0", "--out"])
        .arg(dir.0.join("out"))
        .output()
        .expect("runs");
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--time-limit"));
    let o = rade()
        .args(["baseline", "discsp", "--boxes", "9", "--platforms", "2"])
        .output()
        .expect("runs");
    assert_eq!(o.status.code(), Some(2));
}
