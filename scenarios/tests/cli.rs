//! The `rade` command as a user runs it: exit statuses, stdout and stderr formats.

use std::path::PathBuf;
use std::process::Command;

fn rade() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rade"))
}

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../tests/data/acl")
        .join(name)
}

#[test]
fn acl_parse_prints_one_json_object_per_message() {
    let out = rade()
        .args(["acl", "parse"])
        .arg(data("spec_example.acl"))
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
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
    let out = rade()
        .args(["acl", "fmt"])
        .arg(data("spec_example.acl"))
        .output()
        .expect("runs");
    assert!(out.status.success());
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
    let out = rade()
        .args(["acl", "parse"])
        .arg(&f)
        .output()
        .expect("runs");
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
    let out = rade()
        .args(["trace", "check"])
        .arg(data("bad_request_trace.acl"))
        .output()
        .expect("runs");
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
    let json = rade()
        .args(["acl", "parse"])
        .arg(data("bad_request_trace.acl"))
        .output()
        .expect("runs");
    let path = std::env::temp_dir().join(format!("rade-trace-{}.jsonl", std::process::id()));
    std::fs::write(&path, &json.stdout).expect("write");
    let out = rade()
        .args(["trace", "check"])
        .arg(&path)
        .output()
        .expect("runs");
    let _ = std::fs::remove_file(&path);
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

fn tst_data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../tst/data")
        .join(name)
}

#[test]
fn tst_parse_prints_json_and_locates_errors() {
    let out = rade()
        .args(["tst", "parse"])
        .arg(tst_data("figure_3_1.tst"))
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["name"], "tau0");
    let bad = std::env::temp_dir().join(format!("rade-bad-{}.tst", std::process::id()));
    std::fs::write(&bad, "t = sequence\n  a = go(;\n").expect("write");
    let out = rade()
        .args(["tst", "parse"])
        .arg(&bad)
        .output()
        .expect("runs");
    let _ = std::fs::remove_file(&bad);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).expect("utf-8");
    assert_eq!(
        err.trim(),
        format!(
            "{}:2:10: expected an argument (a variable, number or string), found `;`",
            bad.display()
        )
    );
}

#[test]
fn tst_constraints_prints_the_network_one_constraint_a_line() {
    let out = rade()
        .args(["tst", "constraints"])
        .arg(tst_data("figure_3_1_plain.tst"))
        .output()
        .expect("runs");
    assert!(out.status.success());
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
