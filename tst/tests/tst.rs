//! Task Specification Trees as users write them: the thesis's Figure 3.1, located errors,
//! conditions, platforms, and the print/parse round trip.

use proptest::prelude::*;

use rade_constraints::expr::{Expr, Op, Relation};
use rade_constraints::Cmp;
use rade_tst::{derive, parse, print, Arg, Node, Task};

fn fixture(name: &str) -> String {
    std::fs::read_to_string(format!("{}/data/{name}", env!("CARGO_MANIFEST_DIR"))).expect("fixture")
}

fn strings(rels: &[&Relation]) -> Vec<String> {
    rels.iter().map(|r| r.to_string()).collect()
}

const CONS_TAU0: [&str; 5] = [
    "TS0 <= TS1",
    "TS1 <= TE1",
    "TE1 <= TS4",
    "TS4 <= TE4",
    "TE4 <= TE0",
];
const CONS_TAU1: [&str; 6] = [
    "TS1 <= TS2",
    "TS2 <= TE2",
    "TE2 <= TE1",
    "TS1 <= TS3",
    "TS3 <= TE3",
    "TE3 <= TE1",
];

#[test]
fn figure_3_1_structure_gives_cons_tau0_and_cons_tau1() {
    let t = parse(&fixture("figure_3_1_plain.tst")).expect("parses");
    assert_eq!(t.name, "tau0");
    assert_eq!(t.kind(), "sequence");
    assert_eq!(
        t.walk().iter().map(|n| n.kind()).collect::<Vec<_>>(),
        ["sequence", "concurrent", "scan", "scan", "flyto"]
    );
    let net = derive(&t);
    assert_eq!(strings(&net.of_node("tau0")), CONS_TAU0);
    assert_eq!(strings(&net.of_node("tau1")), CONS_TAU1);
    assert_eq!(
        net.variables,
        ["TS0", "TS1", "TE1", "TS4", "TE4", "TE0", "TS2", "TE2", "TS3", "TE3"]
    );
}

#[test]
fn figure_3_1_where_clauses_land_on_the_nodes_whose_scope_they_use() {
    let t = parse(&fixture("figure_3_1.tst")).expect("parses");
    let written = |n: &Node| {
        n.constraints
            .iter()
            .map(|r| r.to_string())
            .collect::<Vec<_>>()
    };
    assert_eq!(
        written(&t),
        CONS_TAU0,
        "cons_tau0 follows tau4 but belongs to tau0"
    );
    assert_eq!(
        written(t.find("tau1").expect("tau1")),
        CONS_TAU1,
        "cons_tau1 follows tau3 but belongs to tau1"
    );
    assert!(t.find("tau3").expect("tau3").constraints.is_empty());
    let Task::Action { name, args } = &t.find("tau2").expect("tau2").task else {
        panic!("an action")
    };
    assert_eq!(name, "scan");
    assert_eq!(args[3], Arg::Name("AreaA".into()));
    // Printing needs braces here: cons_tau1 would otherwise fit tau3's own scope? No: it
    // names TS1, so it cannot; but the round trip must hold either way.
    assert_eq!(parse(&print(&t)).expect("reparses"), t);
    // The whole network is temporally consistent, with every time 0 at the earliest.
    let (stn, points) = derive(&t).to_stn(&|_| None).expect("temporal");
    assert!(points.values().all(|p| stn.earliest(*p) == 0));
}

#[test]
fn a_parent_clause_that_fits_its_last_child_is_printed_in_braces() {
    // `Y <= X + 5` fits both a and b; braces make it a's.
    let src = "a(S, E) = with X, Y concurrent { b(X, Y) = go(1) } where Y <= X + 5";
    let t = parse(src).expect("parses");
    assert_eq!(t.constraints.len(), 1);
    let printed = print(&t);
    assert!(printed.contains('{'), "{printed}");
    assert_eq!(parse(&printed).expect("reparses"), t);
    // Without braces the same clause belongs to b, the innermost node whose scope fits...
    let t3 =
        parse("a(S, E) = with X, Y concurrent b(X, Y) = go(1) where Y <= X + 5").expect("parses");
    assert_eq!(t3.find("b").expect("b").constraints.len(), 1);
    assert_eq!(parse(&print(&t3)).expect("reparses"), t3);
    // ...while a clause naming E, which only a's scope has, climbs to a.
    let t2 = parse("a(S, E) = with X, Y concurrent b(X, Y) = go(1) where Y <= E").expect("parses");
    assert_eq!(t2.constraints.len(), 1);
    assert!(
        !print(&t2).contains('{'),
        "no braces where position is not ambiguous"
    );
}

