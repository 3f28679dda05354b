//! The Agent Management System: white pages and the FIPA agent life cycle (SC00023K).
//!
//! The AMS's table lives in the platform's directory (so routing reads it without a hop);
//! its vocabulary ([`AgentState`], the life-cycle [`crate::Transition`]s and their table,
//! [`crate::AmsError`]) is in `lifecycle.rs`, which the agent actor uses too; this module holds the
//! AMS agent that answers `fipa-request`s in the FIPA-Agent-Management ontology (`search`,
//! `modify`, `deregister`, `get-description`).

use rade_acl::content::{self, aid_expr, aid_from_expr};
use rade_acl::{AclMessage, Expr};

use crate::agent::{Agent, AgentContext, Reply, ResponderHandler};
use crate::lifecycle::AgentState;
use crate::platform::AgentInfo;

/// The AMS as an agent: answers FIPA-Agent-Management requests about the white pages.
#[derive(Debug, Default)]
pub(crate) struct AmsAgent;

impl Agent for AmsAgent {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        ctx.register_responder(rade_acl::Protocol::Request, AmsRequests);
    }

    fn handle_message(&mut self, msg: AclMessage, ctx: &mut AgentContext<Self>) {
        if msg.performative != rade_acl::Performative::NotUnderstood
            && msg.performative != rade_acl::Performative::Failure
        {
            let mut r = msg.reply(rade_acl::Performative::NotUnderstood);
            r.content = Some(content::reason(
                None,
                "unsupported-act",
                Some("use fipa-request"),
            ));
            ctx.send(r);
        }
    }
}

fn describe(info: &AgentInfo) -> Expr {
    Expr::list([
        Expr::word("ams-agent-description"),
        Expr::word(":name"),
        aid_expr(&info.aid),
        Expr::word(":state"),
        Expr::word(info.state.as_str()),
    ])
}

struct AmsRequests;

impl ResponderHandler<AmsAgent> for AmsRequests {
    fn prepare_response(
        &mut self,
        _agent: &mut AmsAgent,
        request: &AclMessage,
        ctx: &mut AgentContext<AmsAgent>,
    ) -> Reply {
        let (action, act) = match content::read_request(request.content.as_deref().unwrap_or("")) {
            Ok(x) => x,
            Err(why) => return Reply::NotUnderstood(why),
        };
        let first = &action;
        let Some(frame) = act.frame() else {
            return Reply::NotUnderstood(content::reason(Some(first), "unsupported-act", None));
        };
        let template = frame.positional.first().and_then(|d| d.frame());
        let wanted_name = template
            .as_ref()
            .and_then(|t| t.slot("name"))
            .and_then(|n| aid_from_expr(n).ok());
        let wanted_state = template
            .as_ref()
            .and_then(|t| t.slot("state"))
            .and_then(Expr::as_text)
            .and_then(AgentState::from_name);
        let platform = ctx.platform().clone();
        let sender = request.sender_name().to_string();
        match frame.head.to_ascii_lowercase().as_str() {
            "search" => {
                let max = content::max_results(&frame);
                let mut found: Vec<Expr> = platform
                    .agents()
                    .iter()
                    .filter(|i| {
                        wanted_name
                            .as_ref()
                            .is_none_or(|n| platform.same_agent(&n.name, &i.aid.name))
                    })
                    .filter(|i| wanted_state.is_none_or(|s| s == i.state))
                    .map(describe)
                    .collect();
                if let Some(max) = max {
                    found.truncate(max);
                }
                let mut seq = vec![Expr::word("sequence")];
                seq.extend(found);
                Reply::Inform(content::result(first, Expr::List(seq)))
            }
            "get-description" => Reply::Inform(content::result(
                first,
                Expr::list([
                    Expr::word("ap-description"),
                    Expr::word(":name"),
                    Expr::word(platform.name().to_string()),
                ]),
            )),
            "modify" | "deregister" => {
                let Some(target) = wanted_name else {
                    return Reply::Refuse(content::reason(
                        Some(first),
                        "missing-argument",
                        Some(":name"),
                    ));
                };
                if !platform.same_agent(&target.name, &sender) {
                    return Reply::Refuse(content::reason(
                        Some(first),
                        "unauthorised",
                        Some("only the agent itself may change its registration"),
                    ));
                }
                let res = if frame.is("deregister") {
                    platform.kill(&target.name)
                } else {
                    match wanted_state {
                        Some(AgentState::Suspended) => platform.suspend(&target.name),
                        Some(AgentState::Active) => platform.resume(&target.name),
                        _ => {
                            return Reply::Refuse(content::reason(
                                Some(first),
                                "unsupported-value",
                                Some(":state"),
                            ))
                        }
                    }
                };
                match res {
                    Ok(()) => Reply::Inform(content::done(first)),
                    Err(e) => Reply::Failure(content::reason(
                        Some(first),
                        "internal-error",
                        Some(&e.to_string()),
                    )),
                }
            }
            "register" => Reply::Refuse(content::reason(
                Some(first),
                "unsupported-function",
                Some("agents are registered when the platform spawns them"),
            )),
            _ => Reply::Refuse(content::reason(
                Some(first),
                "unsupported-function",
                Some(frame.head),
            )),
        }
    }
}
