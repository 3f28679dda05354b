//! The README's "Writing an agent" program is what `scenarios/examples/readme_agent.rs`
//! holds, word for word, and it runs to completion: it asks its agent, prints the answer and
//! ends after every takedown ran.

mod common;

use common::run_example;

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
    assert_eq!(run_example("readme_agent"), "inform: ((done scan))\n");
}
