//! Tidy checks of the workspace itself: every Rust file opens with a `//!` doc, and the
//! crate graph keeps its layers (dependencies point down, `acl` knows nothing of actix).

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    for e in rd.flatten() {
        let p = e.path();
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if name == "target" || name.starts_with('.') {
            continue;
        }
        if p.is_dir() {
            rust_files(&p, out);
        } else if name.ends_with(".rs") {
            out.push(p);
        }
    }
}

#[test]
fn every_rust_file_opens_with_a_module_doc() {
    // Every crate: each folder at the root with a Cargo.toml (the workspace members and
    // fuzz/), so that a new crate is checked without anyone remembering to list it.
    let mut files = Vec::new();
    let mut crates = Vec::new();
    for e in std::fs::read_dir(root()).expect("root").flatten() {
        if e.path().join("Cargo.toml").is_file() {
            crates.push(e.file_name().to_string_lossy().into_owned());
            rust_files(&e.path(), &mut files);
        }
    }
    for c in ["acl", "agents", "platforms", "scenarios", "tests", "fuzz"] {
        assert!(crates.iter().any(|k| k == c), "crate {c} not found");
    }
    assert!(files.len() > 20);
    let missing: Vec<_> = files
        .iter()
        .filter(|f| {
            !std::fs::read_to_string(f)
                .unwrap_or_default()
                .trim_start()
                .starts_with("//!")
        })
        .collect();
    assert!(missing.is_empty(), "files without a //! doc: {missing:?}");
}

fn deps(krate: &str) -> String {
    let toml = std::fs::read_to_string(root().join(krate).join("Cargo.toml")).expect("Cargo.toml");
    let start = toml
        .find("[dependencies]")
        .map(|i| i + 14)
        .unwrap_or(toml.len());
    let rest = &toml[start..];
    rest[..rest.find("\n[").unwrap_or(rest.len())].to_string()
}

#[test]
fn layers_point_down() {
    let acl = deps("acl");
    for forbidden in ["actix", "tokio", "rade-runtime", "rade-df"] {
        assert!(
            !acl.contains(forbidden),
            "acl must not depend on {forbidden}"
        );
    }
    for sans_io in ["constraints", "tst"] {
        let d = deps(sans_io);
        for forbidden in ["actix", "tokio", "rade-runtime", "rade-df"] {
            assert!(
                !d.contains(forbidden),
                "{sans_io} must not depend on {forbidden}"
            );
        }
    }
    assert!(
        !deps("constraints").contains("rade-acl"),
        "constraints knows nothing of ACL"
    );
    let runtime = deps("runtime");
    assert!(!runtime.contains("rade-df"), "runtime must not know the DF");
    assert!(
        !deps("agents").contains("rade-platforms"),
        "agents must not depend on platforms"
    );
    for forbidden in ["actix", "rade-runtime", "rade-agents"] {
        assert!(
            !deps("platforms").contains(forbidden),
            "platforms knows nothing of {forbidden} (it implements rade_tst::PlatformModel)"
        );
    }
    for lib in [
        "acl",
        "constraints",
        "tst",
        "runtime",
        "df",
        "agents",
        "platforms",
    ] {
        assert!(
            !deps(lib).contains("anyhow"),
            "{lib}: anyhow only in scenarios and tests"
        );
    }
}
