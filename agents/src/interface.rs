//! The interface agent of a platform (thesis section 5.3.1): the clearinghouse through
//! which another platform's requests and calls for proposals (bids, subtree allocations,
//! delegations, bookings asked from outside) reach this platform's agents. Not every message
//! between platforms passes an interface: a platform's own outgoing messages leave from the
//! sending agent, not through its interface, and the DisCSP node agents of a check talk to
//! each other directly.
//!
//! It implements no protocol of its own. A `fipa-request` or `cfp` addressed to it is first
//! put to the platform owner's [`Approval`] policy; if the policy declines, the caller gets
//! `refuse` with the reason. Otherwise the interface forwards the message to the local agent
//! its [`Routes`] name for the message's ontology and performative, in a conversation of its
//! own, and relays every answer back to the caller in the caller's conversation, as itself.
//! Both conversations are ordinary protocol conversations, so both pass the conformance
//! monitor. Late or stray answers are logged, never forwarded twice.

use std::collections::{BTreeSet, HashMap};
use std::sync::{Arc, Mutex};

use rade_acl::{content, AclMessage, AgentId, Performative};
use rade_ontology::names;
use rade_runtime::{Agent, AgentContext};

/// Decides whether a request may reach the platform: `Err(reason)` to refuse it.
pub type Approval = Box<dyn Fn(&AclMessage) -> Result<(), String> + Send>;

/// Which local agent takes a message, by (ontology, performative); `None` as the
/// performative matches any.
#[derive(Debug, Clone, Default)]
pub struct Routes {
    rules: Vec<(String, Option<Performative>, AgentId)>,
}

impl Routes {
    /// Messages of `ontology` (and `performative`, if given) go to `agent`.
    pub fn route(
        mut self,
        ontology: &str,
        performative: Option<Performative>,
        agent: AgentId,
    ) -> Self {
        self.rules.push((ontology.to_string(), performative, agent));
        self
    }

    fn target(&self, m: &AclMessage) -> Option<&AgentId> {
        let ontology = m.ontology.as_deref().unwrap_or("");
        self.rules
            .iter()
            .find(|(o, p, _)| {
                o.eq_ignore_ascii_case(ontology) && p.is_none_or(|p| p == m.performative)
            })
            .map(|(_, _, a)| a)
    }
}

/// An approval policy that admits everyone.
pub fn approve_all() -> Approval {
    Box::new(|_| Ok(()))
}

/// An approval policy that admits only these senders, by qualified name (`operator@base`).
/// The transport stamps every sender as the agent that really sent the message, so a
/// stranger cannot pass by claiming an admitted name.
pub fn only_from(allowed: Vec<String>) -> Approval {
    Box::new(move |m| {
        if allowed.iter().any(|a| a == m.sender_name()) {
            Ok(())
        } else {
            Err(format!("{} may not use this platform", m.sender_name()))
        }
    })
}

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

/// An open relay: the caller's message and the internal conversation carrying it.
struct Relay {
    original: AclMessage,
    done: bool,
    /// The local agent's latest message (a proposal the caller answers).
    inner_last: Option<AclMessage>,
    /// Messages forwarded in the internal conversation after its opening.
    hops: u32,
    /// The deadline timer running for it (cancelled when the relay closes, so that an
    /// interface relaying thousands of conversations does not keep thousands of timers).
    timer: Option<(u64, rade_runtime::TimerId)>,
}

/// A platform's interface agent.
pub struct InterfaceAgent {
    approval: Approval,
    routes: Routes,
    /// Internal conversation id → the relay it carries.
    relays: HashMap<String, Relay>,
    /// (caller's conversation id, caller) → internal conversation id, for the caller's
    /// later messages in a conversation (accept-proposal, reject-proposal, cancel).
    outer: HashMap<(String, String), String>,
    /// Timer tag → the relay it bounds.
    deadlines: HashMap<u64, String>,
    next_tag: u64,
    /// The station that owns the platform, and the list its policy reads: the owner may
    /// extend it by `(admit ...)` ([`rade_ontology::lending`]), from any process.
    owner: Option<(String, Admitted)>,
    /// Requests refused by the policy.
    pub refused: u64,
}

impl std::fmt::Debug for InterfaceAgent {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("InterfaceAgent")
            .field("routes", &self.routes)
            .field("open relays", &self.relays.len())
            .finish()
    }
}

impl InterfaceAgent {
    /// An interface with this policy and these routes.
    pub fn new(approval: Approval, routes: Routes) -> Self {
        InterfaceAgent {
            approval,
            routes,
            relays: HashMap::new(),
            outer: HashMap::new(),
            deadlines: HashMap::new(),
            next_tag: 0,
            owner: None,
            refused: 0,
        }
    }

