//! `--distributed` as a user runs it: one `rade node` process per platform over a
//! nats-server the command starts itself. The same carrier instance gives the same
//! allocation and the same message counts as in one process, every process is named in
//! the report, and nothing is left running afterwards.

mod common;

use common::{carrier, rade, succeeded};

fn allocate(instance: &str, extra: &[&str]) -> serde_json::Value {
    let out = succeeded(
        rade()
            .args([
                "allocate",
                "--json",
                "--improve",
                "0",
                "--strategy",
                "lookahead",
                "--instance",
            ])
            .arg(carrier(instance))
            .args(extra)
            .output()
            .expect("runs"),
    );
    serde_json::from_slice(&out.stdout).expect("json")
}

/// A report's message counts with the DisCSP nodes' own messages taken out of `constraint`:
/// their number depends on the order in which messages arrive once the nodes run in
/// parallel (threads, processes); every other count does not. Both runs must have had
/// node messages, and as many as the algorithm can send for this check.
fn deterministic_messages(report: &serde_json::Value, what: &str) -> serde_json::Value {
    let mut m = report["messages"].clone();
    let nodes = m["discsp_nodes"].as_u64().unwrap_or(0);
    let constraint = m["constraint"].as_u64().unwrap_or(0);
    assert!(nodes > 0, "{what}: no DisCSP node messages in {m}");
    assert!(nodes < constraint, "{what}: {m}");
    let o = m.as_object_mut().expect("messages");
    o.remove("discsp_nodes");
    o.insert("constraint".into(), (constraint - nodes).into());
    m
}

fn alive(pid: u64) -> bool {
    std::path::Path::new(&format!("/proc/{pid}")).exists()
        && !std::fs::read_to_string(format!("/proc/{pid}/stat"))
            .unwrap_or_default()
            .contains(") Z ")
}

#[test]
fn one_process_per_platform_allocates_as_one_process_does() {
    for (instance, platforms) in [("C1-P2.json", 2), ("C2-P3.json", 3), ("C3-P4.json", 4)] {
        let one = allocate(instance, &[]);
        let spread = allocate(instance, &["--distributed"]);
        for key in ["allocated", "expected_execution_time", "elementary"] {
            assert_eq!(one[key], spread[key], "{instance}: {key}");
        }
        assert_eq!(
            deterministic_messages(&one, instance),
            deterministic_messages(&spread, instance),
            "{instance}: messages"
        );
        assert!(one.get("processes").is_none(), "{instance}: {one}");
        let processes = spread["processes"].as_array().expect("processes");
        // Each platform's DisCSP node ran in the platform's own process: the main
        // process (the operator's) sent no node message, the platforms' all of them.
        let nodes_of = |p: &serde_json::Value| p["sent"]["discsp_nodes"].as_u64().expect("sent");
        assert_eq!(nodes_of(&processes[0]), 0, "{instance}: {processes:?}");
        assert_eq!(
            processes.iter().map(nodes_of).sum::<u64>(),
            spread["messages"]["discsp_nodes"].as_u64().unwrap_or(0),
            "{instance}: {processes:?}"
        );
        assert_eq!(processes.len(), platforms + 1, "{instance}: {processes:?}");
        let mut pids: Vec<u64> = processes
            .iter()
            .map(|p| p["pid"].as_u64().expect("pid"))
            .collect();
        pids.sort();
        pids.dedup();
        assert_eq!(
            pids.len(),
            platforms + 1,
            "distinct processes: {processes:?}"
        );
        for (i, p) in processes.iter().skip(1).enumerate() {
            assert_eq!(p["platform"], format!("P{i}"), "{p}");
            assert!(!p["host"].as_str().unwrap_or("").is_empty());
            let pid = p["pid"].as_u64().expect("pid");
            assert!(
                !alive(pid),
                "{instance}: the node of {} is still running",
                p["platform"]
            );
        }
    }
}

