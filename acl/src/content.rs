//! FIPA-SL style content terms, as the AMS and DF exchange them (SC00023K).
//!
//! rade does not implement all of FIPA-SL; it reads and writes the term shapes of the
//! FIPA-Agent-Management ontology as s-expressions: `((action <aid> <act>))`,
//! `((done <action>))`, `((result <action> <value>))`, and reasons such as
//! `((action ...) (unauthorised))`. That is what JADE sends in `fipa-sl0`.

use crate::aid::AgentId;
use crate::codec::{parse_exprs, ParseError};
use crate::expr::Expr;

/// The ontology of agent management.
pub const AGENT_MANAGEMENT: &str = "FIPA-Agent-Management";
/// The content language rade writes.
pub const SL0: &str = "fipa-sl0";

/// Errors reading content.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ContentError {
    #[error("content is not an expression: {0}")]
    /// The content does not parse.
    Syntax(#[from] ParseError),
    #[error("content lacks {0}")]
    /// A required part is missing.
    Missing(&'static str),
    #[error("content has {found} where {expected} was expected")]
    /// Something else than the expected part.
    Unexpected {
        /// What was expected.
        expected: String,
        /// What was there.
        found: String,
    },
}

/// An agent identifier as an expression.
pub fn aid_expr(aid: &AgentId) -> Expr {
    let mut items = vec![
        Expr::word("agent-identifier"),
        Expr::word(":name"),
        Expr::word(aid.name.clone()),
    ];
    if !aid.addresses.is_empty() {
        items.push(Expr::word(":addresses"));
        let mut seq = vec![Expr::word("sequence")];
        seq.extend(aid.addresses.iter().map(|a| Expr::word(a.clone())));
        items.push(Expr::List(seq));
    }
    Expr::List(items)
}

/// Reads an agent identifier expression.
pub fn aid_from_expr(e: &Expr) -> Result<AgentId, ContentError> {
    let f = e
        .frame()
        .ok_or(ContentError::Missing("(agent-identifier ...)"))?;
    if !f.is("agent-identifier") {
        return Err(ContentError::Unexpected {
            expected: "agent-identifier".into(),
            found: f.head.to_string(),
        });
    }
    let name = f
        .slot("name")
        .and_then(Expr::as_text)
        .ok_or(ContentError::Missing(":name in agent-identifier"))?;
    let mut aid = AgentId::new(name);
    if let Some(seq) = f.slot("addresses").and_then(Expr::as_list) {
        aid.addresses = seq
            .iter()
            .skip(1)
            .filter_map(|x| x.as_text().map(str::to_string))
            .collect();
    }
    Ok(aid)
}

/// `(action <actor> <act>)`.
pub fn action(actor: &AgentId, act: Expr) -> Expr {
    Expr::list([Expr::word("action"), aid_expr(actor), act])
}

/// Content that wraps terms in the outer list SL requires: `(t1 t2 ...)`.
pub fn content_of(terms: impl IntoIterator<Item = Expr>) -> String {
    Expr::list(terms).to_string()
}

/// Splits SL content `((action ...) ...)` into its terms.
pub fn terms(content: &str) -> Result<Vec<Expr>, ContentError> {
    let top = parse_exprs(content)?;
    match top.as_slice() {
        [Expr::List(items)] if items.first().is_some_and(|e| matches!(e, Expr::List(_))) => {
            Ok(items.clone())
        }
        _ => Ok(top),
    }
}

/// Reads `(action <actor> <act>)` and returns the actor and the act.
pub fn read_action(e: &Expr) -> Result<(AgentId, &Expr), ContentError> {
    let items = e.as_list().ok_or(ContentError::Missing("(action ...)"))?;
    match items {
        [head, actor, act] if head.is_word("action") => Ok((aid_from_expr(actor)?, act)),
        _ => Err(ContentError::Unexpected {
            expected: "(action <agent-identifier> <act>)".into(),
            found: e.to_string(),
        }),
    }
}

/// The `:max-results` of a `(search <template> (search-constraints ...))` act, if it is
/// given and not negative (a negative value, as JADE sends, means no limit).
pub fn max_results(search: &crate::expr::Frame<'_>) -> Option<usize> {
    search
        .positional
        .get(1)
        .and_then(|c| c.frame())
        .and_then(|c| {
            c.slot("max-results")
                .and_then(Expr::as_text)
                .and_then(|t| t.parse::<i64>().ok())
        })
        .and_then(|m| usize::try_from(m).ok())
}

/// Reads the content of an agent-management style request, `((action <actor> <act>))`,
/// into the action term and its act. On failure, returns the content of the
/// `not-understood` to answer with.
pub fn read_request(content_text: &str) -> Result<(Expr, Expr), String> {
    let terms = terms(content_text)
        .map_err(|e| reason(None, "unrecognised-value", Some(&e.to_string())))?;
    let action = terms
        .first()
        .ok_or_else(|| reason(None, "missing-argument", Some("empty content")))?;
    let (_, act) = read_action(action)
        .map_err(|e| reason(None, "unrecognised-value", Some(&e.to_string())))?;
    let act = act.clone();
    if act.frame().is_none() {
        return Err(reason(Some(action), "unsupported-act", None));
    }
    Ok((action.clone(), act))
}

/// `((done <action>))`.
pub fn done(action: &Expr) -> String {
    content_of([Expr::list([Expr::word("done"), action.clone()])])
}

/// `((result <action> <value>))`.
pub fn result(action: &Expr, value: Expr) -> String {
    content_of([Expr::list([Expr::word("result"), action.clone(), value])])
}

/// `(<action> (<reason> args...))`, the shape of refuse, failure and not-understood.
pub fn reason(action: Option<&Expr>, reason: &str, detail: Option<&str>) -> String {
    let mut r = vec![Expr::word(reason)];
    if let Some(d) = detail {
        r.push(Expr::string(d));
    }
    let mut terms = Vec::new();
    if let Some(a) = action {
        terms.push(a.clone());
    }
    terms.push(Expr::List(r));
    content_of(terms)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn action_round_trip() {
        let df = AgentId::new("df@p");
        let act =
            Expr::parse("(search (df-agent-description) (search-constraints :max-results -1))")
                .expect("expr");
        let c = content_of([action(&df, act.clone())]);
        let ts = terms(&c).expect("terms");
        let (actor, got) = read_action(&ts[0]).expect("action");
        assert_eq!(actor, df);
        assert_eq!(got, &act);
    }

    #[test]
    fn jade_content_is_read() {
        let c = "((action (agent-identifier :name df@platB) (search (df-agent-description :services (set (service-description :type \"book-selling\"))) (search-constraints :max-results -1))))";
        let ts = terms(c).expect("terms");
        let (actor, act) = read_action(&ts[0]).expect("action");
        assert_eq!(actor.name, "df@platB");
        assert_eq!(act.frame().expect("frame").head, "search");
    }
}
