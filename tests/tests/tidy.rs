//! Tidy checks of the workspace itself: every Rust file opens with a `//!` doc; the crate
//! graph keeps its layers (dependencies point down, `acl`, `constraints`, `tst`,
//! `allocate` and `ontology` know nothing of actix, not even through another crate); the
//! top-level modules of every crate import each other without a cycle; the agents of
//! `rade-agents` import none of each other (they share only messages); and no file of the
//! agent layer grows past a room a person can hold.

use std::collections::{BTreeMap, BTreeSet};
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
    for c in [
        "acl",
        "allocate",
        "ontology",
        "agents",
        "platforms",
        "scenarios",
        "tests",
        "fuzz",
    ] {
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
    for sans_io in ["constraints", "tst", "allocate", "ontology"] {
        let d = deps(sans_io);
        for forbidden in ["actix", "tokio", "rade-runtime", "rade-df", "rade-agents"] {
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
    assert!(
        !deps("allocate").contains("rade-ontology"),
        "the search is below the ontology: the ontology carries its types, not the reverse"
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
        "allocate",
        "ontology",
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

/// Every package in `Cargo.lock` with the packages it depends on (normal, build and dev
/// dependencies alike: the lock file does not tell them apart, which makes the check below
/// stricter, not weaker).
fn locked_graph() -> BTreeMap<String, Vec<String>> {
    let lock = std::fs::read_to_string(root().join("Cargo.lock")).expect("Cargo.lock");
    let mut graph = BTreeMap::new();
    for package in lock.split("[[package]]").skip(1) {
        let Some(name) = package
            .lines()
            .find_map(|l| l.strip_prefix("name = "))
            .map(|n| n.trim_matches('"').to_string())
        else {
            continue;
        };
        let mut deps = Vec::new();
        if let Some(i) = package.find("dependencies = [") {
            let list = &package[i + 16..];
            let list = &list[..list.find(']').unwrap_or(list.len())];
            for d in list.split(',') {
                // `"name"` or `"name version"` when two versions are locked.
                let d = d.trim().trim_matches('"');
                if let Some(n) = d.split_whitespace().next() {
                    deps.push(n.to_string());
                }
            }
        }
        graph.insert(name, deps);
    }
    graph
}

/// Every package `from` reaches in `graph`, itself included.
fn reach(graph: &BTreeMap<String, Vec<String>>, from: &str) -> BTreeSet<String> {
    let mut seen = BTreeSet::new();
    let mut stack = vec![from.to_string()];
    while let Some(p) = stack.pop() {
        if seen.insert(p.clone()) {
            stack.extend(graph.get(&p).into_iter().flatten().cloned());
        }
    }
    seen
}

#[test]
fn the_sans_io_crates_reach_no_actix_even_through_others() {
    let graph = locked_graph();
    assert!(
        graph.contains_key("rade-allocate"),
        "rade-allocate is in Cargo.lock"
    );
    for krate in [
        "rade-acl",
        "rade-constraints",
        "rade-tst",
        "rade-allocate",
        "rade-ontology",
    ] {
        let reached = reach(&graph, krate);
        for forbidden in ["actix", "actix-rt", "tokio", "rade-runtime", "rade-agents"] {
            assert!(
                !reached.contains(forbidden),
                "{krate} reaches {forbidden} (cargo tree -p {krate} -i {forbidden} says how)"
            );
        }
    }
    // The check sees what it should: the agents do reach actix.
    assert!(reach(&graph, "rade-agents").contains("actix"));
}

/// A crate's top-level modules (the `mod` items of its `src/lib.rs`) and, for each, the
/// other top-level modules its code names (`crate::m`, `crate::{m, ...}`, or `super::m`
/// from as deep as reaches the crate root). Comments are left out: a doc link is not a
/// dependency.
fn module_graph(krate: &str) -> BTreeMap<String, BTreeSet<String>> {
    let src = root().join(krate).join("src");
    let lib = std::fs::read_to_string(src.join("lib.rs")).expect("lib.rs");
    let modules: Vec<String> = lib
        .lines()
        .filter_map(|l| {
            let l = l.trim();
            let l = l.strip_prefix("pub ").unwrap_or(l);
            let l = l.strip_prefix("pub(crate) ").unwrap_or(l);
            l.strip_prefix("mod ")
                .and_then(|m| m.strip_suffix(';'))
                .map(str::to_string)
        })
        .collect();
    // What the root re-exports (`pub use m::{A, B};`): `crate::A` names module `m`.
    let lib_code: String = lib
        .lines()
        .map(|l| l.split("//").next().unwrap_or(""))
        .collect::<Vec<_>>()
        .join(" ");
    let mut reexported: BTreeMap<String, String> = BTreeMap::new();
    for stmt in lib_code.split(';') {
        let Some(path) = stmt.trim().strip_prefix("pub use ") else {
            continue;
        };
        let Some((m, items)) = path.split_once("::") else {
            continue;
        };
        if !modules.iter().any(|k| k == m.trim()) {
            continue;
        }
        let items = items.trim().trim_start_matches('{').trim_end_matches('}');
        for item in items.split(',') {
            let name = item.rsplit("::").next().unwrap_or("").trim();
            if !name.is_empty() && name != "self" && name != "*" {
                reexported.insert(name.to_string(), m.trim().to_string());
            }
        }
    }
    let mut graph = BTreeMap::new();
    for m in &modules {
        let mut files = Vec::new();
        let file = src.join(format!("{m}.rs"));
        if file.is_file() {
            files.push(file);
        }
        rust_files(&src.join(m), &mut files);
        let mut uses = BTreeSet::new();
        for f in &files {
            let depth = f
                .strip_prefix(&src)
                .map(|r| r.components().count())
                .unwrap_or(1);
            let text = std::fs::read_to_string(f).unwrap_or_default();
            let code: String = text
                .lines()
                .map(|l| l.split("//").next().unwrap_or(""))
                .collect::<Vec<_>>()
                .join("\n");
            for other in &modules {
                if other == m {
                    continue;
                }
                let mut prefixes = vec!["crate::".to_string()];
                // From src/m.rs (depth 1) `super::` is the crate; from src/m/x.rs
                // (depth 2) `super::super::`, and so on.
                prefixes.push("super::".repeat(depth));
                let named = prefixes.iter().any(|p| {
                    named_after(&code, &format!("{p}{other}"))
                        || braced_after(&code, p).iter().any(|n| n == other)
                });
                if named {
                    uses.insert(other.clone());
                }
            }
            for (name, home) in &reexported {
                if home != m
                    && (named_after(&code, &format!("crate::{name}"))
                        || braced_after(&code, "crate::").iter().any(|n| n == name))
                {
                    uses.insert(home.clone());
                }
            }
        }
        graph.insert(m.clone(), uses);
    }
    graph
}

/// Does `code` name `path` as a whole path segment (not `path_more`)?
fn named_after(code: &str, path: &str) -> bool {
    code.match_indices(path).any(|(i, _)| {
        let before = code[..i].chars().next_back();
        let after = code[i + path.len()..].chars().next();
        !before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':')
            && !after.is_some_and(|c| c.is_alphanumeric() || c == '_')
    })
}

/// The first segments of every `{p}{a, b::c, ...}` group in `code`.
fn braced_after(code: &str, p: &str) -> Vec<String> {
    let open = format!("{p}{{");
    let mut out = Vec::new();
    for (i, _) in code.match_indices(&open) {
        let rest = &code[i + open.len()..];
        let group = &rest[..rest.find('}').unwrap_or(rest.len())];
        for item in group.split(',') {
            let first = item.trim().split("::").next().unwrap_or("").trim();
            if !first.is_empty() {
                out.push(first.to_string());
            }
        }
    }
    out
}

/// A cycle in `graph`, as the modules along it, if there is one.
fn find_cycle(graph: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        n: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        path: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(i) = path.iter().position(|p| p == n) {
            let mut cycle = path[i..].to_vec();
            cycle.push(n.to_string());
            return Some(cycle);
        }
        if done.contains(n) {
            return None;
        }
        path.push(n.to_string());
        for next in graph.get(n).into_iter().flatten() {
            if let Some(c) = visit(next, graph, path, done) {
                return Some(c);
            }
        }
        path.pop();
        done.insert(n.to_string());
        None
    }
    let mut done = BTreeSet::new();
    for n in graph.keys() {
        if let Some(c) = visit(n, graph, &mut Vec::new(), &mut done) {
            return Some(c);
        }
    }
    None
}

#[test]
fn the_cycle_finder_finds_a_cycle_and_only_a_cycle() {
    let g = |edges: &[(&str, &str)]| {
        let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
        for (a, b) in edges {
            g.entry(a.to_string()).or_default().insert(b.to_string());
            g.entry(b.to_string()).or_default();
        }
        g
    };
    assert_eq!(find_cycle(&g(&[("a", "b"), ("b", "c"), ("a", "c")])), None);
    let c = find_cycle(&g(&[("a", "b"), ("b", "c"), ("c", "a"), ("a", "d")])).expect("a cycle");
    assert_eq!(c.first(), c.last());
    assert_eq!(c.len(), 4, "{c:?}");
    assert!(named_after("use crate::chains::Chains;", "crate::chains"));
    assert!(!named_after("use crate::chainsaw;", "crate::chains"));
    assert_eq!(braced_after("use crate::{a::X, b};", "crate::"), ["a", "b"]);
}

/// The workspace's library crates (folders with a `src/lib.rs` and a `Cargo.toml`).
fn library_crates() -> Vec<String> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(root()).expect("root").flatten() {
        if e.path().join("Cargo.toml").is_file() && e.path().join("src/lib.rs").is_file() {
            out.push(e.file_name().to_string_lossy().into_owned());
        }
    }
    out.sort();
    out
}

/// Top-level modules that are one concern split over several files, checked as one: the
/// agent platform's core, where an agent's context holds its platform, the platform spawns
/// and ends agents (the AMS, which FIPA makes part of every agent platform, among them),
/// and a handle awaits an agent's end (ARCHITECTURE.md, `runtime/`).
const ONE_ROOM: &[(&str, &[&str])] = &[("runtime", &["agent", "ams", "handle", "platform"])];

/// `graph` with the modules of each of `krate`'s [`ONE_ROOM`]s as one node.
fn merged(
    graph: BTreeMap<String, BTreeSet<String>>,
    krate: &str,
) -> BTreeMap<String, BTreeSet<String>> {
    let Some((_, room)) = ONE_ROOM.iter().find(|(k, _)| *k == krate) else {
        return graph;
    };
    let name = room.join("+");
    let node = |m: &String| {
        if room.contains(&m.as_str()) {
            name.clone()
        } else {
            m.clone()
        }
    };
    let mut out: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (m, uses) in &graph {
        let from = node(m);
        let entry = out.entry(from.clone()).or_default();
        entry.extend(uses.iter().map(node).filter(|u| *u != from));
    }
    out
}

#[test]
fn no_crate_has_a_cycle_among_its_top_level_modules() {
    let crates = library_crates();
    for c in ["agents", "allocate", "ontology", "runtime", "acl"] {
        assert!(crates.iter().any(|k| k == c), "{c} has a lib.rs");
    }
    for krate in crates {
        let graph = merged(module_graph(&krate), &krate);
        assert!(
            find_cycle(&graph).is_none(),
            "{krate}: its top-level modules import each other in a cycle: {:?} (graph {graph:?})",
            find_cycle(&graph).unwrap_or_default()
        );
    }
}

#[test]
fn the_agents_share_only_messages() {
    // Each agent module uses the ontology, the search, the runtime and the DF client;
    // `team` (the composition root) alone knows every agent.
    let agents = [
        "conditions",
        "delegation",
        "discsp",
        "execution",
        "interface",
        "lending",
        "resource",
    ];
    let graph = module_graph("agents");
    for a in agents {
        let uses = graph
            .get(a)
            .unwrap_or_else(|| panic!("agents has no module {a}"));
        let others: Vec<_> = uses.iter().filter(|u| *u != "team").collect();
        assert!(others.is_empty(), "agent {a} imports the agents {others:?}");
        assert!(
            !uses.contains("team"),
            "agent {a} imports the composition root"
        );
    }
    let modules: BTreeSet<&str> = graph.keys().map(String::as_str).collect();
    let expected: BTreeSet<&str> = agents.iter().copied().chain(["team"]).collect();
    assert_eq!(
        modules, expected,
        "a new module of rade-agents: an agent (list it above) or not an agent (it belongs in another crate)"
    );
    // The check sees imports: the composition root does import the agents.
    assert!(graph["team"].contains("delegation") && graph["team"].contains("discsp"));
}

#[test]
fn every_file_of_the_agent_layer_is_a_room_a_person_can_hold() {
    let mut files = Vec::new();
    for krate in ["agents", "allocate", "ontology"] {
        rust_files(&root().join(krate).join("src"), &mut files);
    }
    assert!(files.len() > 30);
    let long: Vec<_> = files
        .iter()
        .map(|f| {
            (
                f,
                std::fs::read_to_string(f)
                    .unwrap_or_default()
                    .lines()
                    .count(),
            )
        })
        .filter(|(_, n)| *n > 850)
        .collect();
    assert!(long.is_empty(), "split by concern: {long:?}");
}