#[test]
fn distributed_flags_are_checked() {
    let out = rade()
        .args(["allocate", "--distributed", "--central", "--instance"])
        .arg(carrier("C1-P2.json"))
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--distributed"), "{err}");
    let out = rade()
        .args(["allocate", "--lease", "0", "--distributed", "--instance"])
        .arg(carrier("C1-P2.json"))
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--lease"));
    // A node asked for a platform the instance does not have says so.
    let out = rade()
        .args([
            "node",
            "--platform",
            "P9",
            "--nats",
            "nats://127.0.0.1:1",
            "--instance",
        ])
        .arg(carrier("C1-P2.json"))
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("no platform P9") && err.contains("P0, P1"),
        "{err}"
    );
    // Refused at once, not after waiting 10 s for a main process.
    for (bad, says) in [
        (&["--owned-by", " "][..], "--owned-by names no station"),
        (&["--lease-ms", "0"][..], "must be above 0"),
        (&["--result-ms", "0"][..], "must be above 0"),
    ] {
        let started = std::time::Instant::now();
        let out = rade()
            .args(["node", "--platform", "P0", "--nats", "nats://127.0.0.1:1"])
            .args(bad)
            .arg("--instance")
            .arg(carrier("C1-P2.json"))
            .output()
            .expect("runs");
        assert_eq!(out.status.code(), Some(2), "{bad:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(says), "{bad:?}: {err}");
        assert!(
            started.elapsed() < std::time::Duration::from_secs(5),
            "{bad:?}"
        );
    }
}

fn execute(instance: &str, extra: &[&str]) -> (serde_json::Value, String) {
    let out = rade()
        .args(["execute", "--json", "--instance"])
        .arg(carrier(instance))
        .args(extra)
        .output()
        .expect("runs");
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    (
        serde_json::from_slice(&out.stdout).expect("json"),
        String::from_utf8_lossy(&out.stderr).to_string(),
    )
}

/// What a mission report says, less what differs by nature between two runs (the mission's
/// uuid, how long a repair took on the wall clock, the processes).
fn comparable(mut v: serde_json::Value) -> serde_json::Value {
    let id = v["mission_id"].as_str().unwrap_or("").to_string();
    let o = v.as_object_mut().expect("object");
    o.remove("mission_id");
    o.remove("processes");
    for r in v["repairs"].as_array_mut().into_iter().flatten() {
        let o = r.as_object_mut().expect("repair");
        o.remove("took_ms");
        if let Some(m) = o.get("mission").and_then(|m| m.as_str()) {
            let m = m.replace(&id, "M");
            o.insert("mission".into(), m.into());
        }
    }
    v
}

#[test]
fn a_mission_executes_the_same_in_one_process_and_distributed() {
    let (one, _) = execute("C2-P3.json", &[]);
    let (spread, _) = execute("C2-P3.json", &["--distributed"]);
    assert_eq!(one["mission"], "completed");
    assert_eq!(spread["processes"].as_array().map(Vec::len), Some(4));
    assert_eq!(comparable(one), comparable(spread));
}

/// kill: sends SIGKILL to the platform's process when its execution reaches the time;
/// pause: stops it (SIGSTOP) for a while: either way the others find it lost by its lease
/// and repair around it exactly as around a platform lost in one process.
#[test]
fn a_killed_or_paused_platform_process_is_repaired_around_as_a_lost_one() {
    let (lost, _) = execute("C2-P3.json", &["--fault", "lose:P2@100"]);
    assert_eq!(lost["mission"], "completed");
    assert_eq!(lost["repairs"].as_array().map(Vec::len), Some(1));
    let (killed, _) = execute("C2-P3.json", &["--fault", "kill:P2@100", "--distributed"]);
    assert_eq!(comparable(lost.clone()), comparable(killed));
    // (That a process which comes back is fenced is `rade-nats`'s test
    // `a_process_found_lost_that_beats_again_is_fenced_and_stops_its_agents`.)
    let (paused, _) = execute(
        "C2-P3.json",
        &["--fault", "pause:P2@100:2.5", "--distributed"],
    );
    assert_eq!(comparable(lost.clone()), comparable(paused));
    // A pause shorter than the lease: the platform went silent at 100 all the same, so it
    // must be found lost (its beats stay off for a lease and a half), not hang the mission.
    let started = std::time::Instant::now();
    let (short, _) = execute(
        "C2-P3.json",
        &["--fault", "pause:P2@100:0.3", "--distributed"],
    );
    assert_eq!(comparable(lost), comparable(short));
    assert!(started.elapsed() < std::time::Duration::from_secs(30));
    // In one process there is no process to signal.
    let out = rade()
        .args(["execute", "--fault", "kill:P2@100", "--instance"])
        .arg(carrier("C2-P3.json"))
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("need --distributed"));
}

