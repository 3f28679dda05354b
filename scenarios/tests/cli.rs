//! The `rade` command as a user runs it: exit statuses, stdout and stderr formats.

use std::path::PathBuf;

mod common;

use common::{carrier, check_report, rade, repo, run, succeeded, TempFile};

fn data(name: &str) -> PathBuf {
    repo("tests/data/acl").join(name)
}

fn tst_data(name: &str) -> PathBuf {
    repo("tst/data").join(name)
}

#[test]
fn acl_parse_prints_one_json_object_per_message() {
    let out = succeeded(run(&["acl", "parse"], &data("spec_example.acl")));
    let stdout = String::from_utf8(out.stdout).expect("utf-8");
    let lines: Vec<serde_json::Value> = stdout
        .lines()
        .map(|l| serde_json::from_str(l).expect("json"))
        .collect();
    assert_eq!(lines.len(), 2);
    assert_eq!(lines[0]["performative"], "request");
    assert_eq!(lines[0]["conversation-id"], "C123_alice_1735732800000_0");
    assert_eq!(
        lines[1]["content"], "((done (search x)))\"x)",
        "byte-length string read by bytes"
    );
}

#[test]
fn acl_fmt_output_reads_back_to_the_same_messages() {
    let out = succeeded(run(&["acl", "fmt"], &data("spec_example.acl")));
    let printed = String::from_utf8(out.stdout).expect("utf-8");
    let again = rade_acl::codec::parse_messages(&printed).expect("canonical form parses");
    let orig = rade_acl::codec::parse_messages(
        &std::fs::read_to_string(data("spec_example.acl")).expect("read"),
    )
    .expect("parses");
    assert_eq!(again, orig);
    assert!(printed.starts_with("(request\n  :sender"), "{printed}");
}

#[test]
fn malformed_input_exits_2_with_file_and_offset() {
    let f = data("unterminated.acl");
    let out = run(&["acl", "parse"], &f);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).expect("utf-8");
    assert_eq!(
        err.trim(),
        format!(
            "{}:114: expected `\"` closing the string opened at offset 99, found end of input",
            f.display()
        )
    );
    let out = rade()
        .args(["acl", "parse", "/nonexistent.acl"])
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn trace_check_reports_each_conversation_and_fails_on_a_violation() {
    let out = run(&["trace", "check"], &data("bad_request_trace.acl"));
    assert_eq!(out.status.code(), Some(1));
    let stdout = String::from_utf8(out.stdout).expect("utf-8");
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 2, "{stdout}");
    assert!(
        lines[0].starts_with("c1 (fipa-request, 3 messages): violation at message 3:"),
        "{}",
        lines[0]
    );
    assert!(
        lines[0].contains("expected failure, inform, not-understood"),
        "{}",
        lines[0]
    );
    assert_eq!(lines[1], "c2 (fipa-query, 2 messages): ok");
}

#[test]
fn trace_check_reads_json_lines_too() {
    let json = run(&["acl", "parse"], &data("bad_request_trace.acl"));
    let path = TempFile::new("trace.jsonl", &json.stdout);
    let out = run(&["trace", "check"], &path.0);
    assert_eq!(out.status.code(), Some(1));
    let stdout = String::from_utf8(out.stdout).expect("utf-8");
    assert!(
        stdout
            .lines()
            .next()
            .expect("a line")
            .contains("violation at message 3"),
        "{stdout}"
    );
    assert_eq!(
        stdout.lines().nth(1),
        Some("c2 (fipa-query, 2 messages): ok")
    );
}

#[test]
fn tst_parse_prints_json_and_locates_errors() {
    let out = succeeded(run(&["tst", "parse"], &tst_data("figure_3_1.tst")));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["name"], "tau0");
    let bad = TempFile::new("bad.tst", "t = sequence\n  a = go(;\n");
    let out = run(&["tst", "parse"], &bad.0);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).expect("utf-8");
    assert_eq!(
        err.trim(),
        format!(
            "{}:2:10: expected an argument (a variable, number or string), found `;`",
            bad.0.display()
        )
    );
}

#[test]
fn tst_constraints_prints_the_network_one_constraint_a_line() {
    let out = succeeded(run(
        &["tst", "constraints"],
        &tst_data("figure_3_1_plain.tst"),
    ));
    let text = String::from_utf8(out.stdout).expect("utf-8");
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 12, "{text}");
    assert_eq!(lines[0], "TS0 <= TS1    # tau0: sequence");
    assert_eq!(lines[5], "TS1 <= TS2    # tau1: concurrent");
    assert_eq!(
        lines[11],
        "# temporal part consistent; earliest end of tau0: 0"
    );
}

