//! The delegatee's side of the Delegation Protocol: a `cfp` taken, the platform's own nodes
//! booked with its resource agent, the sub-TSTs of children on other platforms delegated
//! recursively, the proposal, and on acceptance the tasks handed to the execution agent.

use std::collections::HashMap;

use rade_acl::protocol::Decision;
use rade_acl::{content, AclMessage, Performative, Protocol};
use rade_allocate::Entry;
use rade_ontology::delegation::{
    delegate_act, delegated_content, proposal_content, read_proposal, DelegateAct,
};
use rade_ontology::execution::WAIT_STEP;
use rade_ontology::names;
use rade_ontology::resource::{book_for, request, ONTOLOGY};
use rade_runtime::{AgentContext, InitiatorHandler, Reply, ResponderHandler};
use rade_tst::Node;
use std::time::Duration;

use super::delegate::same_allocation;
use super::{Delegated, DelegationAgent, Item};

impl DelegationAgent {
    /// A `cfp` `(delegate ...)`: plan the bookings and sub-delegations of the sub-TST.
    pub(super) fn take_cfp(&mut self, ctx: &mut AgentContext<Self>, cfp: &AclMessage) -> Reply {
        let Some(me) = self.platform.clone() else {
            return Reply::Refuse(content::reason(
                None,
                "unsupported-function",
                Some("an operator station takes no tasks"),
            ));
        };
        let (action, act) = match content::read_request(cfp.content.as_deref().unwrap_or("")) {
            Ok(x) => x,
            Err(why) => return Reply::NotUnderstood(why),
        };
        let parsed = DelegateAct::from_act(&act);
        let mission = parsed
            .as_ref()
            .ok()
            .and_then(|d| d.mission.clone())
            .unwrap_or_else(|| cfp.conversation_id.clone().unwrap_or_default());
        let execute = parsed.as_ref().is_ok_and(|d| d.execute);
        let parsed = parsed.map(|d| (d.tst, d.entries));
        let (tst, entries) = match parsed {
            Ok(x) => x,
            Err(why) => {
                return Reply::Refuse(content::reason(
                    Some(&action),
                    "unrecognised-value",
                    Some(&why),
                ))
            }
        };
        let by_name: HashMap<&str, &Entry> = entries.iter().map(|e| (e.node.as_str(), e)).collect();
        // Walk the sub-TST depth-first: own nodes are booked, a child on another platform is
        // delegated with its whole sub-TST.
        let mut items = Vec::new();
        let mut stack: Vec<&Node> = vec![&tst];
        while let Some(n) = stack.pop() {
            let Some(e) = by_name.get(n.name.as_str()) else {
                return Reply::Refuse(content::reason(
                    Some(&action),
                    "unrecognised-value",
                    Some(&format!("the allocation has no entry for {}", n.name)),
                ));
            };
            if e.platform != me {
                if n.name == tst.name {
                    return Reply::Refuse(content::reason(
                        Some(&action),
                        "unrecognised-value",
                        Some(&format!(
                            "{} is allocated to {}, not to {me}",
                            n.name, e.platform
                        )),
                    ));
                }
                items.push(Item::Delegate {
                    root: n.name.clone(),
                    tst: rade_tst::print(n),
                });
                continue;
            }
            // The node without its children: what the booking request describes.
            let described =
                rade_ontology::resource::read_task(&n.name, &rade_ontology::resource::task_expr(n))
                    .unwrap_or_else(|_| Node::new(n.name.clone(), n.task.clone()));
            items.push(Item::Book((*e).clone(), Box::new(described)));
            for c in n.children().into_iter().rev() {
                stack.push(c);
            }
        }
        let id = self.id();
        self.delegated.insert(
            id,
            Delegated {
                cid: cfp.conversation_id.clone().unwrap_or_default(),
                initiator: cfp.sender_name().to_string(),
                mission,
                tst,
                entries,
                items,
                next: 0,
                proposed: Vec::new(),
                booked: Vec::new(),
                children: Vec::new(),
                outstanding: 0,
                failed: None,
                accepted: false,
                action,
                execute,
                within: rade_ontology::execution::WAIT_STEP,
                outcome: None,
                child_failed: None,
            },
        );
        self.work(id, ctx);
        Reply::Later
    }

