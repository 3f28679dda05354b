//! An agent that answers the conditions of loop and select nodes (FIPA `query-if`, the
//! `fipa-query` protocol) from a script: for each proposition, the answers to give in
//! order. The scenario binaries and tests use it where a real mission would ask a sensor
//! or an operator ("is there another area to scan?").
//!
//! A proposition that holds is answered `inform ((P))`, one that does not `inform ((not
//! P))` (FIPA SC00037); a proposition with no answer left, or none scripted, `failure`
//! with the reason; a `query-ref`, `not-understood`.

use std::collections::{HashMap, VecDeque};

use rade_acl::{content, AclMessage, Performative, Protocol};
use rade_ontology::conditions::answer;
use rade_runtime::{Agent, AgentContext, Reply, ResponderHandler};

/// A condition agent answering from a script.
#[derive(Debug, Default)]
pub struct ScriptedConditions {
    script: HashMap<String, VecDeque<bool>>,
    /// Every question answered: (proposition, answer).
    asked: Vec<(String, bool)>,
}

impl ScriptedConditions {
    /// No answers yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Answers `proposition` (SL, e.g. `(more-areas)`) with `answers`, one per question,
    /// in order. A proposition that is not SL is kept as written (and never matches).
    pub fn answering(mut self, proposition: &str, answers: impl IntoIterator<Item = bool>) -> Self {
        self.script
            .entry(normal(proposition))
            .or_default()
            .extend(answers);
        self
    }

    /// The questions answered so far.
    pub fn asked(&self) -> &[(String, bool)] {
        &self.asked
    }
}

/// A proposition's SL text, as this agent compares it (spacing does not matter).
fn normal(p: &str) -> String {
    match content::terms(p) {
        Ok(t) if t.len() == 1 => t[0].to_string(),
        _ => p.trim().to_string(),
    }
}

impl Agent for ScriptedConditions {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        ctx.register_responder(Protocol::Query, Questions);
    }
}

struct Questions;

impl ResponderHandler<ScriptedConditions> for Questions {
    fn prepare_response(
        &mut self,
        a: &mut ScriptedConditions,
        q: &AclMessage,
        _: &mut AgentContext<ScriptedConditions>,
    ) -> Reply {
        if q.performative != Performative::QueryIf {
            return Reply::NotUnderstood(content::reason(
                None,
                "unsupported-act",
                Some("only query-if is answered here"),
            ));
        }
        let terms = match content::terms(q.content.as_deref().unwrap_or("")) {
            Ok(t) if t.len() == 1 => t,
            Ok(_) => {
                return Reply::NotUnderstood(content::reason(
                    None,
                    "unrecognised-value",
                    Some("a query-if holds one proposition"),
                ))
            }
            Err(e) => {
                return Reply::NotUnderstood(content::reason(
                    None,
                    "unrecognised-value",
                    Some(&e.to_string()),
                ))
            }
        };
        let p = terms[0].clone();
        let key = p.to_string();
        match a.script.get_mut(&key).and_then(VecDeque::pop_front) {
            Some(holds) => {
                a.asked.push((key, holds));
                Reply::Inform(answer(p, holds))
            }
            None => Reply::Failure(content::reason(
                None,
                "unknown-proposition",
                Some(&format!("no answer is scripted (or left) for {key}")),
            )),
        }
    }
}