#[test]
fn allocate_prints_a_report_the_independent_checker_accepts() {
    let out = succeeded(run(
        &["allocate", "--json", "--instance"],
        &carrier("C2-P3.json"),
    ));
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(r["allocated"], true);
    assert_eq!(r["elementary"].as_array().map(Vec::len), Some(18));
    check_report(&carrier("C2-P3.json"), &out.stdout);
}

#[test]
fn allocate_with_an_impossible_bound_exits_1_and_tightest_is_proven() {
    let out = run(
        &["allocate", "--json", "--bound", "145", "--instance"],
        &carrier("C1-P2.json"),
    );
    assert_eq!(out.status.code(), Some(1));
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(r["allocated"], false);
    assert_eq!(r["complete_search"], true);
    let out = succeeded(run(
        &[
            "allocate",
            "--json",
            "--tightest",
            "--backtracking",
            "chronological",
            "--instance",
        ],
        &carrier("C1-P2.json"),
    ));
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(r["expected_execution_time"], 146);
    assert_eq!(r["tightest_proven"], true);
    let gantt = run(&["allocate", "--instance"], &carrier("C1-P2.json"));
    let text = String::from_utf8(gantt.stdout).expect("utf-8");
    assert!(
        text.starts_with("C1-P2: expected execution time "),
        "{text}"
    );
    // By agents, the message counts come first, then how the search was distributed, then
    // one row per platform.
    assert!(
        text.lines()
            .nth(1)
            .is_some_and(|l| l.trim_start().starts_with("by agents: ")),
        "{text}"
    );
    assert!(
        text.lines()
            .nth(2)
            .is_some_and(|l| l.trim_start().starts_with("in charge: ")),
        "{text}"
    );
    assert!(
        text.lines()
            .nth(3)
            .is_some_and(|l| l.trim_start().starts_with("P0 |")),
        "{text}"
    );
}

#[test]
fn allocate_rejects_bad_input_clearly() {
    let bad = TempFile::new("bad-instance.json", "{\"format\": \"carrier-benchmark/1\"}");
    let out = run(&["allocate", "--instance"], &bad.0);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("not JSON of the carrier-benchmark/1 format")
    );
    let out = run(
        &["allocate", "--strategy", "vibes", "--instance"],
        &carrier("C1-P1.json"),
    );
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn carrier_generate_reproduces_the_shipped_instances() {
    let out = succeeded(
        rade()
            .args(["carrier", "generate", "3", "2"])
            .output()
            .expect("runs"),
    );
    let generated: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    let shipped: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(carrier("C3-P2.json")).expect("read"))
            .expect("json");
    assert_eq!(generated, shipped);
    let big = rade()
        .args(["carrier", "generate", "100", "4"])
        .output()
        .expect("runs");
    let v: serde_json::Value = serde_json::from_slice(&big.stdout).expect("json");
    assert_eq!(v["patterns"].as_array().map(Vec::len), Some(100));
}

#[test]
fn allocate_says_when_its_time_limit_left_the_question_open() {
    // Just below the best known C4-P4 allocation: hard to decide in 0.3 s.
    let out = run(
        &[
            "allocate",
            "--json",
            "--bound",
            "285",
            "--time-limit",
            "0.3",
            "--instance",
        ],
        &carrier("C4-P4.json"),
    );
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    match out.status.code() {
        Some(3) => assert_eq!(
            (r["allocated"].clone(), r["complete_search"].clone()),
            (serde_json::json!(false), serde_json::json!(false))
        ),
        Some(1) => assert_eq!(
            r["complete_search"], true,
            "a refusal is only given after a complete search"
        ),
        Some(0) => assert_eq!(r["allocated"], true),
        other => panic!("unexpected exit {other:?}"),
    }
    let t = run(
        &[
            "allocate",
            "--json",
            "--tightest",
            "--time-limit",
            // Ten times what the portfolio needs alone in a debug build (0.3 s left four
            // runs side by side unallocated beside a build, issue 24); proving C4-P4 takes
            // a release build more than 20 s.
            "3",
            "--instance",
        ],
        &carrier("C4-P4.json"),
    );
    assert!(t.status.success(), "the best allocation so far is reported");
    let r: serde_json::Value = serde_json::from_slice(&t.stdout).expect("json");
    assert_eq!(r["tightest_proven"], false, "3 s cannot prove C4-P4");
}

