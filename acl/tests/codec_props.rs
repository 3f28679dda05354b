//! Property tests of the string and JSON codecs: every message survives print-then-parse
//! in both layouts, and no input (random text, or a valid message with bytes changed or cut)
//! makes the parser panic.

use proptest::prelude::*;

use rade_acl::{AclDateTime, AclMessage, AgentId, Expr, Performative, UserParam};

fn word() -> impl Strategy<Value = String> {
    "[a-zA-Z?:_][a-zA-Z0-9@:/._?+-]{0,12}"
}

fn text() -> impl Strategy<Value = String> {
    prop_oneof![word(), any::<String>(), "[ -~]{0,20}"]
}

fn datetime() -> impl Strategy<Value = AclDateTime> {
    prop_oneof![
        (
            0i64..4_000_000_000_000,
            prop_oneof![Just(None), Just(Some('Z')), Just(Some('B'))]
        )
            .prop_map(|(ms, d)| {
                let at = chrono::DateTime::from_timestamp_millis(ms)
                    .expect("in range")
                    .naive_utc();
                AclDateTime::Absolute { at, designator: d }
            }),
        (
            any::<bool>(),
            0u16..9999,
            0u8..99,
            0u8..99,
            0u8..99,
            0u8..99,
            0u8..99,
            0u16..999
        )
            .prop_map(
                |(negative, years, months, days, hours, minutes, seconds, millis)| {
                    AclDateTime::Relative {
                        negative,
                        years,
                        months,
                        days,
                        hours,
                        minutes,
                        seconds,
                        millis,
                    }
                }
            ),
    ]
}

fn expr() -> impl Strategy<Value = Expr> {
    let leaf = prop_oneof![
        word().prop_map(Expr::Word),
        any::<String>().prop_map(Expr::Str),
        any::<i64>().prop_map(|n| Expr::Num(n.to_string())),
        (-1e6f64..1e6).prop_map(|f| Expr::Num(format!("{f:e}"))),
        datetime().prop_map(Expr::DateTime),
    ];
    leaf.prop_recursive(3, 16, 4, |inner| {
        prop::collection::vec(inner, 0..4).prop_map(Expr::List)
    })
}

fn user_params() -> impl Strategy<Value = Vec<UserParam>> {
    prop::collection::vec(
        ("X-[a-z][a-z0-9-]{0,8}", expr()).prop_map(|(name, value)| UserParam { name, value }),
        0..3,
    )
    .prop_map(|mut v| {
        // Parameter names are unique within a message.
        let mut seen = std::collections::HashSet::new();
        v.retain(|p| seen.insert(p.name.to_ascii_lowercase()));
        v
    })
}

fn base_aid() -> impl Strategy<Value = AgentId> {
    (
        text().prop_filter("names are not empty", |s| !s.is_empty()),
        prop::collection::vec(text(), 0..2),
        user_params(),
    )
        .prop_map(|(name, addresses, user_params)| AgentId {
            name,
            addresses,
            resolvers: vec![],
            user_params,
        })
}

fn aid() -> impl Strategy<Value = AgentId> {
    (base_aid(), prop::collection::vec(base_aid(), 0..2)).prop_map(|(mut a, resolvers)| {
        a.resolvers = resolvers;
        a
    })
}

fn message() -> impl Strategy<Value = AclMessage> {
    (
        (
            prop::sample::select(Performative::ALL.to_vec()),
            prop::option::of(aid()),
            prop::collection::vec(aid(), 0..3),
            prop::collection::vec(aid(), 0..2),
            prop::option::of(any::<String>()),
            prop::option::of(text()),
            prop::option::of(text()),
        ),
        (
            prop::option::of(text()),
            prop::option::of(word()),
            prop::option::of(text()),
            prop::option::of(text()),
            prop::option::of(text()),
            prop::option::of(datetime()),
            user_params(),
        ),
    )
        .prop_map(
            |(
                (performative, sender, receivers, reply_to, content, language, encoding),
                (
                    ontology,
                    protocol,
                    conversation_id,
                    reply_with,
                    in_reply_to,
                    reply_by,
                    user_params,
                ),
            )| AclMessage {
                performative,
                sender,
                receivers,
                reply_to,
                content,
                language,
                encoding,
                ontology,
                protocol,
                conversation_id,
                reply_with,
                in_reply_to,
                reply_by,
                user_params,
            },
        )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, .. ProptestConfig::default() })]

    #[test]
    fn string_form_round_trips(m in message()) {
        let one_line = m.to_fipa_string();
        prop_assert_eq!(AclMessage::parse(&one_line).map_err(|e| e.to_string()), Ok(m.clone()), "{}", one_line);
        let pretty = m.to_fipa_string_pretty();
        prop_assert_eq!(AclMessage::parse(&pretty).map_err(|e| e.to_string()), Ok(m.clone()), "{}", pretty);
    }

    #[test]
    fn json_round_trips(m in message()) {
        let j = m.to_json();
        prop_assert_eq!(AclMessage::from_json(&j).map_err(|e| e.to_string()), Ok(m));
    }

    #[test]
    fn parser_never_panics_on_text(s in any::<String>()) {
        let _ = AclMessage::parse(&s);
        let _ = rade_acl::codec::parse_messages(&s);
    }

    #[test]
    fn parser_never_panics_on_damaged_messages(m in message(), cut in any::<prop::sample::Index>(), byte in 0u8..128, pos in any::<prop::sample::Index>()) {
        let s = m.to_fipa_string();
        let mut bytes = s.into_bytes();
        let i = pos.index(bytes.len());
        bytes[i] = byte;
        let c = cut.index(bytes.len() + 1);
        if let Ok(t) = String::from_utf8(bytes[..c].to_vec()) {
            if let Err(e) = AclMessage::parse(&t) {
                prop_assert!(e.offset <= t.len(), "offset {} beyond input of {}", e.offset, t.len());
            }
        }
    }
}
