//! Every `rade` command given hostile or careless input (issue 10's repros): nesting deep
//! enough to overflow a stack, arithmetic that overflows 64 bits, numbers so large or small
//! that schedules would leave the exact range. Each command exits 2 with a message that
//! names the file (and the offset, line and column, or field), or gives a correct answer;
//! none panics (101), aborts (134) or reports a schedule the benchmark's checker rejects.
//! Fixtures are in `tests/data/hostile/`; the deep texts are generated here.

use std::path::{Path, PathBuf};
use std::process::Output;

mod common;

use common::{check_report, rade, repo, TempFile};

fn hostile(name: &str) -> PathBuf {
    repo("tests/data/hostile").join(name)
}

/// Runs `rade ARGS FILE` and asserts it exits 2 with a first line of stderr that starts
/// with the file's path and contains `says`.
fn refused(args: &[&str], file: &Path, says: &str) -> Output {
    let out = rade().args(args).arg(file).output().expect("runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        out.status.code(),
        Some(2),
        "rade {args:?} {}: {err}",
        file.display()
    );
    let first = err.lines().next().unwrap_or("");
    assert!(
        first.starts_with(&file.display().to_string()) && first.contains(says),
        "rade {args:?}: {err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    out
}

/// Runs `rade ARGS` (the arguments as they are, files included) and asserts it exits 2,
/// saying `says` on stderr, without a panic and without printing a result.
fn usage_refused<S: AsRef<std::ffi::OsStr>>(args: &[S], says: &str) {
    let out = rade().args(args).output().expect("runs");
    let err = String::from_utf8_lossy(&out.stderr);
    let shown: Vec<_> = args.iter().map(|a| a.as_ref().to_string_lossy()).collect();
    assert_eq!(out.status.code(), Some(2), "rade {shown:?}: {err}");
    assert!(err.contains(says), "rade {shown:?}: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(out.stdout.is_empty(), "rade {shown:?} printed a result");
}

#[test]
fn deep_acl_is_refused_at_its_offset_by_every_acl_command() {
    let head = "(inform :sender (agent-identifier :name a) :X-deep ";
    let text = format!("{head}{}{})", "(".repeat(50_000), ")".repeat(50_000));
    let f = TempFile::new("deep.acl", text);
    let at = format!(
        ":{}: expected at most 128 levels of nesting",
        head.len() + 128
    );
    for cmd in [&["acl", "parse"][..], &["acl", "fmt"], &["trace", "check"]] {
        refused(cmd, &f.0, &at);
    }
}

#[test]
fn deep_and_overflowing_tsts_are_refused_with_line_and_column() {
    let mut nodes = String::new();
    for i in 0..20_000 {
        nodes.push_str(&format!("n{i} = sequence "));
    }
    nodes.push_str("leaf = scan(A)");
    let clause = |e: String| format!("t0(TS0, TE0) = scan(TS0, TE0) where TE0 <= {e}");
    let cases = [
        (nodes, "levels of nested nodes"),
        (
            clause(format!("{}1{}", "(".repeat(50_000), ")".repeat(50_000))),
            "levels of expression nesting",
        ),
        (
            clause(vec!["1"; 200_000].join(" + ")),
            "levels of expression nesting",
        ),
    ];
    for (i, (text, says)) in cases.into_iter().enumerate() {
        let f = TempFile::new(&format!("deep{i}.tst"), text);
        refused(&["tst", "parse"], &f.0, ":1:");
        refused(&["tst", "constraints"], &f.0, says);
    }
    // The where-clause of the issue: (0 - MAX - MAX) / (0 - 1) used to panic in `%`.
    refused(
        &["tst", "constraints"],
        &hostile("overflow.tst"),
        "overflows 64-bit arithmetic",
    );
}

#[test]
fn instances_beyond_the_limits_are_refused_by_every_allocate_mode() {
    let cases = [
        ("C1-P2-start-1e300.json", "could reach"),
        ("C1-P2-carrier-1e300.json", "could reach"),
        (
            "C1-P2-attach-max.json",
            "constants.attach_time is 9223372036854775807",
        ),
        ("C1-P2-speed-1e-300.json", "could reach"),
        ("C1-P2-x1e10.json", "beyond rade's limit of 1099511627776"),
        // Found by the load_instance fuzzer: a platform that cannot take any leaf, with a
        // speed so low that the durations it would be asked for overflowed.
        ("C1-P2-incapable-slow.json", "could reach"),
    ];
    for (file, says) in cases {
        for mode in [
            &["allocate", "--json", "--instance"][..],
            &["allocate", "--central", "--json", "--instance"],
            &[
                "allocate",
                "--central",
                "--tightest",
                "--time-limit",
                "5",
                "--instance",
            ],
            &["allocate", "--bound", "100", "--instance"],
        ] {
            refused(mode, &hostile(file), says);
        }
    }
    // A bound outside the limits, on a good instance.
    let good = repo("platforms/data/carrier/C1-P2.json");
    let out = rade()
        .args(["allocate", "--bound", "9223372036854775807", "--instance"])
        .arg(&good)
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--bound 9223372036854775807"));
}

#[test]
fn scenarios_beyond_the_limits_are_refused() {
    for (file, says) in [
        ("victim-bound-max.json", "bound is 9223372036854775807"),
        ("victim-overflow.json", "overflows 64-bit arithmetic"),
        // A place 1e300 away: a flight there bounds the schedules beyond 2^40.
        (
            "victim-place-1e300.json",
            "beyond rade's limit of 1099511627776 (2^40)",
        ),
        ("victim-size-1e20.json", "place Section1: size"),
        ("victim-speed-1e-300.json", "outside rade's limit"),
    ] {
        refused(&["allocate", "--json"], &hostile(file), says);
        refused(&["allocate", "--central", "--json"], &hostile(file), says);
    }
}

/// Runs `rade allocate --central --json ARGS --instance FILE`, returning the report.
fn report(args: &[&str], file: &Path) -> (serde_json::Value, Vec<u8>) {
    let out = rade()
        .args(["allocate", "--central", "--json"])
        .args(args)
        .arg("--instance")
        .arg(file)
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(matches!(out.status.code(), Some(0 | 1)), "{err}");
    (
        serde_json::from_slice(&out.stdout).expect("json"),
        out.stdout,
    )
}

#[test]
fn a_large_instance_within_the_limits_is_met_at_its_own_makespan_and_refuted_below() {
    // C1-P2 with every coordinate times 1e9: makespans near 1.2e11, inside the limits, where
    // the chain bound's sentinel used to be close enough to cut feasible branches.
    let file = hostile("C1-P2-x1e9.json");
    let (free, text) = report(&[], &file);
    let m = free["expected_execution_time"]
        .as_i64()
        .expect("a makespan");
    assert!(m > 100_000_000_000, "{m}");
    check_report(&file, &text);
    let (at, text) = report(&["--bound", &m.to_string()], &file);
    assert_eq!(at["allocated"], true, "{at}");
    assert_eq!(at["expected_execution_time"].as_i64(), Some(m), "{at}");
    check_report(&file, &text);
    // Here the default allocation is the tightest: one below is refuted by a complete
    // search, and `--tightest` proves it (through the chain bound, which used to cut).
    let (below, _) = report(&["--bound", &(m - 1).to_string()], &file);
    assert_eq!(below["allocated"], false, "{below}");
    assert_eq!(below["complete_search"], true, "{below}");
    let (proof, text) = report(&["--tightest", "--time-limit", "30"], &file);
    assert_eq!(proof["tightest_proven"], true, "{proof}");
    assert_eq!(
        proof["expected_execution_time"].as_i64(),
        Some(m),
        "{proof}"
    );
    check_report(&file, &text);
}

/// Issue 24's odd ids: a platform id that cannot name the platform's agents (`@`), the
/// operator station's name, or an id used twice. Before, the agents "proved" there was no
/// allocation (exit 1) for `P@1`, printed actix panics for `OP` and a duplicate, and
/// `--central` scheduled one platform twice at once; now each is refused at load, naming
/// the platform, by every mode.
#[test]
fn platform_ids_that_cannot_name_agents_are_refused_by_every_mode() {
    for (file, says) in [
        (
            "victim-duplicate-id.json",
            "platform \"P1\": the id is used twice",
        ),
        ("victim-id-at.json", "platform \"P@1\": the id holds '@'"),
        ("victim-id-OP.json", "operator station"),
    ] {
        refused(&["allocate", "--json"], &hostile(file), says);
        refused(&["allocate", "--central", "--json"], &hostile(file), says);
        refused(&["execute", "--json"], &hostile(file), says);
    }
    let file = hostile("C1-P2-id-at.json");
    for mode in [
        &["allocate", "--json", "--instance"][..],
        &["allocate", "--central", "--json", "--instance"],
        &["execute", "--json", "--instance"],
    ] {
        refused(mode, &file, "platform P@1: the id holds '@'");
    }
}

/// A fault naming no platform or action of the mission used to be ignored, and the
/// mission "completed" as if it had been tried.
#[test]
fn faults_that_name_nothing_of_the_mission_are_refused() {
    let victim = repo("platforms/data/scenarios/victim_search_6_2.json");
    let carrier = repo("platforms/data/carrier/C1-P2.json");
    let (carrier, victim) = (carrier.to_string_lossy(), victim.to_string_lossy());
    usage_refused(
        &["execute", "--fault", "lose:P9@10", "--instance", &carrier],
        "--fault lose:P9@10: the mission has no platform P9 (its platforms: P0, P1)",
    );
    usage_refused(
        &[
            "execute",
            "--fault",
            "slow:teleport:2",
            "--instance",
            &carrier,
        ],
        "--fault slow:teleport:2: the mission's TST has no action teleport",
    );
    usage_refused(
        &["execute", "--fault", "slow:teleport:2", &victim],
        "its actions: flyto, scan",
    );
    // A fault that names the mission's own platform and action is run, as before.
    let out = rade()
        .args([
            "execute",
            "--json",
            "--fault",
            "slow:scan:2",
            "--fault",
            "lose:P2@100",
            &victim,
        ])
        .output()
        .expect("runs");
    assert!(matches!(out.status.code(), Some(0 | 4)), "{out:?}");
}

/// `rade carrier generate` with sizes no machine holds used to panic (capacity overflow)
/// or abort; now the bound is said.
#[test]
fn the_generator_refuses_sizes_beyond_its_bounds() {
    for (args, says) in [
        (
            ["18446744073709551615", "1"],
            "x (the carrier patterns) must be from 1 to 100000",
        ),
        (
            ["10000000000", "1"],
            "x (the carrier patterns) must be from 1 to 100000",
        ),
        (
            ["0", "2"],
            "x (the carrier patterns) must be from 1 to 100000",
        ),
        (
            ["2", "18446744073709551615"],
            "y (the platforms) must be from 1 to 10000",
        ),
    ] {
        usage_refused(&[&["carrier", "generate"][..], &args].concat(), says);
    }
    let out = rade()
        .args(["carrier", "generate", "3", "2"])
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&out.stdout).contains("carrier-benchmark/1"));
}