#[test]
fn allocate_takes_scenario_files() {
    let file = repo("platforms/data/scenarios/figure_3_1.json");
    let out = succeeded(run(&["allocate", "--json"], &file));
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(r["scenario"], "figure-3.1");
    let mk = r["expected_execution_time"].as_i64().expect("a makespan");
    assert_eq!(r["nodes"].as_array().map(Vec::len), Some(5));
    let below = run(
        &["allocate", "--json", "--bound", &(mk - 1).to_string()],
        &file,
    );
    assert_eq!(
        below.status.code(),
        Some(1),
        "one below the unbounded makespan of this tiny mission is infeasible"
    );
    let gantt = run(&["allocate"], &file);
    assert!(
        String::from_utf8_lossy(&gantt.stdout).starts_with("figure-3.1: expected execution time ")
    );
    let neither = rade().arg("allocate").output().expect("runs");
    assert_eq!(neither.status.code(), Some(2));
}

#[test]
fn a_nonsense_time_limit_is_an_error_not_a_panic() {
    for bad in ["nan", "-1", "inf"] {
        let out = run(
            &["allocate", "--time-limit", bad, "--instance"],
            &carrier("C1-P1.json"),
        );
        assert_eq!(
            out.status.code(),
            Some(2),
            "{bad}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

#[test]
fn a_scenario_that_cannot_be_searched_is_an_error_not_a_refusal() {
    let file = repo("platforms/data/scenarios/figure_3_1.json");
    let text = std::fs::read_to_string(&file).expect("fixture").replace(
        "tau4(TS4, TE4) = flyto(TS4, TE4, Speed4, Dest4)",
        "tau4(TS4, TE4) = while (query-if :content \\\"((more))\\\") tau5 = flyto(TS5, TE5, Speed5, Dest4)",
    );
    let path = TempFile::new("loop.json", text);
    let out = run(&["allocate"], &path.0);
    assert_eq!(
        out.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("expanded at run time: execute"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn allocate_by_agents_reports_section_7_1_message_counts_and_central_does_not() {
    // Without the time-bounded improvement, both take exactly the same steps.
    let out = succeeded(run(
        &["allocate", "--json", "--improve", "0", "--instance"],
        &carrier("C2-P3.json"),
    ));
    let agents: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    let m = &agents["messages"];
    for kind in ["auction", "delegation", "constraint"] {
        assert!(m[kind].as_u64().is_some_and(|n| n > 0), "{kind}: {m}");
    }
    assert_eq!(agents["agents"]["discsp_checks"], 1);
    let out = succeeded(run(
        &[
            "allocate",
            "--json",
            "--central",
            "--improve",
            "0",
            "--instance",
        ],
        &carrier("C2-P3.json"),
    ));
    let central: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert!(central["messages"].is_null());
    // The same search: the same allocation and work.
    assert_eq!(central["elementary"], agents["elementary"]);
    assert_eq!(central["search"]["auctions"], agents["search"]["auctions"]);
}

#[test]
fn allocate_explain_prints_the_steps_of_the_thesis_example() {
    let out = succeeded(run(
        &[
            "allocate",
            "--explain",
            "--strategy",
            "marginal-cost",
            "--backtracking",
            "search-up-down",
            "--order",
            "bids",
        ],
        &repo("platforms/data/scenarios/section_5_4_9.json"),
    ));
    let text = String::from_utf8(out.stdout).expect("utf-8");
    assert!(
        text.contains("test tau4 with [tau3] disconnected: does not fit\n"),
        "{text}"
    );
    assert!(
        text.contains("no candidate fits tau4: back to tau2\n"),
        "{text}"
    );
    assert!(
        text.ends_with("allocated: expected execution time 106\n"),
        "{text}"
    );
}

#[test]
fn bench_messaging_runs_every_measure_on_a_small_load() {
    let out = succeeded(
        rade()
            .args([
                "bench",
                "messaging",
                "--messages",
                "2000",
                "--round-trips",
                "50",
                "--agents",
                "10",
                "--in-flight",
                "1000",
                "--rounds",
                "1",
            ])
            .output()
            .expect("runs"),
    );
    let text = String::from_utf8_lossy(&out.stdout);
    for row in [
        "| throughput, 2000 msgs, median of 1",
        "| throughput, 2000 msgs built per send",
        "| Contract Net round, 1 initiator and 10 responders, 10 sequential",
        "| FIPA Request round trip, 50 sequential",
        "| 10 agents, 1000 msgs in flight | all delivered (1000)",
    ] {
        assert!(text.contains(row), "{row} missing from:\n{text}");
    }
}

/// Section 4.2, step 1: the platforms give the actions' parameters values. A scan whose
/// interval a `where` clause stretches to 1500 is flown at the lowest whole speed that
/// fits (6, within P1's `min_speed` 2 and `max_speed` 8), the others at full speed; by
/// agents (the resource agents choose when they book) and alone alike, and the allocated
/// TST carries the values and platforms and reads back.
#[test]
fn allocate_gives_speeds_within_the_platforms_ranges_and_writes_them_into_the_tst() {
    let file = repo("tests/data/scenarios/victim_slack.json");
    let mut seen = Vec::new();
    for mode in [
        &["allocate", "--json"][..],
        &["allocate", "--json", "--central"][..],
    ] {
        let out = succeeded(run(mode, &file));
        let r: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
        let speed = |node: &str| {
            r["nodes"]
                .as_array()
                .and_then(|ns| ns.iter().find(|n| n["node"] == node))
                .map(|n| n["parameters"].clone())
        };
        assert_eq!(
            speed("tau3"),
            Some(serde_json::json!({ "Speed3": "6" })),
            "{r}"
        );
        assert_eq!(
            speed("tau4"),
            Some(serde_json::json!({ "Speed4": "10" })),
            "{r}"
        );
        assert_eq!(
            speed("tau1"),
            Some(serde_json::Value::Null),
            "composite: none"
        );
        let tst = r["allocated_tst"].as_str().expect("the allocated TST");
        assert!(tst.contains("scan(TS3, TE3, 6, Section2)"), "{tst}");
        assert!(tst.contains("tau3.P = P1"), "{tst}");
        let back = rade_tst::parse(tst).expect("the allocated TST reads back");
        assert_eq!(
            back.find("tau3")
                .and_then(|n| n.platform.clone())
                .as_deref(),
            Some("P1")
        );
        seen.push((r["nodes"].clone(), r["allocated_tst"].clone()));
    }
    assert_eq!(seen[0], seen[1], "by agents and alone alike");
}

#[test]
fn a_closed_pipe_ends_the_output_quietly() {
    use std::io::Read;
    // About 600 KB: more than a pipe holds, so the writer meets the closed end.
    let mut child = rade()
        .args(["carrier", "generate", "1000", "4"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("runs");
    let mut first = [0u8; 16];
    child
        .stdout
        .take()
        .expect("stdout")
        .read_exact(&mut first)
        .expect("the output begins");
    // The read end is dropped here: `rade ... | head -c 16`.
    let out = child.wait_with_output().expect("ends");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(out.status.code(), Some(0), "{err}");
}

#[test]
fn a_search_alone_refuses_a_scenario_with_private_bookings_and_agents_allocate_around_them() {
    let file = repo("platforms/data/scenarios/private_bookings.json");
    for flag in ["--central", "--explain"] {
        let out = rade()
            .args(["allocate", flag])
            .arg(&file)
            .output()
            .expect("runs");
        assert_eq!(out.status.code(), Some(2), "{flag}");
        let err = String::from_utf8(out.stderr).expect("utf-8");
        assert!(
            err.contains("platform P0 keeps private bookings") && err.contains(flag),
            "{flag}: {err}"
        );
    }
    // By agents, P0's DisCSP node refuses the plan that breaks its booking.
    let out = succeeded(
        rade()
            .args(["allocate", "--json"])
            .arg(&file)
            .output()
            .expect("runs"),
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["expected_execution_time"], 18, "{v}");
}

#[test]
fn tightest_says_in_text_whether_it_was_proven() {
    let out = succeeded(
        rade()
            .args(["allocate", "--central", "--tightest", "--instance"])
            .arg(carrier("C1-P4.json"))
            .output()
            .expect("runs"),
    );
    let text = String::from_utf8(out.stdout).expect("utf-8");
    assert!(
        text.lines().next().is_some_and(|l| l
            .ends_with("expected execution time 122 (9 elementary actions), proven the tightest")),
        "{text}"
    );
}
