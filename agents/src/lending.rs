//! Platforms lent between operators (issue 14; thesis section 6.3.1: "P3 is currently idle
//! and OP1 is therefore allowed to borrow it"). A platform's interface admits the
//! platforms and stations of an [`Admitted`] list, which its owner can extend while the
//! platform runs; the owner's station answers requests to lend through its interface agent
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
use std::sync::{Arc, Mutex};

use rade_acl::{content, AclMessage, Protocol};
use rade_ontology::lending::LendAct;
use rade_ontology::names;
use rade_runtime::{Agent, AgentContext, Reply, ResponderHandler};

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

    /// The interface approval policy that reads this list (an interface agent's
    /// `Approval`).
    #[allow(clippy::type_complexity)]
    pub fn policy(&self) -> Box<dyn Fn(&AclMessage) -> Result<(), String> + Send> {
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

#[cfg(test)]
mod tests {
    use super::*;
    use rade_acl::AgentId;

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
