//! Property tests of the execution semantics: random TSTs split over two platforms, each
//! platform's [`Mission`] driven as the execution agents drive them (a start on the other
//! platform becomes that platform's start of the sub-TST it holds), every action taking at
//! most its booked time.

use std::collections::HashMap;

use proptest::prelude::*;
use rade_tst::{Arg, Node, Task};

use super::mission::{Command, LeafRun, Mission};
use rade_allocate::Entry;

/// A tree shape: a leaf (platform, duration, how much faster it runs) or a composite
/// (sequence?, platform, children).
#[derive(Debug, Clone)]
enum Shape {
    Leaf(bool, i64, i64),
    Composite(bool, bool, Vec<Shape>),
}

fn shape() -> impl Strategy<Value = Shape> {
    let leaf = (any::<bool>(), 1i64..10, 0i64..3).prop_map(|(b, d, f)| Shape::Leaf(b, d, f));
    leaf.prop_recursive(3, 24, 3, |inner| {
        (
            any::<bool>(),
            any::<bool>(),
            prop::collection::vec(inner, 1..4),
        )
            .prop_map(|(s, b, c)| Shape::Composite(s, b, c))
    })
}

struct Built {
    tst: Node,
    entries: Vec<Entry>,
    /// Per leaf: how long it really takes.
    actual: HashMap<String, i64>,
    /// Per composite node: whether a sequence, and its children.
    sequence: HashMap<String, bool>,
    order: HashMap<String, Vec<String>>,
}

/// Builds the TST and a plan: every leaf booked from 0 to its end in a serial plan in
/// depth-first order.
fn build(s: &Shape) -> Built {
    fn go(s: &Shape, b: &mut Built, clock: &mut i64, n: &mut usize, root: bool) -> Node {
        let name = format!("n{n}");
        *n += 1;
        let platform = |on_b: bool| if on_b && !root { "B" } else { "A" };
        match s {
            Shape::Leaf(on_b, d, faster) => {
                // Booked from 0 (so that only the semantics orders them) to its end in a
                // serial plan (so that booking order follows depth-first order).
                *clock += d;
                b.entries.push(Entry {
                    node: name.clone(),
                    platform: platform(*on_b).into(),
                    start: 0,
                    end: *clock,
                    parameters: Vec::new(),
                });
                b.actual.insert(name.clone(), (d - faster).max(1));
                Node::new(
                    name,
                    Task::Action {
                        name: "act".into(),
                        args: vec![Arg::Num(0)],
                    },
                )
            }
            Shape::Composite(seq, on_b, children) => {
                let start = *clock;
                let idx = b.entries.len();
                b.entries.push(Entry {
                    node: name.clone(),
                    platform: platform(*on_b).into(),
                    start,
                    end: start,
                    parameters: Vec::new(),
                });
                let kids: Vec<Node> = children.iter().map(|c| go(c, b, clock, n, false)).collect();
                b.entries[idx].end = *clock;
                b.sequence.insert(name.clone(), *seq);
                b.order
                    .insert(name.clone(), kids.iter().map(|k| k.name.clone()).collect());
                Node::new(
                    name,
                    if *seq {
                        Task::Sequence(kids)
                    } else {
                        Task::Concurrent(kids)
                    },
                )
            }
        }
    }
    let mut b = Built {
        tst: Node::new("x", Task::Sequence(Vec::new())),
        entries: Vec::new(),
        actual: HashMap::new(),
        sequence: HashMap::new(),
        order: HashMap::new(),
    };
    let (mut clock, mut n) = (0, 0);
    b.tst = go(s, &mut b, &mut clock, &mut n, true);
    b
}