    /// An interface whose policy is `admitted`'s list, which station `owner` (and nobody
    /// else) extends by `(admit :names ...)`: a platform that `owner` may lend.
    pub fn owned_by(owner: &str, admitted: Admitted, routes: Routes) -> Self {
        let mut i = InterfaceAgent::new(admitted.policy(), routes);
        i.owner = Some((owner.to_string(), admitted));
        i
    }

    /// An `admit` from the platform's owner extends the list; from anyone else it is
    /// refused. `None`: not an `admit` (the message goes the usual way).
    fn admission(&self, msg: &AclMessage) -> Option<(Performative, String)> {
        let (owner, admitted) = self.owner.as_ref()?;
        if msg.performative != Performative::Request
            || msg.ontology.as_deref() != Some(rade_ontology::lending::LENDING_ONTOLOGY)
        {
            return None;
        }
        let (action, act) = content::read_request(msg.content.as_deref().unwrap_or("")).ok()?;
        let admit = rade_ontology::lending::AdmitAct::from_act(&act)?;
        let refuse = |kind: &str, why: &str| {
            (
                Performative::Refuse,
                content::reason(Some(&action), kind, Some(why)),
            )
        };
        let sender = msg.sender_name();
        let local = sender.split('@').next().unwrap_or(sender);
        if !local.starts_with(&format!("{owner}-")) {
            return Some(refuse(
                "unauthorised",
                &format!("only the platform's owner {owner} says whom it admits"),
            ));
        }
        match admit {
            Err(why) => Some(refuse("unrecognised-value", &why)),
            Ok(a) => {
                admitted.admit(a.names);
                Some((Performative::Inform, content::done(&action)))
            }
        }
    }

    fn opening(m: &AclMessage) -> bool {
        matches!(
            m.performative,
            Performative::Request
                | Performative::Cfp
                | Performative::QueryIf
                | Performative::QueryRef
                | Performative::Subscribe
        )
    }

    fn answer(
        &mut self,
        ctx: &mut AgentContext<Self>,
        to: &AclMessage,
        performative: Performative,
        content_text: String,
    ) {
        let mut r = to.reply(performative);
        r.content = Some(content_text);
        ctx.send(r);
    }
}

impl InterfaceAgent {
    /// Forgets a relay and its deadline.
    fn close(&mut self, ctx: &mut AgentContext<Self>, internal: &str) -> Option<Relay> {
        let mut relay = self.relays.remove(internal)?;
        if let Some((tag, t)) = relay.timer.take() {
            self.deadlines.remove(&tag);
            ctx.cancel_timer(t);
        }
        if let Some(cid) = &relay.original.conversation_id {
            self.outer
                .remove(&(cid.clone(), relay.original.sender_name().to_string()));
        }
        Some(relay)
    }

    /// (Re)sets the deadline of relay `internal`.
    fn arm(&mut self, ctx: &mut AgentContext<Self>, internal: &str, after: std::time::Duration) {
        let Some(relay) = self.relays.get_mut(internal) else {
            return;
        };
        if let Some((tag, t)) = relay.timer.take() {
            self.deadlines.remove(&tag);
            ctx.cancel_timer(t);
        }
        self.next_tag += 1;
        let t = ctx.schedule(after, self.next_tag);
        relay.timer = Some((self.next_tag, t));
        self.deadlines.insert(self.next_tag, internal.to_string());
    }

    /// Relays the caller's `msg` (accept-proposal, reject-proposal, cancel, ...) to the local
    /// agent in the internal conversation `internal`, answering the local agent's last
    /// message.
    fn continue_relay(&mut self, ctx: &mut AgentContext<Self>, internal: &str, msg: AclMessage) {
        let Some(relay) = self.relays.get_mut(internal) else {
            return;
        };
        let Some(last) = relay.inner_last.clone() else {
            // Nothing to answer yet: the conversation's opening is still with the local agent.
            if msg.performative == Performative::Cancel {
                let mut fwd = relay.original.clone();
                fwd.performative = Performative::Cancel;
                fwd.sender = Some(ctx.aid().clone());
                fwd.conversation_id = Some(internal.to_string());
                fwd.receivers = self
                    .routes
                    .target(&relay.original)
                    .cloned()
                    .into_iter()
                    .collect();
                fwd.content = msg.content;
                ctx.send(fwd);
            } else {
                tracing::warn!(agent = %ctx.aid(), "{} before the local agent answered; dropped", msg.performative);
            }
            return;
        };
        let mut fwd = last.reply(msg.performative);
        fwd.sender = Some(ctx.aid().clone());
        relay.hops += 1;
        fwd.reply_with = Some(format!("{internal}.{}", relay.hops));
        fwd.content = msg.content.clone();
        fwd.language = msg.language.clone().or(fwd.language);
        // How long the caller awaits the result (an accepted task that reports its
        // execution says so in its reply-by): passed on, and kept open as long.
        fwd.reply_by = msg.reply_by;
        let now = rade_acl::Timestamp::now();
        let until = msg.reply_by.as_ref().map(|d| now.until(d.resolve(now)));
        relay.original = msg;
        relay.done = false;
        let rejected = fwd.performative == Performative::RejectProposal;
        ctx.send(fwd);
        if rejected {
            // Nothing follows a rejection.
            self.close(ctx, internal);
            return;
        }
        let t = ctx.platform().timeouts();
        self.arm(ctx, internal, until.map_or(t.result, |u| u + t.response));
    }
}

