//! The Agent Management System: white pages and the FIPA agent life cycle (SC00023K).
//!
//! The AMS's table lives in the platform's directory (so routing reads it without a hop);
//! this module owns its vocabulary: [`AgentState`], the life-cycle [`Transition`]s and
//! their table, [`AmsError`], and the AMS agent that answers `fipa-request`s in the
//! FIPA-Agent-Management ontology (`search`, `modify`, `deregister`, `get-description`).

use std::fmt;

use rade_acl::content::{self, aid_expr, aid_from_expr};
use rade_acl::{AclMessage, Expr};

use crate::agent::{Agent, AgentContext, Reply, ResponderHandler};
use crate::platform::AgentInfo;

/// The FIPA agent platform life-cycle states.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum AgentState {
    /// Created; `setup` has not run yet.
    Initiated,
    /// Running and receiving messages.
    Active,
    /// Stopped by the AMS; messages are kept until it resumes.
    Suspended,
    /// Idle until a message or a wake-up; a message wakes it.
    Waiting,
    /// Gone; messages to it fail.
    Deleted,
}

impl AgentState {
    /// The FIPA name (`active`, ...).
    pub fn as_str(self) -> &'static str {
        match self {
            AgentState::Initiated => "initiated",
            AgentState::Active => "active",
            AgentState::Suspended => "suspended",
            AgentState::Waiting => "waiting",
            AgentState::Deleted => "deleted",
        }
    }

    /// Looks a FIPA name up.
    pub fn from_name(s: &str) -> Option<AgentState> {
        [
            AgentState::Initiated,
            AgentState::Active,
            AgentState::Suspended,
            AgentState::Waiting,
            AgentState::Deleted,
        ]
        .into_iter()
        .find(|st| st.as_str().eq_ignore_ascii_case(s))
    }

    /// Applies a transition, or says why it is not allowed from this state.
    pub fn apply(self, t: Transition) -> Result<AgentState, AmsError> {
        use AgentState as S;
        use Transition as T;
        let next = match (self, t) {
            (S::Initiated, T::Invoke) => S::Active,
            (S::Active | S::Waiting, T::Suspend) => S::Suspended,
            (S::Suspended, T::Resume) => S::Active,
            (S::Active, T::Wait) => S::Waiting,
            (S::Waiting, T::WakeUp) => S::Active,
            (s, T::Destroy | T::Quit) if s != S::Deleted => S::Deleted,
            (from, t) => {
                return Err(AmsError::IllegalTransition {
                    from,
                    transition: t,
                })
            }
        };
        Ok(next)
    }
}

impl fmt::Display for AgentState {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The FIPA life-cycle transitions (mobility's move/execute are not supported).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Transition {
    /// Initiated → Active: the agent starts.
    Invoke,
    /// Active → Suspended (by the AMS).
    Suspend,
    /// Suspended → Active.
    Resume,
    /// Active → Waiting (the agent waits for a message).
    Wait,
    /// Waiting → Active (a message arrived).
    WakeUp,
    /// Forced deletion by the AMS.
    Destroy,
    /// The agent ends itself.
    Quit,
}

/// Errors of agent management.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum AmsError {
    /// The name is taken.
    #[error("an agent named {0} is already registered")]
    AlreadyRegistered(String),
    /// No agent has this name.
    #[error("no agent named {0} is registered")]
    NotRegistered(String),
    /// The name is not an SL word.
    #[error("agent names must be non-empty words without white space or parentheses: {0:?}")]
    BadName(String),
    /// The life cycle does not allow this transition from this state.
    #[error("transition {transition:?} is not allowed from state {from}")]
    IllegalTransition {
        /// The agent's state.
        from: AgentState,
        /// The transition asked for.
        transition: Transition,
    },
    /// The platform was shut down: no new agents.
    #[error("the agent platform is shut down")]
    ShutDown,
}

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn life_cycle_table() {
        use AgentState as S;
        use Transition as T;
        assert_eq!(S::Initiated.apply(T::Invoke), Ok(S::Active));
        assert_eq!(S::Active.apply(T::Suspend), Ok(S::Suspended));
        assert_eq!(S::Waiting.apply(T::Suspend), Ok(S::Suspended));
        assert_eq!(S::Suspended.apply(T::Resume), Ok(S::Active));
        assert_eq!(S::Active.apply(T::Wait), Ok(S::Waiting));
        assert_eq!(S::Waiting.apply(T::WakeUp), Ok(S::Active));
        assert_eq!(S::Suspended.apply(T::Destroy), Ok(S::Deleted));
        assert!(S::Active.apply(T::Resume).is_err());
        assert!(S::Initiated.apply(T::Suspend).is_err());
        assert!(S::Deleted.apply(T::Quit).is_err());
    }
}