    /// Does the next item of delegation `id`, or proposes when all are done.
    pub(super) fn work(&mut self, id: u64, ctx: &mut AgentContext<Self>) {
        let me = self.platform.clone().unwrap_or_default();
        let Some(d) = self.delegated.get_mut(&id) else {
            return;
        };
        if let Some(why) = d.failed.clone() {
            self.abandon(id, ctx, &why);
            return;
        }
        let Some(item) = d.items.get(d.next) else {
            let reply = Reply::Propose(proposal_content(&d.proposed));
            let (cid, initiator) = (d.cid.clone(), d.initiator.clone());
            if let Err(e) = ctx.respond(&cid, &initiator, reply) {
                tracing::warn!(agent = %ctx.aid(), "cannot propose: {e}");
                self.abandon(id, ctx, "the delegator's conversation is over");
            }
            return;
        };
        d.next += 1;
        match item {
            Item::Book(e, node) => {
                let to = Self::aid(ctx, &names::resource(&me));
                let msg = request(&to, book_for(&d.mission, node, e.start, e.end));
                let e = e.clone();
                if let Err(err) = ctx.initiate(Protocol::Request, msg, Booked { id, entry: e }) {
                    self.item_failed(id, ctx, &format!("booking: {err}"));
                }
            }
            Item::Delegate { root, tst } => {
                let Some(platform) = d
                    .entries
                    .iter()
                    .find(|e| &e.node == root)
                    .map(|e| e.platform.clone())
                else {
                    return;
                };
                // The child's sub-TST's entries.
                let sub = match rade_tst::parse(tst) {
                    Ok(t) => t,
                    Err(e) => {
                        let why = format!("cannot re-read the sub-TST of {root}: {e}");
                        self.item_failed(id, ctx, &why);
                        return;
                    }
                };
                let names_in: std::collections::HashSet<&str> =
                    sub.walk().into_iter().map(|n| n.name.as_str()).collect();
                let entries: Vec<Entry> = d
                    .entries
                    .iter()
                    .filter(|e| names_in.contains(e.node.as_str()))
                    .cloned()
                    .collect();
                let to = Self::aid(ctx, &names::interface(&platform));
                let cfp = AclMessage::new(Performative::Cfp)
                    .with_receiver(to.clone())
                    .with_protocol("fipa-contract-net")
                    .with_language(content::SL0)
                    .with_ontology(ONTOLOGY)
                    .with_content(content::content_of([content::action(
                        &to,
                        delegate_act(&sub, &entries, Some(&d.mission), d.execute),
                    )]));
                match ctx.initiate(
                    Protocol::ContractNet,
                    cfp,
                    Child {
                        id,
                        offered: entries,
                    },
                ) {
                    Ok(cid) => d.children.push(cid),
                    Err(err) => self.item_failed(id, ctx, &format!("sub-delegation: {err}")),
                }
            }
        }
    }

    pub(super) fn item_failed(&mut self, id: u64, ctx: &mut AgentContext<Self>, why: &str) {
        if let Some(d) = self.delegated.get_mut(&id) {
            if d.accepted && d.execute {
                // The final answer reports the execution: it waits for the rest.
                d.child_failed.get_or_insert_with(|| why.to_string());
                self.part_done(id, ctx);
                return;
            }
            if d.accepted {
                // After acceptance a failure ends the conversation with failure.
                let (cid, initiator) = (d.cid.clone(), d.initiator.clone());
                self.delegated.remove(&id);
                let reply = Reply::Failure(content::reason(None, "internal-error", Some(why)));
                let _ = ctx.respond(&cid, &initiator, reply);
                return;
            }
            d.failed.get_or_insert_with(|| why.to_string());
        }
        self.work(id, ctx);
    }

    /// Undoes delegation `id` (bookings, sub-delegations) and refuses, if it has not
    /// proposed yet.
    pub(super) fn abandon(&mut self, id: u64, ctx: &mut AgentContext<Self>, why: &str) {
        let Some(d) = self.delegated.remove(&id) else {
            return;
        };
        self.undo(&d, ctx);
        let reply = Reply::Refuse(content::reason(None, "delegation-failed", Some(why)));
        let _ = ctx.respond(&d.cid, &d.initiator, reply);
    }