impl Agent for InterfaceAgent {
    fn handle_message(&mut self, msg: AclMessage, ctx: &mut AgentContext<Self>) {
        // An answer from a local agent in one of our internal conversations.
        if let Some(cid) = msg.conversation_id.clone() {
            if let Some(relay) = self.relays.get_mut(&cid) {
                if relay.done {
                    tracing::warn!(agent = %ctx.aid(), "late answer in relay {cid}: {}", msg.performative);
                    return;
                }
                let mut back = relay.original.reply(msg.performative);
                back.content = msg.content.clone();
                back.language = msg.language.clone().or(back.language);
                back.reply_with = msg.reply_with.clone();
                // Agree and proposals are not the end of the conversation.
                let terminal = !matches!(
                    msg.performative,
                    Performative::Agree | Performative::Propose
                );
                if terminal {
                    relay.done = true;
                }
                // A proposal waits for the caller's decision until its `reply-by` (the
                // local responder sets one), plus the time to pass the decision on.
                let decide_by = (msg.performative == Performative::Propose).then(|| {
                    let t = ctx.platform().timeouts();
                    let now = rade_acl::Timestamp::now();
                    let due = msg.reply_by.as_ref().map(|d| now.until(d.resolve(now)));
                    due.unwrap_or(t.decision) + t.response
                });
                relay.inner_last = Some(msg);
                ctx.send(back);
                if terminal {
                    self.close(ctx, &cid);
                } else if let Some(wait) = decide_by {
                    self.arm(ctx, &cid, wait);
                }
                return;
            }
        }
        // The caller's next message in a relayed conversation (its decision on a proposal,
        // or a cancel): pass it on in the internal conversation.
        if let Some(cid) = msg.conversation_id.clone() {
            let key = (cid, msg.sender_name().to_string());
            if let Some(internal) = self.outer.get(&key).cloned() {
                self.continue_relay(ctx, &internal, msg);
                return;
            }
        }
        if !Self::opening(&msg) {
            // A caller's decision or cancel in a conversation the interface no longer
            // relays (its deadline passed) is answered, so that the caller learns why.
            if matches!(
                msg.performative,
                Performative::AcceptProposal | Performative::RejectProposal | Performative::Cancel
            ) {
                let why = content::reason(
                    None,
                    "unexpected-act",
                    Some("no open conversation: it ended or its deadline passed"),
                );
                self.answer(ctx, &msg, Performative::Failure, why);
                return;
            }
            tracing::warn!(agent = %ctx.aid(), "stray message for the interface: {}", msg.performative);
            return;
        }
        if let Some((performative, text)) = self.admission(&msg) {
            self.answer(ctx, &msg, performative, text);
            return;
        }
        if let Err(reason) = (self.approval)(&msg) {
            self.refused += 1;
            self.answer(
                ctx,
                &msg,
                Performative::Refuse,
                content::reason(None, "unauthorised", Some(&reason)),
            );
            return;
        }
        let Some(target) = self.routes.target(&msg).cloned() else {
            let what = format!(
                "no local agent takes {} in ontology {:?}",
                msg.performative, msg.ontology
            );
            self.answer(
                ctx,
                &msg,
                Performative::Refuse,
                content::reason(None, "unsupported-function", Some(&what)),
            );
            return;
        };
        let internal = ctx.new_conversation_id();
        let mut fwd = msg.clone();
        fwd.sender = Some(ctx.aid().clone());
        fwd.receivers = vec![target];
        fwd.reply_to.clear();
        fwd.conversation_id = Some(internal.clone());
        fwd.reply_with = Some(format!("{internal}.0"));
        if let Some(cid) = &msg.conversation_id {
            self.outer.insert(
                (cid.clone(), msg.sender_name().to_string()),
                internal.clone(),
            );
        }
        self.relays.insert(
            internal.clone(),
            Relay {
                original: msg,
                done: false,
                inner_last: None,
                hops: 0,
                timer: None,
            },
        );
        // Every wait has a deadline: the local agent must answer in time. If the caller
        // waits longer (a subtree search takes as long as its time limit), so does the
        // interface, less the time it allows itself to pass an answer on, so that the
        // caller hears a failure before its own deadline.
        let t = ctx.platform().timeouts();
        let asked = fwd.reply_by.as_ref().map(|d| {
            let now = rade_acl::Timestamp::now();
            now.until(d.resolve(now)).saturating_sub(t.response)
        });
        let wait = (t.response + t.result).max(asked.unwrap_or_default());
        self.arm(ctx, &internal, wait);
        ctx.send(fwd);
    }

