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

use std::collections::HashMap;

use rade_acl::{content, AclMessage, AgentId, Performative};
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
            refused: 0,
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
        relay.original = msg;
        relay.done = false;
        let rejected = fwd.performative == Performative::RejectProposal;
        ctx.send(fwd);
        if rejected {
            // Nothing follows a rejection.
            self.close(ctx, internal);
            return;
        }
        let t = ctx.platform().timeouts().result;
        self.arm(ctx, internal, t);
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