fn mission(bin: &str, extra: &[&str]) -> serde_json::Value {
    let out = std::process::Command::new(bin)
        .arg("--json")
        .args(extra)
        .output()
        .expect("runs");
    assert_eq!(
        out.status.code(),
        Some(0),
        "{bin}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("json")
}

/// Sections 6.2 and 6.4 as their binaries run them, in one process and one process per
/// platform: the same report, the subtrees offered between platforms in charge (Figure
/// 6.22's refusal and next candidate) included.
#[test]
fn the_mission_binaries_report_the_same_distributed() {
    for bin in [
        env!("CARGO_BIN_EXE_victim-search"),
        env!("CARGO_BIN_EXE_comm-relay"),
        env!("CARGO_BIN_EXE_supply-delivery"),
    ] {
        let one = mission(bin, &[]);
        let spread = mission(bin, &["--distributed"]);
        assert!(
            spread["processes"].as_array().is_some_and(|p| p.len() > 2),
            "{bin}"
        );
        assert_eq!(comparable(one), comparable(spread.clone()), "{bin}");
        if bin.ends_with("supply-delivery") {
            // OP2's lender, in the main process, told P3's interface, in P3's process,
            // whom to admit: P3 takes part in OP1's mission.
            assert_eq!(spread["borrowed"]["answer"], "inform", "{spread}");
            let on_p3 = spread["elementary"]
                .as_array()
                .expect("elementary")
                .iter()
                .any(|e| e["platform"] == "P3");
            assert!(on_p3, "{spread}");
        }
    }
}

/// The pid of the `rade node` process of `platform` that `parent` started, if one runs (other
/// tests run nodes of the same names at the same time).
fn node_pid(platform: &str, parent: u32) -> Option<u32> {
    child_pid(&format!("node\0--platform\0{platform}\0"), parent)
}

/// The pid of a process `parent` started whose command line contains `want`.
fn child_pid(want: &str, parent: u32) -> Option<u32> {
    std::fs::read_dir("/proc").ok()?.flatten().find_map(|e| {
        let pid: u32 = e.file_name().to_str()?.parse().ok()?;
        let cmd = std::fs::read(e.path().join("cmdline")).ok()?;
        let stat = std::fs::read_to_string(e.path().join("stat")).ok()?;
        // `pid (comm) state ppid ...`: the fields after the command's closing parenthesis.
        let ppid: u32 = stat
            .rsplit_once(')')?
            .1
            .split_whitespace()
            .nth(1)?
            .parse()
            .ok()?;
        (ppid == parent && String::from_utf8_lossy(&cmd).contains(want)).then_some(pid)
    })
}

/// A fresh folder for test `what` holding C100-P4 as `rade carrier generate` writes it:
/// (the folder, the instance file).
fn generated_c100_p4(what: &str) -> (std::path::PathBuf, std::path::PathBuf) {
    let dir = std::env::temp_dir().join(format!("rade-{what}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let inst = dir.join("C100-P4.json");
    let generated = succeeded(
        rade()
            .args(["carrier", "generate", "100", "4"])
            .output()
            .expect("runs"),
    );
    std::fs::write(&inst, &generated.stdout).expect("write");
    (dir, inst)
}

/// A platform process killed (SIGKILL, by hand) while the team allocates: its
/// conversations end in failures within the lease, the allocators stop counting on it and
/// AllocateTST goes on with the other candidates; the allocation names none of its tasks.
#[test]
fn a_platform_process_killed_during_allocation_is_allocated_around() {
    let (dir, inst) = generated_c100_p4("kill");
    let child = rade()
        .args([
            "allocate",
            "--json",
            "--improve",
            "0",
            "--strategy",
            "lookahead",
            "--distributed",
            "--instance",
        ])
        .arg(&inst)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("starts");
    // Once P3's node runs, every node has registered (they start in order): the
    // allocation is under way.
    let until = std::time::Instant::now() + std::time::Duration::from_secs(60);
    let parent = child.id();
    while node_pid("P3", parent).is_none() && std::time::Instant::now() < until {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    std::thread::sleep(std::time::Duration::from_millis(700));
    let victim = node_pid("P1", parent).expect("P1's node runs");
    let killed = std::process::Command::new("kill")
        .args(["-KILL", &victim.to_string()])
        .status()
        .expect("kill");
    assert!(killed.success());
    let out = child.wait_with_output().expect("ends");
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(r["allocated"], true, "{r}");
    let platforms: std::collections::BTreeSet<&str> = r["elementary"]
        .as_array()
        .expect("elementary")
        .iter()
        .filter_map(|e| e["platform"].as_str())
        .collect();
    assert!(!platforms.contains("P1"), "{platforms:?}");
    assert!(platforms.len() >= 2, "{platforms:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("P1 lost: no heartbeat within its lease"),
        "{err}"
    );
}

/// `--threads N`: the platforms' agents on N arbiters of one process, each platform's
/// together; started one after the other, they give the same allocation, counts and
/// mission report as on one thread.
#[test]
fn the_platforms_on_several_threads_give_the_same_runs() {
    for instance in ["C2-P3.json", "C3-P4.json"] {
        let one = allocate(instance, &[]);
        let three = allocate(instance, &["--threads", "3"]);
        for key in ["allocated", "expected_execution_time", "elementary"] {
            assert_eq!(one[key], three[key], "{instance}: {key}");
        }
        assert_eq!(
            deterministic_messages(&one, instance),
            deterministic_messages(&three, instance),
            "{instance}: messages"
        );
    }
    let (one, _) = execute("C2-P3.json", &["--fault", "lose:P2@100"]);
    let (two, _) = execute("C2-P3.json", &["--fault", "lose:P2@100", "--threads", "2"]);
    assert_eq!(comparable(one), comparable(two));
    let bin = env!("CARGO_BIN_EXE_victim-search");
    assert_eq!(
        comparable(mission(bin, &[])),
        comparable(mission(bin, &["--threads", "2"]))
    );
    for bad in [
        &["--threads", "0"][..],
        &["--threads", "2", "--distributed"][..],
    ] {
        let out = rade()
            .args(["allocate", "--instance"])
            .arg(carrier("C1-P2.json"))
            .args(bad)
            .output()
            .expect("runs");
        assert_eq!(out.status.code(), Some(2), "{bad:?}");
    }
}

/// A distributed run stopped by a signal sent to it alone (not to its process group, as
/// a terminal's Ctrl-C is) takes its nodes and its NATS server with it, and their folders.
#[test]
fn a_signal_to_the_main_process_alone_leaves_nothing_running() {
    let (dir, inst) = generated_c100_p4("signal");
    let child = rade()
        .args([
            "allocate",
            "--json",
            "--improve",
            "0",
            "--distributed",
            "--instance",
        ])
        .arg(&inst)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("starts");
    let parent = child.id();
    let until = std::time::Instant::now() + std::time::Duration::from_secs(60);
    while node_pid("P3", parent).is_none() && std::time::Instant::now() < until {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let nodes: Vec<u32> = ["P0", "P1", "P2", "P3"]
        .iter()
        .filter_map(|p| node_pid(p, parent))
        .collect();
    let server = child_pid("nats-server", parent).expect("its nats-server runs");
    assert_eq!(nodes.len(), 4, "every node runs");
    let sent = std::process::Command::new("kill")
        .args(["-TERM", &parent.to_string()])
        .status()
        .expect("kill");
    assert!(sent.success());
    let out = child.wait_with_output().expect("ends");
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(
        out.status.code(),
        Some(143),
        "exits with 128 + SIGTERM: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let until = std::time::Instant::now() + std::time::Duration::from_secs(5);
    while nodes.iter().chain([&server]).any(|p| alive(u64::from(*p)))
        && std::time::Instant::now() < until
    {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    for p in nodes.iter().chain([&server]) {
        assert!(!alive(u64::from(*p)), "process {p} outlived the run");
    }
}