#[test]
fn conditions_are_query_if_messages() {
    let src = r#"
        patrol(TS, TE) = while (query-if :receiver (set (agent-identifier :name uav1)) :content "((fuel-above 20))" :language fipa-sl)
            leg(T1, T2) = flyto(T1, T2, 10, Base);
        "#;
    let e = parse(src).expect_err("a trailing `;` at top level is an error");
    assert_eq!((e.line, e.column), (3, 50), "{e}");
    let t = parse(src.trim_end().trim_end_matches(';')).expect("parses");
    let Task::Loop { condition, body } = &t.task else {
        panic!("a loop")
    };
    assert_eq!(condition.content.as_deref(), Some("((fuel-above 20))"));
    assert_eq!(body.name, "leg");
    assert_eq!(parse(&print(&t)).expect("reparses"), t);
    let sel = "s = if (query-if :content \"((victim-found))\") then a = help(X) else b = search(Y)";
    let t = parse(sel).expect("parses");
    assert!(matches!(t.task, Task::Select { .. }));
    assert_eq!(parse(&print(&t)).expect("reparses"), t);
    let e = parse("s = while (inform :content x) a = go()").expect_err("not a query-if");
    assert!(e.expected.contains("query-if"), "{e}");
    let e = parse("s = while (query-if :content \"x) a = go()").expect_err("broken message");
    assert!(e.expected.contains("FIPA ACL"), "{e}");
}

#[test]
fn located_errors() {
    let cases: &[(&str, usize, usize, &str)] = &[
        ("", 1, 1, "a node name"),
        ("t = ", 1, 5, "a task"),
        ("t(TS, ) = go()", 1, 7, "a variable name"),
        ("t = go(1,)", 1, 10, "an argument"),
        ("t = go() where TS <", 1, 20, "an expression"),
        ("t = go() where TS ~ 1", 1, 19, "a name, number"),
        (
            "t = sequence\n  a = go();\n  b = go()\nwhere X <= 1",
            4,
            1,
            "scope of an enclosing node",
        ),
        ("t = go() where t.TS <= 1\nu = go()", 2, 1, "end of input"),
        ("t = sequence a = x(); a = y()", 1, 1, "unique node names"),
        ("t = go() where TS <= \"s\"", 1, 22, "an expression"),
        ("t = sequence { a = go() ", 1, 25, "closing the list"),
    ];
    for (src, line, column, expected) in cases {
        let e = parse(src).expect_err(src);
        assert_eq!((e.line, e.column), (*line, *column), "{src:?}: {e}");
        assert!(e.expected.contains(expected), "{src:?}: {e}");
    }
}

#[test]
fn platforms_and_compound_tasks() {
    let src = "t = with X concurrent a = load-box(1) where a.P = uav1; b = fly-carrier(2) where b.P = a.P; c = go(3) where c.P = a.P";
    let t = parse(src).expect("parses");
    assert_eq!(
        t.find("a").expect("a").kind(),
        "load-box",
        "hyphenated action names"
    );
    assert_eq!(t.find("a").expect("a").platform.as_deref(), Some("uav1"));
    assert_eq!(t.find("b").expect("b").compound.as_deref(), Some("a"));
    assert_eq!(t.find("c").expect("c").compound.as_deref(), Some("a"));
    assert_eq!(t.find("a").expect("a").compound.as_deref(), Some("a"));
    assert_eq!(parse(&print(&t)).expect("reparses"), t);
    assert!(
        parse("t = load -box(1)").is_err(),
        "hyphens join names only without spaces"
    );
}

#[test]
fn json_round_trip() {
    let t = parse(&fixture("figure_3_1.tst")).expect("parses");
    let j = t.to_json();
    assert!(j.contains("\"scan\""), "{j}");
    assert_eq!(serde_json::from_str::<Node>(&j).expect("reads"), t);
}

#[test]
fn a_deadline_makes_the_network_inconsistent_with_a_minimum_duration() {
    let src = "m(S, E) = with A, B sequence a(A, B) = go(1) where B - A >= 30 where E <= 20";
    let t = parse(src).expect("parses");
    let err = derive(&t)
        .to_stn(&|_| None)
        .expect_err("30 units cannot fit in 20");
    assert!(err.to_string().contains("inconsistent"), "{err}");
    let ok = parse("m(S, E) = with A, B sequence a(A, B) = go(1) where B - A >= 30 where E <= 40")
        .expect("parses");
    let (stn, p) = derive(&ok).to_stn(&|_| None).expect("consistent");
    assert_eq!(stn.earliest(p["E"]), 30);
}

// ---- the round trip over generated trees ----

