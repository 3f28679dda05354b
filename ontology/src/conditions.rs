//! The contents of the conditions of loop and select nodes: each is a `query-if`
//! (`fipa-query`) that the TST carries as written, sent by whoever expands the node, and
//! answered by an `inform` of the proposition or of its negation ([`read_answer`]).

use std::time::Duration;

use rade_acl::Expr;

/// How long whoever expands a loop or select node waits for its condition's answer (the
/// `query-if`'s `reply-by`).
pub const CONDITION_WAIT: Duration = Duration::from_secs(5);

/// The content of the `inform` answering a `query-if` of `proposition`: `((P))` if it
/// holds, `((not P))` if not.
pub fn answer(proposition: Expr, holds: bool) -> String {
    let term = if holds {
        proposition
    } else {
        Expr::list([Expr::word("not"), proposition])
    };
    rade_acl::content::content_of([term])
}

/// Reads a `query-if`'s `inform`: `((P))` holds, `((not P))` does not.
pub fn read_answer(content_text: &str) -> Result<bool, String> {
    let terms = rade_acl::content::terms(content_text).map_err(|e| e.to_string())?;
    let [t] = terms.as_slice() else {
        return Err(format!(
            "a query-if is answered with one proposition, not {content_text:?}"
        ));
    };
    Ok(!matches!(t.as_list(), Some([Expr::Word(w), _]) if w == "not"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn answers_read_as_the_proposition_or_its_negation() {
        assert_eq!(read_answer("((more))"), Ok(true));
        assert_eq!(read_answer("((fuel-above 20))"), Ok(true));
        assert_eq!(read_answer("((not (more)))"), Ok(false));
        assert!(read_answer("").is_err());
        let p = || Expr::parse("(fuel-above 20)").expect("parses");
        assert_eq!(read_answer(&answer(p(), true)), Ok(true));
        assert_eq!(read_answer(&answer(p(), false)), Ok(false));
    }
}
