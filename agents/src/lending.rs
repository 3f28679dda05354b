//! Platforms lent between operators (issue 14; thesis section 6.3.1: "P3 is currently idle
//! and OP1 is therefore allowed to borrow it"). A platform's interface admits the
//! platforms and stations of an [`Admitted`] list, which its owner can extend while the
//! platform runs; the owner's station answers requests to lend through its interface agent
//! ([`spawn_lender`]: the interface routes ontology [`LENDING_ONTOLOGY`] to the station's
//! [`LendingAgent`]).
//!
//! ```text
//! (lend :platform P3 :to (sequence OP1 P1 P2))
//!     inform done: P3 now takes requests from OP1's station and platforms P1, P2
//!     refuse: P3 is not this station's, or is lent to another operator already
//! ```

use std::collections::{BTreeSet, HashMap};
use std::sync::{Arc, Mutex};

use rade_acl::{content, AclMessage, AgentId, Expr, Protocol};
use rade_runtime::{Agent, AgentContext, AmsError, Platform, Reply, ResponderHandler};

use crate::delegation::names;
use crate::interface::{Approval, InterfaceAgent, Routes};

/// The ontology of lending requests.
pub const LENDING_ONTOLOGY: &str = "rade-lending";

/// Who may use a platform: platform and station names (`P1`, `OP1`), each admitting every
/// agent of that platform or station. Shared between the platform's interface (which
/// reads it) and its owner (who extends it).
#[derive(Debug, Clone, Default)]
pub struct Admitted(Arc<Mutex<BTreeSet<String>>>);

impl Admitted {
    /// Admitting `names` at first.
    pub fn new<S: Into<String>>(names: impl IntoIterator<Item = S>) -> Self {
        Admitted(Arc::new(Mutex::new(
            names.into_iter().map(Into::into).collect(),
        )))
    }

    /// Admits `names` from now on.
    pub fn admit<S: Into<String>>(&self, names: impl IntoIterator<Item = S>) {
        if let Ok(mut s) = self.0.lock() {
            s.extend(names.into_iter().map(Into::into));
        }
    }

    /// Does it admit the agent named `sender` (qualified or not)?
    pub fn admits(&self, sender: &str) -> bool {
        let local = sender.split('@').next().unwrap_or(sender);
        let owner = names::platform_of(sender).unwrap_or(local);
        self.0
            .lock()
            .map(|s| s.contains(owner) || s.contains(local))
            .unwrap_or(false)
    }

    /// Every name admitted.
    pub fn names(&self) -> Vec<String> {
        self.0
            .lock()
            .map(|s| s.iter().cloned().collect())
            .unwrap_or_default()
    }

    /// The interface approval policy that reads this list.
    pub fn policy(&self) -> Approval {
        let me = self.clone();
        Box::new(move |m: &AclMessage| {
            if me.admits(m.sender_name()) {
                Ok(())
            } else {
                Err(format!(
                    "{} may not use this platform (it takes requests from {})",
                    m.sender_name(),
                    me.names().join(", ")
                ))
            }
        })
    }
}

/// An operator station's lender: lends its idle platforms, each to one other operator.
#[derive(Debug, Default)]
pub struct LendingAgent {
    platforms: HashMap<String, Admitted>,
    /// Platform → the operator it is lent to.
    lent: HashMap<String, String>,
}

impl LendingAgent {
    /// Lending the platforms in `platforms` (name → its interface's list).
    pub fn new(platforms: HashMap<String, Admitted>) -> Self {
        LendingAgent {
            platforms,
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
        _: &mut AgentContext<LendingAgent>,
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
        let Some(f) = act.frame().filter(|f| f.is("lend")) else {
            return Reply::NotUnderstood(content::reason(Some(&action), "unsupported-act", None));
        };
        let Some(platform) = f.slot("platform").and_then(Expr::as_text) else {
            return refuse(":platform is missing".into());
        };
        let to: Vec<String> = match f.slot("to").and_then(Expr::as_list) {
            Some(l) => l
                .iter()
                .filter(|e| !e.is_word("sequence") && !e.is_word("set"))
                .filter_map(|e| e.as_text().map(str::to_string))
                .collect(),
            None => return refuse(":to (the borrower's station and platforms) is missing".into()),
        };
        let Some(borrower) = to.first().cloned() else {
            return refuse(":to names nobody".into());
        };
        let Some(admitted) = a.platforms.get(platform) else {
            return refuse(format!("{platform} is not a platform of this station"));
        };
        if let Some(other) = a.lent.get(platform).filter(|o| **o != borrower) {
            return refuse(format!("{platform} is lent to {other}"));
        }
        admitted.admit(to.iter().cloned());
        a.lent.insert(platform.to_string(), borrower);
        Reply::Inform(content::done(&action))
    }
}

/// Starts operator station `name`'s lender and an interface that routes lending requests
/// to it (and refuses everything else): other operators borrow `platforms` through it.
pub fn spawn_lender(
    agent_platform: &Platform,
    name: &str,
    platforms: HashMap<String, Admitted>,
) -> Result<AgentId, AmsError> {
    let lender = agent_platform.spawn(&format!("{name}-lending"), LendingAgent::new(platforms))?;
    agent_platform.spawn(
        &names::interface(name),
        InterfaceAgent::new(
            Box::new(|_| Ok(())),
            Routes::default().route(LENDING_ONTOLOGY, None, lender.clone()),
        ),
    )
}

/// `(lend :platform P :to (sequence BORROWER ...))` to station `to`'s interface.
pub fn lend_request(to: &AgentId, platform: &str, borrowers: &[&str]) -> AclMessage {
    let mut l = vec![Expr::word("sequence")];
    l.extend(borrowers.iter().map(|b| Expr::word(b.to_string())));
    let act = Expr::list([
        Expr::word("lend"),
        Expr::word(":platform"),
        Expr::word(platform.to_string()),
        Expr::word(":to"),
        Expr::List(l),
    ]);
    AclMessage::new(rade_acl::Performative::Request)
        .with_receiver(to.clone())
        .with_protocol("fipa-request")
        .with_language(content::SL0)
        .with_ontology(LENDING_ONTOLOGY)
        .with_content(content::content_of([content::action(to, act)]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_admitted_list_admits_whole_platforms_and_grows() {
        let a = Admitted::new(["OP2", "P3"]);
        assert!(a.admits("OP2-delegation@rade"));
        assert!(a.admits("P3-execution@rade"));
        assert!(!a.admits("P1-delegation@rade"));
        let policy = a.policy();
        let from =
            |s: &str| AclMessage::new(rade_acl::Performative::Request).with_sender(AgentId::new(s));
        let why = policy(&from("P1-delegation@rade")).expect_err("not yet");
        assert!(why.contains("OP2, P3"), "{why}");
        a.admit(["OP1", "P1"]);
        assert!(policy(&from("P1-delegation@rade")).is_ok());
        assert!(a.admits("OP1-delegation@rade"));
    }
}