    fn handle_timer(&mut self, tag: u64, ctx: &mut AgentContext<Self>) {
        let Some(cid) = self.deadlines.remove(&tag) else {
            return;
        };
        let mut proposed = false;
        if let Some(relay) = self.relays.get_mut(&cid) {
            // It fired: nothing to cancel.
            relay.timer = None;
            proposed = relay
                .inner_last
                .as_ref()
                .is_some_and(|m| m.performative == Performative::Propose);
        }
        if proposed {
            // The caller owed a decision and did not make it in time; the local agent's
            // responder has timed out by itself. Nobody waits for an answer: close.
            tracing::debug!(agent = %ctx.aid(), "relay {cid}: no decision on the proposal in time");
            self.close(ctx, &cid);
            return;
        }
        if let Some(relay) = self.close(ctx, &cid) {
            if !relay.done {
                let why = content::reason(
                    None,
                    "internal-error",
                    Some("the platform's local agent did not answer in time"),
                );
                self.answer(ctx, &relay.original, Performative::Failure, why);
            }
        }
    }
}

#[cfg(test)]
mod admission_tests {
    use super::*;

    fn admit(from: &str, names: &str) -> AclMessage {
        let to = AgentId::new("P3-interface@ap");
        let act =
            rade_acl::Expr::parse(&format!("(admit :names (sequence {names}))")).expect("parses");
        AclMessage::new(Performative::Request)
            .with_sender(AgentId::new(from))
            .with_receiver(to.clone())
            .with_ontology(rade_ontology::lending::LENDING_ONTOLOGY)
            .with_language(content::SL0)
            .with_content(content::content_of([content::action(&to, act)]))
    }

    #[test]
    fn only_the_owner_says_whom_a_lent_platform_admits() {
        let admitted = Admitted::new(["OP2", "P3"]);
        let i = InterfaceAgent::owned_by("OP2", admitted.clone(), Routes::default());
        // Another operator (or a platform) cannot admit itself.
        let (p, why) = i
            .admission(&admit("OP1-delegation@ap", "OP1 P1"))
            .expect("an admit");
        assert_eq!(p, Performative::Refuse);
        assert!(why.contains("owner OP2"), "{why}");
        assert!(!admitted.admits("OP1-delegation@ap"));
        let (p, _) = i
            .admission(&admit("OP2x-lending@ap", "OP1"))
            .expect("an admit");
        assert_eq!(
            p,
            Performative::Refuse,
            "a station whose name only starts like OP2's"
        );
        // The owner's lender can.
        let (p, _) = i
            .admission(&admit("OP2-lending@ap", "OP1 P1"))
            .expect("an admit");
        assert_eq!(p, Performative::Inform);
        assert!(admitted.admits("OP1-delegation@ap") && admitted.admits("P1-resource@ap"));
        // An admit naming nobody says so; other requests go the usual way.
        let (p, why) = i.admission(&admit("OP2-lending@ap", "")).expect("an admit");
        assert_eq!(p, Performative::Refuse);
        assert!(why.contains("nobody"), "{why}");
        let other = AclMessage::new(Performative::Request)
            .with_sender(AgentId::new("OP2-lending@ap"))
            .with_ontology("rade-delegation")
            .with_content("((action (agent-identifier :name P3-interface@ap) (bid)))");
        assert!(i.admission(&other).is_none());
        // An interface nobody owns takes no admit at all.
        let plain = InterfaceAgent::new(approve_all(), Routes::default());
        assert!(plain.admission(&admit("OP2-lending@ap", "OP1")).is_none());
    }
}

#[cfg(test)]
mod admitted_tests {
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
