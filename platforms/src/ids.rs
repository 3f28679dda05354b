//! What a platform's id may be. An id names the platform's agents (`{id}-interface`,
//! `{id}-delegation`, ...: `rade_ontology::names`) and is what messages are attributed to
//! platforms by, so an id the agent platform cannot take as part of an agent name (`@`
//! separates an agent's name from its agent platform's, white space and parentheses end an
//! SL word), the operator station's name, or an id used twice would make the agents fail in
//! ways far from the cause: a platform whose agents cannot start is never asked, and a search
//! without it "proves" there is no allocation. Instances and scenarios are refused at load
//! with the platform named instead.

/// The operator station the `rade` commands start beside the platforms.
pub const OPERATOR: &str = "OP";

/// The longest id taken (agent names are words; this keeps them readable and bounded).
pub const MAX_ID_LEN: usize = 64;

/// Why `id` cannot name a platform, if it cannot: it must be 1 to [`MAX_ID_LEN`] ASCII
/// letters, digits, `_`, `.` or `-`, start with a letter or digit, and not be [`OPERATOR`].
pub fn id_problem(id: &str) -> Option<String> {
    if id.is_empty() {
        return Some("the id is empty".into());
    }
    if id.len() > MAX_ID_LEN {
        return Some(format!("the id is longer than {MAX_ID_LEN} characters"));
    }
    if let Some(c) = id
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '_' | '.' | '-')))
    {
        return Some(format!(
            "the id holds {c:?}: a platform id is letters, digits, `_`, `.` and `-` (it names the platform's agents, `{{id}}-delegation`)"
        ));
    }
    if !id.starts_with(|c: char| c.is_ascii_alphanumeric()) {
        return Some("the id does not start with a letter or a digit".into());
    }
    if id == OPERATOR {
        return Some(format!(
            "`{OPERATOR}` is the operator station's name, which the commands start beside the platforms"
        ));
    }
    None
}

/// The first of `ids` that cannot name a platform, or that is used twice, with the reason.
pub fn check_ids<'a>(ids: impl IntoIterator<Item = &'a str>) -> Result<(), (String, String)> {
    let mut seen = std::collections::HashSet::new();
    for id in ids {
        if let Some(why) = id_problem(id) {
            return Err((id.to_string(), why));
        }
        if !seen.insert(id) {
            return Err((id.to_string(), "the id is used twice".into()));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_that_name_agents_are_taken_and_others_refused_with_the_reason() {
        assert_eq!(check_ids(["P0", "uav-7", "R1.a", "OBS", "9x"]), Ok(()));
        for (bad, says) in [
            ("P@1", "holds '@'"),
            ("", "empty"),
            ("a b", "holds ' '"),
            ("a\"b", "holds '\"'"),
            ("a\0b", "holds '\\0'"),
            ("a\tb", "holds '\\t'"),
            ("(x)", "holds '('"),
            ("-x", "start with a letter"),
            ("OP", "operator station"),
        ] {
            let (id, why) = check_ids(["P0", bad]).expect_err(bad);
            assert_eq!(id, bad);
            assert!(why.contains(says), "{bad:?}: {why}");
        }
        assert_eq!(
            check_ids(["P0", "P1", "P0"]),
            Err(("P0".into(), "the id is used twice".into()))
        );
        assert!(check_ids([&*"x".repeat(65)]).is_err());
    }
}
