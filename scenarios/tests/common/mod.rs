//! Helpers shared by the command-line tests: running `rade`, paths in the workspace,
//! temporary files, and the benchmark's own report checker.

#![allow(dead_code)] // each test crate uses part of this module

use std::path::{Path, PathBuf};
use std::process::Command;

/// The `rade` binary under test.
pub fn rade() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rade"))
}

/// `rade` with `args` then `file`, run to completion.
pub fn run(args: &[&str], file: &Path) -> std::process::Output {
    rade().args(args).arg(file).output().expect("runs")
}

/// Asserts the run succeeded, showing its stderr if not.
pub fn succeeded(out: std::process::Output) -> std::process::Output {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// A shipped carrier-benchmark instance.
pub fn carrier(name: &str) -> PathBuf {
    repo("platforms/data/carrier").join(name)
}

/// A path relative to the workspace root.
pub fn repo(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(rel)
}

/// A file in the temporary directory, named per process, removed when dropped (also when
/// the test fails).
pub struct TempFile(pub PathBuf);

impl TempFile {
    pub fn new(name: &str, contents: impl AsRef<[u8]>) -> TempFile {
        // Tests run in parallel threads of one process: a counter keeps their files apart.
        static NEXT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let path = std::env::temp_dir().join(format!("rade-{}-{n}-{name}", std::process::id()));
        std::fs::write(&path, contents).expect("write");
        TempFile(path)
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

/// Runs the benchmark's own checker, `../shared/benchmarks/carrier/check_report.py`, on a
/// report. CI has both the shared folder and python3, so a missing one fails the test
/// rather than skipping the check.
pub fn check_report(instance: &Path, report: &[u8]) {
    let checker = repo("../shared/benchmarks/carrier/check_report.py");
    assert!(checker.exists(), "{} is missing", checker.display());
    let rep = TempFile::new("report.json", report);
    let o = Command::new("python3")
        .arg(&checker)
        .arg(instance)
        .arg(&rep.0)
        .output()
        .expect("python3 runs the benchmark's checker");
    assert!(
        o.status.success(),
        "check_report.py: {}",
        String::from_utf8_lossy(&o.stdout)
    );
}

/// Runs the example program `name` that `cargo test` built beside the test binaries
/// (target/*/examples/), with a deadline of ten seconds: it must end by itself and succeed.
/// Returns what it printed.
pub fn run_example(name: &str) -> String {
    let exe = std::env::current_exe().expect("test binary");
    let dir = exe.parent().and_then(|d| d.parent()).expect("target dir");
    let program = dir
        .join("examples")
        .join(format!("{name}{}", std::env::consts::EXE_SUFFIX));
    assert!(program.exists(), "{} was not built", program.display());
    let mut child = Command::new(&program)
        .stdout(std::process::Stdio::piped())
        .spawn()
        .expect("runs");
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(10);
    let status = loop {
        if let Some(s) = child.try_wait().expect("waits") {
            break s;
        }
        if std::time::Instant::now() > deadline {
            let _ = child.kill();
            panic!("the example {name} did not end by itself");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    let out = child.wait_with_output().expect("output");
    assert!(status.success(), "{name} failed");
    String::from_utf8_lossy(&out.stdout).into_owned()
}