/// The sub-TSTs platform `p` holds: the root if it is `p`'s, and every node of `p`'s
/// whose parent is on the other platform.
fn held<'a>(
    n: &'a Node,
    p: &str,
    parent_on: Option<&str>,
    by: &HashMap<&str, &str>,
    out: &mut Vec<&'a Node>,
) {
    let on = by[n.name.as_str()];
    if on == p && parent_on != Some(p) {
        out.push(n);
    }
    for c in n.children() {
        held(c, p, Some(on), by, out);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn executions_keep_the_node_semantics(s in shape()) {
        let b = build(&s);
        let by: HashMap<&str, &str> =
            b.entries.iter().map(|e| (e.node.as_str(), e.platform.as_str())).collect();
        let mut machines: HashMap<&str, Mission> = HashMap::new();
        for p in ["A", "B"] {
            let mut m = Mission::new(p);
            let mut roots = Vec::new();
            held(&b.tst, p, None, &by, &mut roots);
            for r in roots {
                m.hold(r, &b.entries).expect("holds");
            }
            machines.insert(p, m);
        }
        // (platform, command); a remote start is the other platform's start.
        let first = machines.get_mut("A").expect("A").start(&b.tst.name, 0).expect("starts");
        let mut queue: Vec<(&str, Command)> = first.into_iter().map(|c| ("A", c)).collect();
        let mut waiting: HashMap<String, &str> = HashMap::new();
        let mut root = None;
        let mut runs: Vec<(String, String, i64, i64)> = Vec::new();
        while let Some((p, c)) = queue.pop() {
            let more = match c {
                Command::RunLeaf { node, start, window } => {
                    let d = b.actual[&node];
                    prop_assert!(d <= window, "{node}: {d} > {window}");
                    runs.push((p.to_string(), node.clone(), start, start + d));
                    let m = machines.get_mut(p).expect("machine");
                    m.leaf_ran(&node, LeafRun::Done { end: start + d, parameters: Vec::new() })
                        .expect("awaited")
                        .into_iter()
                        .map(|c| (p, c))
                        .collect::<Vec<_>>()
                }
                Command::StartRemote { node, platform, at } => {
                    prop_assert_ne!(platform.as_str(), p);
                    let q: &str = if platform == "A" { "A" } else { "B" };
                    waiting.insert(node.clone(), p);
                    let m = machines.get_mut(q).expect("machine");
                    m.start(&node, at).expect("held there").into_iter().map(|c| (q, c)).collect()
                }
                Command::Report { node, outcome, executed } => {
                    match waiting.remove(&node) {
                        Some(asker) => {
                            let m = machines.get_mut(asker).expect("machine");
                            m.remote_done(&node, outcome, executed)
                                .expect("awaited")
                                .into_iter()
                                .map(|c| (asker, c))
                                .collect()
                        }
                        None => {
                            prop_assert_eq!(&node, &b.tst.name);
                            root = Some((outcome, executed));
                            Vec::new()
                        }
                    }
                }
            };
            queue.extend(more);
        }
        let (outcome, executed) = root.expect("the root reported");
        let (s0, e0) = outcome.expect("every action fits its booking");
        prop_assert_eq!(s0, 0);
        // Every leaf ran once and is in the root's records.
        let leaves = b.actual.len();
        prop_assert_eq!(runs.len(), leaves);
        prop_assert_eq!(executed.len(), leaves);
        let at: HashMap<&str, (i64, i64)> =
            runs.iter().map(|(_, n, s, e)| (n.as_str(), (*s, *e))).collect();
        // Not before their booked start; one task at a time per platform, in booking order.
        for e in &b.entries {
            if let Some(&(s, _)) = at.get(e.node.as_str()) {
                prop_assert!(s >= e.start);
            }
        }
        for p in ["A", "B"] {
            let mine: Vec<_> = runs.iter().filter(|r| r.0 == p).collect();
            for w in mine.windows(2) {
                prop_assert!(w[1].2 >= w[0].3, "{:?} overlaps {:?}", w[0], w[1]);
            }
        }
        // Span of a node: its leaves' first start and last end.
        fn span(n: &str, b: &Built, at: &HashMap<&str, (i64, i64)>) -> (i64, i64) {
            match b.order.get(n) {
                None => at[n],
                Some(kids) => kids.iter().map(|k| span(k, b, at)).fold((i64::MAX, i64::MIN), |(s, e), (a, z)| (s.min(a), e.max(z))),
            }
        }
        // A sequence's children one after the other.
        for (n, kids) in &b.order {
            if b.sequence[n] {
                for w in kids.windows(2) {
                    prop_assert!(span(&w[1], &b, &at).0 >= span(&w[0], &b, &at).1);
                }
            }
        }
        prop_assert_eq!(e0, span(&b.tst.name, &b, &at).1);
    }
}
