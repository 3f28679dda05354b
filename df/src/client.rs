//! Building DF requests and reading the DF's answers, for agents that use the DF.

use rade_acl::content::{self, ContentError};
use rade_acl::{AclMessage, AgentId, Expr, Performative};

use crate::model::DfAgentDescription;

fn request(df: &AgentId, act: Expr) -> AclMessage {
    AclMessage::new(Performative::Request)
        .with_receiver(df.clone())
        .with_protocol("fipa-request")
        .with_language(content::SL0)
        .with_ontology(content::AGENT_MANAGEMENT)
        .with_content(content::content_of([content::action(df, act)]))
}

/// `register` the description.
pub fn register(df: &AgentId, d: &DfAgentDescription) -> AclMessage {
    request(df, Expr::list([Expr::word("register"), d.to_expr()]))
}

/// `modify` the description.
pub fn modify(df: &AgentId, d: &DfAgentDescription) -> AclMessage {
    request(df, Expr::list([Expr::word("modify"), d.to_expr()]))
}

/// `deregister` the entry of `name`.
pub fn deregister(df: &AgentId, name: &AgentId) -> AclMessage {
    let d = DfAgentDescription {
        name: Some(name.clone()),
        ..Default::default()
    };
    request(df, Expr::list([Expr::word("deregister"), d.to_expr()]))
}

fn search_act(template: &DfAgentDescription, max_results: Option<i64>) -> Expr {
    let mut c = vec![Expr::word("search-constraints")];
    c.push(Expr::word(":max-results"));
    c.push(Expr::Num(max_results.unwrap_or(-1).to_string()));
    Expr::list([Expr::word("search"), template.to_expr(), Expr::List(c)])
}

/// `search` for entries matching `template` (all of them if `max_results` is `None`).
pub fn search(df: &AgentId, template: &DfAgentDescription, max_results: Option<i64>) -> AclMessage {
    request(df, search_act(template, max_results))
}

/// `(iota ?x (result (action df (search template)) ?x))`: the referent of a DF subscription.
fn search_iota(df: &AgentId, template: &DfAgentDescription) -> Expr {
    Expr::list([
        Expr::word("iota"),
        Expr::word("?x"),
        Expr::list([
            Expr::word("result"),
            content::action(df, search_act(template, None)),
            Expr::word("?x"),
        ]),
    ])
}

/// A `fipa-subscribe` to changes of the entries matching `template`.
pub fn subscribe(df: &AgentId, template: &DfAgentDescription) -> AclMessage {
    let iota = search_iota(df, template);
    AclMessage::new(Performative::Subscribe)
        .with_receiver(df.clone())
        .with_protocol("fipa-subscribe")
        .with_language("fipa-sl")
        .with_ontology(content::AGENT_MANAGEMENT)
        .with_content(content::content_of([iota]))
}

/// The content of a notification: `((= (iota ?x (result (action df (search t)) ?x)) (sequence d...)))`.
pub fn notification_content(
    df: &AgentId,
    template: &DfAgentDescription,
    ds: &[DfAgentDescription],
) -> String {
    let iota = search_iota(df, template);
    let mut seq = vec![Expr::word("sequence")];
    seq.extend(ds.iter().map(DfAgentDescription::to_expr));
    content::content_of([Expr::list([Expr::word("="), iota, Expr::List(seq)])])
}

/// Reads the descriptions out of a search result or a notification: the last
/// `(sequence ...)` of the content's term.
pub fn read_descriptions(content_text: &str) -> Result<Vec<DfAgentDescription>, ContentError> {
    let terms = content::terms(content_text)?;
    let term = terms
        .first()
        .ok_or(ContentError::Missing("a result term"))?;
    let items = term
        .as_list()
        .ok_or(ContentError::Missing("(result ...) or (= ...)"))?;
    let seq = items
        .iter()
        .rev()
        .find(|e| {
            e.as_list()
                .is_some_and(|l| l.first().is_some_and(|h| h.is_word("sequence")))
        })
        .and_then(Expr::as_list)
        .ok_or(ContentError::Missing("(sequence ...) of descriptions"))?;
    seq.iter()
        .skip(1)
        .map(DfAgentDescription::from_expr)
        .collect()
}