fn gen_expr(names: Vec<String>) -> impl Strategy<Value = Expr> {
    let leaf = prop_oneof![
        (0i64..50).prop_map(Expr::Num),
        prop::sample::select(names).prop_map(Expr::Name)
    ];
    leaf.prop_recursive(2, 6, 2, |inner| {
        prop_oneof![
            (
                prop::sample::select(vec![Op::Add, Op::Sub, Op::Mul, Op::Div]),
                inner.clone(),
                inner.clone()
            )
                .prop_map(|(o, a, b)| Expr::bin(o, a, b)),
            inner.prop_map(|e| Expr::Neg(Box::new(e))),
        ]
    })
}

fn gen_node(depth: u32, id: String) -> BoxedStrategy<Node> {
    let params = vec![format!("{id}s"), format!("{id}e")];
    let with = vec![format!("{id}w")];
    let scope: Vec<String> = params.iter().chain(&with).cloned().collect();
    let rels = prop::collection::vec(
        (
            gen_expr(scope.clone()),
            prop::sample::select(vec![Cmp::Le, Cmp::Lt, Cmp::Eq, Cmp::Ne, Cmp::Ge, Cmp::Gt]),
            gen_expr(scope),
        )
            .prop_map(|(lhs, cmp, rhs)| Relation { lhs, cmp, rhs }),
        0..3,
    );
    let leaf = (
        prop::sample::select(vec!["scan", "flyto", "load-box"]),
        prop::collection::vec(
            prop_oneof![
                (-5i64..50).prop_map(Arg::Num),
                "[A-Z][a-z]{0,4}".prop_map(Arg::Name),
                "[ -~]{0,6}".prop_map(Arg::Str)
            ],
            0..3,
        ),
        any::<bool>(),
    )
        .prop_map(|(n, args, goal)| {
            if goal {
                Task::Goal {
                    name: n.into(),
                    args,
                }
            } else {
                Task::Action {
                    name: n.into(),
                    args,
                }
            }
        });
    let task: BoxedStrategy<Task> = if depth == 0 {
        leaf.boxed()
    } else {
        let kids = move |k: usize, id: &str| {
            (0..k)
                .map(|i| gen_node(depth - 1, format!("{id}{i}")))
                .collect::<Vec<_>>()
        };
        let id2 = id.clone();
        prop_oneof![
            2 => leaf,
            2 => (1usize..4).prop_flat_map(move |k| kids(k, &id2)).prop_map(Task::Sequence),
            1 => kids(2, &id).prop_map(Task::Concurrent),
            1 => gen_node(depth - 1, format!("{id}b")).prop_map(|b| Task::Loop {
                condition: rade_acl::AclMessage::new(rade_acl::Performative::QueryIf).with_content("((ok))"),
                body: Box::new(b),
            }),
        ]
        .boxed()
    };
    (task, rels, any::<bool>())
        .prop_map(move |(task, constraints, has_params)| {
            let mut n = Node::new(id.clone(), task);
            if has_params {
                n.params = params.clone();
                n.with = with.clone();
                n.constraints = constraints;
            }
            n
        })
        .boxed()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, .. ProptestConfig::default() })]

    #[test]
    fn print_then_parse_is_the_identity(t in gen_node(3, "n".to_string())) {
        let text = print(&t);
        let back = parse(&text);
        prop_assert_eq!(back.as_ref().map_err(|e| e.to_string()), Ok(&t), "{}", text);
    }
}

#[test]
fn huge_numbers_in_constraints_are_refused_not_wrapped() {
    // These used to be saturated into a silently different constraint; now the network
    // says which clause leaves the exact range, and why.
    use rade_constraints::expr::InstantiateError;
    use rade_tst::semantics::NetworkError;
    let src = "m(S, E) = with A, B sequence a(A, B) = go(1) where B - A >= 9223372036854775807 where E <= 2 * 9223372036854775807 and S >= -9223372036854775807 - 5";
    let t = parse(src).expect("parses");
    let err = derive(&t).to_stn(&|_| None).expect_err("out of range");
    assert!(
        matches!(
            &err,
            NetworkError::Instantiate {
                source: InstantiateError::OutOfLimits { .. } | InstantiateError::Overflow(_),
                ..
            }
        ),
        "{err}"
    );
    match derive(&t).to_solver(0, i64::MAX / 2, &|_| None) {
        Err(NetworkError::Instantiate { source, .. }) => {
            assert!(matches!(
                source,
                InstantiateError::OutOfLimits { .. } | InstantiateError::Overflow(_)
            ))
        }
        other => panic!("expected an instantiation error, got {other:?}"),
    }
    // Within the limits the same shape instantiates and solves.
    let fine = "m(S, E) = with A, B sequence a(A, B) = go(1) where B - A >= 1099511627776 where E <= 2 * 549755813888";
    let (mut solver, _) = derive(&parse(fine).expect("parses"))
        .to_solver(0, i64::MAX / 2, &|_| None)
        .expect("instantiates");
    solver.node_limit = 10_000;
    let _ = solver.check();
    assert!(
        parse("t = go() where X <= 99999999999999999999").is_err(),
        "a number that does not fit is an error"
    );
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 500, .. ProptestConfig::default() })]

    /// No text makes the parser panic, and errors point inside the text.
    #[test]
    fn the_parser_never_panics(text in any::<String>()) {
        if let Err(e) = parse(&text) {
            prop_assert!(e.line >= 1 && e.column >= 1);
            prop_assert!(e.line <= text.lines().count().max(1) + 1);
        }
    }

    #[test]
    fn damaged_trees_never_panic(t in gen_node(2, "n".to_string()), cut in any::<prop::sample::Index>(), byte in 0u8..128, pos in any::<prop::sample::Index>()) {
        let mut bytes = print(&t).into_bytes();
        let i = pos.index(bytes.len());
        bytes[i] = byte;
        let c = cut.index(bytes.len() + 1);
        if let Ok(text) = String::from_utf8(bytes[..c].to_vec()) {
            let _ = parse(&text);
        }
    }
}

