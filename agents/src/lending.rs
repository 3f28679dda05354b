//! Platforms lent between operators (issue 14; thesis section 6.3.1: "P3 is currently idle
//! and OP1 is therefore allowed to borrow it"). A platform's interface admits the
//! platforms and stations of an [`crate::interface::Admitted`] list, which its owner
//! extends while the platform runs by `(admit ...)`; the owner's station answers requests to lend through its interface agent
//! (`rade_agents::team::spawn_lender`: the interface routes ontology
//! [`rade_ontology::lending::LENDING_ONTOLOGY`] to the station's [`LendingAgent`]; the
//! contents are in [`rade_ontology::lending`]).
//!
//! ```text
//! (lend :platform P3 :to (sequence OP1 P1 P2))
//!     inform done: P3 now takes requests from OP1's station and platforms P1, P2
//!     refuse: P3 is not this station's, or is lent to another operator already
//! ```

use std::collections::{BTreeSet, HashMap};

use rade_acl::{content, AclMessage, AgentId, Protocol};
use rade_ontology::lending::LendAct;
use rade_ontology::names;
use rade_runtime::{Agent, AgentContext, InitiatorHandler, Reply, ResponderHandler};

/// An operator station's lender: lends its idle platforms, each to one other operator. A
/// platform is lent by telling its interface, by `(admit ...)`, whom to admit as well
/// (the interface was made with [`crate::interface::InterfaceAgent::owned_by`] this
/// station): the borrower's answer comes once the platform has said so, wherever it runs.
#[derive(Debug, Default)]
pub struct LendingAgent {
    platforms: BTreeSet<String>,
    /// Platform → the operator it is lent to.
    lent: HashMap<String, String>,
}

impl LendingAgent {
    /// Lending the platforms named.
    pub fn new<S: Into<String>>(platforms: impl IntoIterator<Item = S>) -> Self {
        LendingAgent {
            platforms: platforms.into_iter().map(Into::into).collect(),
            lent: HashMap::new(),
        }
    }
}

impl Agent for LendingAgent {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        ctx.register_responder(Protocol::Request, Lend);
    }
}

struct Lend;

impl ResponderHandler<LendingAgent> for Lend {
    fn prepare_response(
        &mut self,
        a: &mut LendingAgent,
        m: &AclMessage,
        ctx: &mut AgentContext<LendingAgent>,
    ) -> Reply {
        let (action, act) = match content::read_request(m.content.as_deref().unwrap_or("")) {
            Ok(x) => x,
            Err(why) => return Reply::NotUnderstood(why),
        };
        let refuse = |why: String| {
            Reply::Refuse(content::reason(
                Some(&action),
                "unrecognised-value",
                Some(&why),
            ))
        };
        let lend = match LendAct::from_act(&act) {
            None => {
                return Reply::NotUnderstood(content::reason(
                    Some(&action),
                    "unsupported-act",
                    None,
                ))
            }
            Some(Err(why)) => return refuse(why),
            Some(Ok(lend)) => lend,
        };
        let (platform, to) = (lend.platform.as_str(), &lend.to);
        let borrower = to[0].clone();
        if !a.platforms.contains(platform) {
            return refuse(format!("{platform} is not a platform of this station"));
        }
        if let Some(other) = a.lent.get(platform).filter(|o| **o != borrower) {
            return refuse(format!("{platform} is lent to {other}"));
        }
        let interface = AgentId::new(ctx.platform().full_name(&names::interface(platform)));
        let admit = rade_ontology::lending::admit_request(&interface, to);
        let asked = Asked {
            conversation: m.conversation_id.clone().unwrap_or_default(),
            borrower_agent: m.sender_name().to_string(),
            action: action.clone(),
            platform: platform.to_string(),
            borrower,
        };
        match ctx.initiate(Protocol::Request, admit, asked) {
            Ok(_) => Reply::Later,
            Err(e) => Reply::Failure(content::reason(
                Some(&action),
                "internal-error",
                Some(&format!("cannot tell {platform}: {e}")),
            )),
        }
    }
}

/// A lend waiting for the platform's word.
struct Asked {
    conversation: String,
    borrower_agent: String,
    action: rade_acl::Expr,
    platform: String,
    borrower: String,
}

impl InitiatorHandler<LendingAgent> for Asked {
    fn handle_inform(
        &mut self,
        a: &mut LendingAgent,
        _m: &AclMessage,
        ctx: &mut AgentContext<LendingAgent>,
    ) {
        a.lent.insert(self.platform.clone(), self.borrower.clone());
        let reply = Reply::Inform(content::done(&self.action));
        if let Err(e) = ctx.respond(&self.conversation, &self.borrower_agent, reply) {
            tracing::warn!(agent = %ctx.aid(), "could not answer the borrower: {e}");
        }
    }
    fn handle_no_result(
        &mut self,
        _a: &mut LendingAgent,
        why: &str,
        ctx: &mut AgentContext<LendingAgent>,
    ) {
        let reply = Reply::Failure(content::reason(
            Some(&self.action),
            "internal-error",
            Some(&format!(
                "{} did not take the lending: {why}",
                self.platform
            )),
        ));
        if let Err(e) = ctx.respond(&self.conversation, &self.borrower_agent, reply) {
            tracing::warn!(agent = %ctx.aid(), "could not answer the borrower: {e}");
        }
    }
}