    pub(super) fn undo(&mut self, d: &Delegated, ctx: &mut AgentContext<Self>) {
        let me = self.platform.clone().unwrap_or_default();
        for cid in &d.children {
            let _ = ctx.award(cid, |_| Decision::Reject(None));
        }
        let to = Self::aid(ctx, &names::resource(&me));
        for node in &d.booked {
            let act = rade_ontology::resource::unbook_act(&d.mission, node);
            let _ = ctx.initiate(Protocol::Request, request(&to, act), Quiet);
        }
    }

    /// The proposal was accepted (the accept's reply-by, if any, is how long the
    /// delegator awaits the result): the children's proposals are accepted, the sub-TST
    /// handed over, and, with `:execute`, its execution awaited for the final answer.
    pub(super) fn accepted(
        &mut self,
        id: u64,
        result_within: Option<Duration>,
        ctx: &mut AgentContext<Self>,
    ) -> Reply {
        let me = self.platform.clone().unwrap_or_default();
        let Some(d) = self.delegated.get_mut(&id) else {
            return Reply::Failure(content::reason(
                None,
                "internal-error",
                Some("unknown delegation"),
            ));
        };
        d.accepted = true;
        if let Some(w) = result_within {
            d.within = w;
        }
        // One hand-over: the sub-TST with its allocation, for the execution agent; with
        // `:execute` also its end, awaited from the execution agent.
        d.outstanding = d.children.len() + if d.execute { 2 } else { 1 };
        let children = d.children.clone();
        // Each level waits a step less than the one above it, as the starts do.
        let below = d.within.saturating_sub(WAIT_STEP).max(WAIT_STEP);
        let execute = d.execute;
        for cid in &children {
            if execute {
                if let Err(e) = ctx.set_result_within(cid, below) {
                    tracing::warn!(agent = %ctx.aid(), "sub-delegation: {e}");
                }
            }
            if let Err(e) = ctx.award(cid, |_| Decision::Accept(None)) {
                tracing::warn!(agent = %ctx.aid(), "accept sub-delegation: {e}");
            }
        }
        let Some(d) = self.delegated.get_mut(&id) else {
            return Reply::Later;
        };
        let to = Self::aid(ctx, &names::execution(&me));
        let mut entries = d.entries.clone();
        // The booked parameters (a speed) are what the platform executes with.
        for e in &mut entries {
            if let Some(p) = d.proposed.iter().find(|p| p.node == e.node) {
                e.parameters = p.parameters.clone();
            }
        }
        let msg = rade_ontology::execution::hand_over(&to, &d.mission, &d.tst, &entries);
        if let Err(err) = ctx.initiate(Protocol::Request, msg, Handed { id }) {
            tracing::warn!(agent = %ctx.aid(), "hand-over: {err}");
        }
        if self.delegated.get(&id).map_or(0, |d| d.outstanding) == 0 {
            self.delegated.remove(&id);
            return Reply::Inform(String::new());
        }
        Reply::Later
    }

    /// The sub-TST was handed over: with `:execute`, its end is asked for.
    fn handed(&mut self, id: u64, ctx: &mut AgentContext<Self>) {
        let me = self.platform.clone().unwrap_or_default();
        if let Some(d) = self.delegated.get(&id).filter(|d| d.execute) {
            let to = Self::aid(ctx, &names::execution(&me));
            let act = rade_ontology::execution::await_node_act(&d.mission, &d.tst.name);
            let msg = rade_ontology::execution::request(&to, act, d.within);
            if let Err(e) = ctx.initiate(Protocol::Request, msg, Awaited { id }) {
                self.ended(
                    id,
                    Err(format!("cannot await the execution: {e}")),
                    Vec::new(),
                    ctx,
                );
            }
        }
        self.part_done(id, ctx);
    }

    /// The sub-TST's root ended (or failed, or could not be awaited).
    fn ended(
        &mut self,
        id: u64,
        outcome: rade_allocate::NodeOutcome,
        executed: Vec<rade_allocate::Executed>,
        ctx: &mut AgentContext<Self>,
    ) {
        if let Some(d) = self.delegated.get_mut(&id) {
            d.outcome.get_or_insert((outcome, executed));
        }
        self.part_done(id, ctx);
    }

