//! The README's "Writing an agent" program is what `scenarios/examples/readme_agent.rs`
//! holds, word for word, and it runs to completion: it asks its agent, prints the answer and
//! ends after every takedown ran.

#[test]
fn the_readme_agent_program_is_the_example_file() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let readme = std::fs::read_to_string(root.join("README.md")).expect("README");
    let example =
        std::fs::read_to_string(root.join("scenarios/examples/readme_agent.rs")).expect("example");
    let start = readme.find("```rust\n").expect("a rust block") + "```rust\n".len();
    let block = &readme[start..start + readme[start..].find("```\n").expect("closed")];
    let code: String = example
        .lines()
        .skip_while(|l| l.starts_with("//!") || l.is_empty())
        .map(|l| format!("{l}\n"))
        .collect();
    assert_eq!(block, code);
}

#[test]
fn the_readme_agent_program_runs_to_completion() {
    // `cargo test` builds the examples beside the test binaries (target/*/examples/).
    let exe = std::env::current_exe().expect("test binary");
    let dir = exe.parent().and_then(|d| d.parent()).expect("target dir");
    let program = dir
        .join("examples")
        .join(format!("readme_agent{}", std::env::consts::EXE_SUFFIX));
    assert!(program.exists(), "{} was not built", program.display());
    let mut child = std::process::Command::new(&program)
        .stdout(std::process::Stdio::piped())
        .spawn()
        .expect("runs");
    // Every wait has a deadline: the program must end by itself well within ten seconds.
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(10);
    let status = loop {
        if let Some(s) = child.try_wait().expect("waits") {
            break s;
        }
        if std::time::Instant::now() > deadline {
            let _ = child.kill();
            panic!("the README's program did not end by itself");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    let out = child.wait_with_output().expect("output");
    assert!(status.success());
    assert_eq!(
        String::from_utf8_lossy(&out.stdout),
        "inform: ((done scan))\n"
    );
}