#[test]
fn a_condition_cut_inside_a_character_is_an_error_not_a_panic() {
    // The byte count ends inside the two-byte 'é'.
    let src = "s = while (query-if :content #1\"é) a = go()";
    assert!(parse(src).is_err());
}

/// A TST whose root is `depth` nested sequences around one action.
fn nested_nodes(depth: usize) -> String {
    let mut s = String::new();
    for i in 0..depth {
        s.push_str(&format!("n{i} = sequence "));
    }
    s.push_str("leaf = scan(A)");
    s
}

#[test]
fn deep_nesting_is_a_located_error_not_a_stack_overflow() {
    use rade_tst::syntax::{MAX_DEPTH, MAX_NODE_DEPTH};
    // Nodes: the limit parses, one more is refused where the extra node starts.
    assert!(parse(&nested_nodes(MAX_NODE_DEPTH - 1)).is_ok());
    let text = nested_nodes(20_000);
    let e = parse(&text).expect_err("too deep");
    assert!(e.expected.contains("nested nodes"), "{e}");
    let at = text.find(&format!("n{MAX_NODE_DEPTH} ")).expect("node") + 1;
    assert_eq!((e.line, e.column), (1, at), "{e}");

    // Expressions: parentheses, negations, and long operator chains (which build a deep
    // tree without the parser recursing) are all bounded.
    let clause = |e: &str| format!("t(TS, TE) = scan(TS, TE) where TE <= {e}");
    let parens = format!("{}1{}", "(".repeat(50_000), ")".repeat(50_000));
    let chain = vec!["1"; 200_000].join(" + ");
    let negs = format!("{}1", "- ".repeat(50_000));
    let product = vec!["2"; 50_000].join(" * ");
    for e in [&parens, &chain, &negs, &product] {
        let err = parse(&clause(e)).expect_err("too deep");
        assert!(err.expected.contains("expression nesting"), "{err}");
        assert!(rade_tst::parse_expr(e).is_err());
    }
    let fine = vec!["1"; MAX_DEPTH].join(" + ");
    assert!(parse(&clause(&fine)).is_ok());
    // A deep ACL condition is refused by the ACL parser's own limit, located in the TST.
    let cond = format!(
        "w = while (query-if :receiver (set (agent-identifier :name a)) :X-d {}{}) scan(A)",
        "(".repeat(10_000),
        ")".repeat(10_000)
    );
    let err = parse(&cond).expect_err("too deep");
    assert!(err.expected.contains("levels of nesting"), "{err}");
}

#[test]
fn platform_constraints_parse_and_read_as_platform_relations() {
    use rade_tst::{platform_relation, PlatformRelation, PlatformTerm};
    let text = "tau0(TS0, TE0) = with TS2, TE2, TS3, TE3 concurrent
  tau2(TS2, TE2) = scan(TS2, TE2, A);
  tau3(TS3, TE3) = scan(TS3, TE3, B)
where tau2.P != tau3.P and tau3.P != uav1 and uav2 = tau2.P";
    let t = parse(text).expect("parses");
    assert_eq!(parse(&print(&t)).as_ref(), Ok(&t));
    let rels: Vec<PlatformRelation> = t
        .walk()
        .iter()
        .flat_map(|n| n.constraints.iter().filter_map(platform_relation))
        .collect();
    let rel = |node: &str, equal, other| PlatformRelation {
        node: node.into(),
        equal,
        other,
    };
    assert_eq!(
        rels,
        [
            rel("tau2", false, PlatformTerm::Node("tau3".into())),
            rel("tau3", false, PlatformTerm::Named("uav1".into())),
            rel("tau2", true, PlatformTerm::Named("uav2".into())),
        ]
    );
    // The network keeps them apart from the temporal constraints.
    assert_eq!(derive(&t).platform_constraints.len(), 3);
}