/// The baselines took a negative bound (exit 0, an answer to a question nobody can ask),
/// and `baseline csp` on an instance with no carrier patterns panicked inside pumpkin.
#[test]
fn the_baselines_refuse_negative_bounds_and_empty_instances() {
    let good = repo("platforms/data/carrier/C1-P2.json");
    let good = good.to_string_lossy();
    usage_refused(
        &["baseline", "csp", "--bound=-1", "--instance", &good],
        "--bound -1: a bound must be from 0",
    );
    usage_refused(
        &[
            "baseline",
            "discsp",
            "--boxes",
            "1",
            "--platforms",
            "1",
            "--bound=-1",
        ],
        "--bound \"-1\"",
    );
    let empty = hostile("C0-P2-no-patterns.json");
    for mode in [
        &["baseline", "csp", "--instance"][..],
        &["allocate", "--central", "--instance"],
        &["allocate", "--instance"],
    ] {
        refused(mode, &empty, "no carrier patterns");
    }
}

/// `rade bench messaging` waited forever for the last of 0 messages.
#[test]
fn the_messaging_bench_refuses_counts_of_zero() {
    for flag in [
        "--messages",
        "--round-trips",
        "--in-flight",
        "--agents",
        "--rounds",
    ] {
        usage_refused(
            &["bench", "messaging", flag, "0"],
            &format!("{flag} must be at least 1"),
        );
    }
}