    /// One accepted part (a child's final answer, the hand-over, the execution's end) is
    /// done: once all are, the final answer.
    pub(super) fn part_done(&mut self, id: u64, ctx: &mut AgentContext<Self>) {
        let Some(d) = self.delegated.get_mut(&id) else {
            return;
        };
        d.outstanding = d.outstanding.saturating_sub(1);
        if d.outstanding > 0 {
            return;
        }
        let Some(d) = self.delegated.remove(&id) else {
            return;
        };
        let reply = if !d.execute {
            Reply::Inform(delegated_content())
        } else {
            let root = d.tst.name.clone();
            let (outcome, executed) = d
                .outcome
                .unwrap_or_else(|| (Err("its execution was not reported".into()), Vec::new()));
            let outcome = match (outcome, d.child_failed) {
                (Ok(_), Some(why)) => Err(why),
                (o, _) => o,
            };
            let value = rade_ontology::execution::outcome_expr(&root, &outcome, &executed);
            match outcome {
                Ok(_) => Reply::Inform(content::result(&d.action, value)),
                Err(_) => Reply::Failure(content::content_of([d.action.clone(), value])),
            }
        };
        if let Err(e) = ctx.respond(&d.cid, &d.initiator, reply) {
            tracing::warn!(agent = %ctx.aid(), "cannot answer the delegation: {e}");
        }
    }

    pub(super) fn find_delegated(&self, cid: &str, initiator: &str) -> Option<u64> {
        self.delegated
            .iter()
            .find(|(_, d)| d.cid == cid && d.initiator == initiator)
            .map(|(id, _)| *id)
    }
}

/// A booking of an own node.
pub(super) struct Booked {
    id: u64,
    entry: Entry,
}

impl InitiatorHandler<DelegationAgent> for Booked {
    fn handle_inform(
        &mut self,
        a: &mut DelegationAgent,
        m: &AclMessage,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        // The values the platform gave the node's parameters go into the proposal.
        let mut entry = self.entry.clone();
        match rade_ontology::resource::read_booked(m.content.as_deref().unwrap_or("")) {
            Ok(p) => entry.parameters = p,
            Err(why) => {
                tracing::warn!(agent = %ctx.aid(), "booking {}: {why}", entry.node);
            }
        }
        if let Some(d) = a.delegated.get_mut(&self.id) {
            d.booked.push(entry.node.clone());
            d.proposed.push(entry);
        }
        a.work(self.id, ctx);
    }
    fn handle_no_result(
        &mut self,
        a: &mut DelegationAgent,
        why: &str,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        let why = format!("{} cannot be booked: {why}", self.entry.node);
        a.item_failed(self.id, ctx, &why);
    }
}

/// A sub-delegation to another platform (decided when our own delegator decides).
pub(super) struct Child {
    id: u64,
    offered: Vec<Entry>,
}

impl InitiatorHandler<DelegationAgent> for Child {
    fn decides_later(&self) -> bool {
        true
    }
    fn handle_propose(
        &mut self,
        a: &mut DelegationAgent,
        m: &AclMessage,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        match read_proposal(m.content.as_deref().unwrap_or("")) {
            Ok(entries) if same_allocation(&entries, &self.offered) => {
                if let Some(d) = a.delegated.get_mut(&self.id) {
                    d.proposed.extend(entries);
                }
                a.work(self.id, ctx);
            }
            Ok(_) => a.item_failed(self.id, ctx, "a sub-delegation proposed another allocation"),
            Err(e) => a.item_failed(self.id, ctx, &format!("an unreadable sub-proposal: {e}")),
        }
    }
    fn handle_inform(
        &mut self,
        a: &mut DelegationAgent,
        _: &AclMessage,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        a.part_done(self.id, ctx);
    }
    fn handle_no_result(
        &mut self,
        a: &mut DelegationAgent,
        why: &str,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        a.item_failed(self.id, ctx, why);
    }
}

/// A task handed to the execution agent.
pub(super) struct Handed {
    id: u64,
}

