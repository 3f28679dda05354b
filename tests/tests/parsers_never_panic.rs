//! No input to rade's three file parsers panics: ACL messages, TST texts (with their
//! constraint networks derived and instantiated), and carrier instances and scenario files
//! (with every duration their models can give). Inputs are random texts built from the
//! tokens that matter (brackets, keywords, operators, numbers at the edges of `i64` and
//! `f64`), and mutations of real files; each parser either refuses with an error or gives
//! a value whose numbers lie within `rade_constraints::limits`.

use proptest::prelude::*;
use rade_constraints::limits::MAX_TIME;
use rade_platforms::carrier::Instance;
use rade_platforms::scenario::Scenario;

/// Tokens of all three languages, and numbers where arithmetic breaks.
const TOKENS: &[&str] = &[
    "(",
    ")",
    "{",
    "}",
    "[",
    "]",
    ",",
    ";",
    ":",
    "\"",
    "=",
    "<=",
    "<",
    "!=",
    "+",
    "-",
    "*",
    "/",
    " ",
    "\n",
    "#",
    "inform",
    ":sender",
    ":content",
    ":X-a",
    "agent-identifier",
    ":name",
    "sequence",
    "concurrent",
    "while",
    "if",
    "then",
    "else",
    "goal",
    "with",
    "where",
    "and",
    "t",
    "TS",
    "TE",
    "t.P",
    "scan",
    "0",
    "1",
    "-1",
    "9223372036854775807",
    "-9223372036854775808",
    "1e300",
    "1e-300",
    "NaN",
    "0.5",
    "query-if",
    "true",
    "null",
];

fn soup() -> impl Strategy<Value = String> {
    prop::collection::vec(prop::sample::select(TOKENS), 0..120).prop_map(|t| t.concat())
}

fn shipped(rel: &str) -> String {
    std::fs::read_to_string(format!("{}/../{rel}", env!("CARGO_MANIFEST_DIR"))).expect("fixture")
}

/// `text` with the byte range `at..at+len` replaced by `with` (on char boundaries).
fn splice(text: &str, at: usize, len: usize, with: &str) -> String {
    let mut a = at.min(text.len());
    while !text.is_char_boundary(a) {
        a -= 1;
    }
    let mut b = (a + len).min(text.len());
    while !text.is_char_boundary(b) {
        b -= 1;
    }
    format!("{}{with}{}", &text[..a], &text[b..])
}

fn check_tst(text: &str) {
    if let Ok(t) = rade_tst::parse(text) {
        let printed = rade_tst::print(&t);
        assert_eq!(rade_tst::parse(&printed).as_ref(), Ok(&t), "{printed}");
        let net = rade_tst::derive(&t);
        let _ = net.to_stn(&|_| None);
        let _ = net.to_solver(0, MAX_TIME, &|_| None);
    }
}

fn check_instance(text: &str) {
    if let Ok(inst) = Instance::from_json(text) {
        for (j, job) in inst.jobs().iter().enumerate() {
            for p in 0..inst.platforms.len() {
                let d = inst.duration(p, inst.platforms[p].start, job);
                assert!((0..=MAX_TIME).contains(&d), "job {j} on {p}: {d}");
            }
        }
    }
}

fn check_scenario(text: &str) {
    let _ = Scenario::load(text);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn token_soup_never_panics(text in soup()) {
        let _ = rade_acl::codec::parse_messages(&text);
        let _ = rade_acl::codec::parse_exprs(&text);
        check_tst(&text);
        let _ = rade_tst::parse_expr(&text);
        check_instance(&text);
        check_scenario(&text);
    }

    #[test]
    fn mutated_real_files_never_panic(
        at in 0usize..4_000,
        len in 0usize..8,
        with in prop::sample::select(TOKENS),
        which in 0usize..6,
    ) {
        let (file, check): (&str, fn(&str)) = match which {
            0 => ("tst/data/figure_3_1.tst", check_tst),
            1 => ("platforms/data/carrier/C1-P2.json", check_instance),
            2 => ("platforms/data/scenarios/victim_search_6_2.json", check_scenario),
            // Scenario files with execution fields: scripted condition answers, goals.
            3 => ("tests/data/scenarios/victim_loop.json", check_scenario),
            4 => ("platforms/data/scenarios/comm_relay_goal_6_4.json", |t| {
                let _ = Scenario::load_planned(t);
            }),
            _ => ("tests/data/acl/spec_example.acl", |t| {
                let _ = rade_acl::codec::parse_messages(t);
            }),
        };
        let text = shipped(file);
        check(&splice(&text, at % (text.len() + 1), len, with));
    }

    /// Fault specifications (issue 24): any text is a fault or a typed error, never a
    /// panic; a well-formed one reads back exactly; one out of range is refused.
    #[test]
    fn fault_specifications_parse_or_are_refused(
        text in soup(),
        id in "[A-Za-z][A-Za-z0-9_.-]{0,12}",
        at in -10i64..(MAX_TIME + 10),
        factor in -5.0f64..1_005.0,
    ) {
        use rade_platforms::legacy::Fault;
        let _ = text.parse::<Fault>();
        let lose = format!("lose:{id}@{at}");
        match lose.parse::<Fault>() {
            Ok(Fault::Lose { platform, at: t, .. }) => {
                prop_assert_eq!((platform.as_str(), t), (id.as_str(), at));
                prop_assert!((0..=MAX_TIME).contains(&at));
            }
            Ok(other) => prop_assert!(false, "{lose} read as {other:?}"),
            Err(e) => prop_assert!(!(0..=MAX_TIME).contains(&at), "{lose}: {e}"),
        }
        let slow = format!("slow:{id}:{factor}");
        match slow.parse::<Fault>() {
            Ok(Fault::Slow { action, factor: f }) => {
                prop_assert_eq!((action.as_str(), f), (id.as_str(), factor));
                prop_assert!((1.0..=1000.0).contains(&factor));
            }
            Ok(other) => prop_assert!(false, "{slow} read as {other:?}"),
            Err(e) => prop_assert!(!(1.0..=1000.0).contains(&factor), "{slow}: {e}"),
        }
    }
}