/// A trace file that cannot be written used to be found out after the whole mission ran,
/// which then exited 2 without its report; now the command refuses at once.
#[test]
fn an_unwritable_trace_is_refused_before_the_mission_runs() {
    let out = rade()
        .args([
            "execute",
            "--json",
            "--trace",
            "/nonexistent-dir/t.acl",
            "--instance",
        ])
        .arg(repo("platforms/data/carrier/C1-P2.json"))
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.starts_with("--trace /nonexistent-dir/t.acl: "), "{err}");
    assert!(out.stdout.is_empty(), "nothing ran");
}

/// `rade study` printed its lines with `eprintln!`, which panics (exit 101) when stderr is a
/// pipe whose reader has gone (`rade study 2>&1 | head -1`); now it says what it can and
/// exits with its own status (here 2: the results folder holds an unreadable study.json).
#[test]
fn the_study_survives_a_closed_stderr() {
    let dir = std::env::temp_dir().join(format!("rade-study-closed-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a folder");
    std::fs::write(dir.join("study.json"), "{").expect("written");
    let mut child = rade()
        .args(["study", "--quick", "--out"])
        .arg(&dir)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("runs");
    drop(child.stderr.take());
    let status = child.wait().expect("ends");
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(status.code(), Some(2), "{status:?}");
}

/// A platform slowed by a fault flies faster within its range: the legacy system used to
/// try every whole speed (seconds at a `max_speed` of 1e7), and meanwhile the platform was
/// reported "stopped answering", which was false. Now the speed is bisected, and the
/// flight is what is true: even at its fastest the slowed flight does not fit its booked
/// interval (since issue 27 the mission's monitor lets that delay stand: no bound).
#[test]
fn a_wide_speed_range_is_searched_without_losing_the_platform() {
    let out = rade()
        .args(["execute", "--json", "--fault", "slow:flyto:2"])
        .arg(hostile("victim-max-speed-1e7.json"))
        .output()
        .expect("runs");
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{text}");
    assert!(!text.contains("stopped answering"), "{text}");
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    let late = &report["deviations"][0];
    assert_eq!(late["node"], "tau4", "{report}");
    assert_eq!(late["absorbed"], true, "{report}");
}

/// A run that passes its memory limit, or its time limit and grace in a phase that does
/// not look at the search's deadline (a team of 3,000 platforms still starting: before
/// issue 24 it ran 200 s, grew to 18 GB and ended with a DF timeout), is stopped with exit
/// 3 and says which limit it hit.
#[test]
fn a_run_past_its_memory_or_time_limit_is_stopped_and_says_so() {
    let out = rade()
        .args(["carrier", "generate", "10", "3000"])
        .output()
        .expect("runs");
    assert!(out.status.success());
    let big = TempFile::new("C10-P3000.json", &out.stdout);
    let stopped = |args: &[&str], says: &str| {
        let out = rade().args(args).arg(&big.0).output().expect("runs");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(3), "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    };
    stopped(
        &["allocate", "--memory-limit", "1", "--instance"],
        "stopped at the memory limit",
    );
    stopped(
        &["allocate", "--time-limit", "0", "--instance"],
        "stopped at the time limit",
    );
}

/// A 1x1 building 10,000 km away used to coarsen the relay planner's grid into a false "no
/// chain"; the mission now plans and allocates as without it.
#[test]
fn a_far_building_does_not_make_the_relay_chain_impossible() {
    let out = rade()
        .args(["allocate", "--central", "--json"])
        .arg(hostile("relay-far-building.json"))
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).expect("a report");
    assert_eq!(r["allocated"], true, "{r}");
}
