//! The execution agent of a platform (thesis section 5.3.1): it receives the tasks the
//! platform has accepted through delegation. Executing them is the next issue's work; for now
//! it keeps them, in the order they arrived, and tells who asks.
//!
//! It answers `fipa-request`s in the ontology [`crate::resource::ONTOLOGY`]:
//!
//! * `(execute :node N :start S :end E)` → `inform` done; `refuse` with
//!   `(missing-argument ...)` when a slot is missing, `failure` with `(already-accepted N)`
//!   when N was already handed over.
//! * `(tasks)` → `inform` `((result <action> (sequence (task :node N :start S :end E) ...)))`.

use rade_acl::{content, AclMessage, Expr, Protocol};
use rade_runtime::{Agent, AgentContext, Reply, ResponderHandler};

use crate::resource::number;

/// A task handed over for execution.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Accepted {
    pub node: String,
    pub start: i64,
    pub end: i64,
}

/// A platform's execution agent.
#[derive(Debug, Default)]
pub struct ExecutionAgent {
    tasks: Vec<Accepted>,
}

impl ExecutionAgent {
    pub fn new() -> Self {
        Self::default()
    }

    /// The tasks received, in order.
    pub fn tasks(&self) -> &[Accepted] {
        &self.tasks
    }
}

impl Agent for ExecutionAgent {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        ctx.register_responder(Protocol::Request, Requests);
    }

    fn handle_message(&mut self, msg: AclMessage, ctx: &mut AgentContext<Self>) {
        tracing::warn!(agent = %ctx.aid(), "unsolicited: {}", msg.to_fipa_string());
    }
}

struct Requests;

impl ResponderHandler<ExecutionAgent> for Requests {
    fn prepare_response(
        &mut self,
        agent: &mut ExecutionAgent,
        request: &AclMessage,
        _ctx: &mut AgentContext<ExecutionAgent>,
    ) -> Reply {
        let (action, act) = match content::read_request(request.content.as_deref().unwrap_or("")) {
            Ok(x) => x,
            Err(why) => return Reply::NotUnderstood(why),
        };
        let Some(f) = act.frame() else {
            return Reply::NotUnderstood(content::reason(Some(&action), "unsupported-act", None));
        };
        match f.head {
            "execute" => {
                let (Some(node), Some(start), Some(end)) = (
                    f.slot("node").and_then(Expr::as_text),
                    number(&f, "start"),
                    number(&f, "end"),
                ) else {
                    return Reply::Refuse(content::reason(
                        Some(&action),
                        "missing-argument",
                        Some(":node, :start and :end"),
                    ));
                };
                if agent.tasks.iter().any(|t| t.node == node) {
                    return Reply::Failure(content::reason(
                        Some(&action),
                        "already-accepted",
                        Some(node),
                    ));
                }
                agent.tasks.push(Accepted {
                    node: node.to_string(),
                    start,
                    end,
                });
                Reply::Inform(content::done(&action))
            }
            "tasks" => {
                let mut seq = vec![Expr::word("sequence")];
                for t in &agent.tasks {
                    seq.push(Expr::list([
                        Expr::word("task"),
                        Expr::word(":node"),
                        Expr::word(t.node.clone()),
                        Expr::word(":start"),
                        Expr::Num(t.start.to_string()),
                        Expr::word(":end"),
                        Expr::Num(t.end.to_string()),
                    ]));
                }
                Reply::Inform(content::result(&action, Expr::List(seq)))
            }
            other => Reply::Refuse(content::reason(
                Some(&action),
                "unsupported-function",
                Some(other),
            )),
        }
    }
}

/// `(execute :node N :start S :end E)`.
pub fn execute_act(node: &str, start: i64, end: i64) -> Expr {
    Expr::list([
        Expr::word("execute"),
        Expr::word(":node"),
        Expr::word(node.to_string()),
        Expr::word(":start"),
        Expr::Num(start.to_string()),
        Expr::word(":end"),
        Expr::Num(end.to_string()),
    ])
}