impl InitiatorHandler<DelegationAgent> for Handed {
    fn handle_inform(
        &mut self,
        a: &mut DelegationAgent,
        _: &AclMessage,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        a.handed(self.id, ctx);
    }
    fn handle_no_result(
        &mut self,
        a: &mut DelegationAgent,
        why: &str,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        let why = format!("hand-over: {why}");
        if a.delegated.get(&self.id).is_some_and(|d| d.execute) {
            // Nothing to await either.
            a.ended(self.id, Err(why), Vec::new(), ctx);
            a.part_done(self.id, ctx);
            return;
        }
        a.item_failed(self.id, ctx, &why);
    }
}

/// The end of the handed-over sub-TST, awaited from this platform's execution agent
/// (`await-node`), for the Delegation Protocol's final answer.
pub(super) struct Awaited {
    id: u64,
}

impl Awaited {
    fn answered(
        &self,
        a: &mut DelegationAgent,
        m: &AclMessage,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        let text = m.content.as_deref().unwrap_or("");
        let (outcome, executed) = match rade_ontology::execution::read_outcome(text) {
            Ok((_, o, ex)) => (o, ex),
            Err(_) => (
                Err(format!("{} could not be awaited: {text}", m.sender_name())),
                Vec::new(),
            ),
        };
        a.ended(self.id, outcome, executed, ctx);
    }
}

impl InitiatorHandler<DelegationAgent> for Awaited {
    fn handle_inform(
        &mut self,
        a: &mut DelegationAgent,
        m: &AclMessage,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        self.answered(a, m, ctx);
    }
    fn handle_failure(
        &mut self,
        a: &mut DelegationAgent,
        m: &AclMessage,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        self.answered(a, m, ctx);
    }
    fn handle_no_result(
        &mut self,
        a: &mut DelegationAgent,
        why: &str,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        a.ended(
            self.id,
            Err(format!("the execution's end: {why}")),
            Vec::new(),
            ctx,
        );
    }
}

/// A request whose answer only matters in the log (unbooking after a failure).
pub(super) struct Quiet;

impl InitiatorHandler<DelegationAgent> for Quiet {
    fn handle_failure(
        &mut self,
        _: &mut DelegationAgent,
        m: &AclMessage,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        tracing::warn!(agent = %ctx.aid(), "{}", m.content.as_deref().unwrap_or(""));
    }
}

pub(super) struct Delegations;

impl ResponderHandler<DelegationAgent> for Delegations {
    fn prepare_response(
        &mut self,
        a: &mut DelegationAgent,
        opening: &AclMessage,
        ctx: &mut AgentContext<DelegationAgent>,
    ) -> Reply {
        a.take_cfp(ctx, opening)
    }
    fn handle_accept_proposal(
        &mut self,
        a: &mut DelegationAgent,
        opening: &AclMessage,
        accept: &AclMessage,
        ctx: &mut AgentContext<DelegationAgent>,
    ) -> Reply {
        let cid = opening.conversation_id.clone().unwrap_or_default();
        // How long the delegator awaits the result, if it says.
        let within = accept.reply_by.map(|t| {
            let now = rade_acl::Timestamp::now();
            now.until(t.resolve(now))
        });
        match a.find_delegated(&cid, opening.sender_name()) {
            Some(id) => a.accepted(id, within, ctx),
            None => Reply::Failure(content::reason(
                None,
                "internal-error",
                Some("unknown delegation"),
            )),
        }
    }
    fn handle_reject_proposal(
        &mut self,
        a: &mut DelegationAgent,
        opening: &AclMessage,
        _: &AclMessage,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        let cid = opening.conversation_id.clone().unwrap_or_default();
        if let Some(id) = a.find_delegated(&cid, opening.sender_name()) {
            if let Some(d) = a.delegated.remove(&id) {
                a.undo(&d, ctx);
            }
        }
    }
    fn handle_timeout(
        &mut self,
        a: &mut DelegationAgent,
        opening: &AclMessage,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        // No decision in time: as a rejection.
        let cid = opening.conversation_id.clone().unwrap_or_default();
        if let Some(id) = a.find_delegated(&cid, opening.sender_name()) {
            if let Some(d) = a.delegated.remove(&id) {
                tracing::warn!(agent = %ctx.aid(), "no decision on delegation {cid}; bookings undone");
                a.undo(&d, ctx);
            }
        }
    }
}
