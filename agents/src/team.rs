//! Setting up a team on an agent platform, and counting its messages as the thesis does.
//!
//! [`spawn_platform`] starts one platform's four agents (section 5.3.1), named by
//! [`names`]: the interface agent (routes Delegation Protocol `cfp`s to the delegation
//! agent, every other request of the delegation ontology to the resource agent), the
//! resource agent (its capabilities registered in the DF), the delegation agent and the
//! execution agent. [`spawn_operator`] starts an operator station: a delegation agent that
//! only delegates, behind an interface. [`spawn_team`] starts both for a whole model. The
//! model is only where the platforms' own agents read their specifications from: every
//! delegation agent knows the other platforms from their DF descriptions alone.
//!
//! This module is the one composition root that knows every agent: the agents themselves
//! know each other only through the messages of `rade-ontology`. It gives each platform
//! its DisCSP host ([`DisCspHost`], which starts the platform's node of every check in the
//! platform's process) and each operator station that lends platforms its lender
//! ([`spawn_lender`]).
//!
//! [`MessageCounts::of`] counts a sniffed trace as section 7.1 does: only messages between
//! agents of different platforms, by kind (auction, delegation, constraint), plus the
//! capability lookups (with the DF, which belongs to no platform) and the resource-database
//! and execution messages kept inside each platform, so that every message is accounted for.

use std::collections::HashMap;
use std::sync::Arc;

use rade_acl::{content, AclMessage, AgentId, Performative};
use rade_runtime::{AmsError, Platform};
use serde::Serialize;

use rade_allocate::PlatformModel;
use rade_ontology::lending::LENDING_ONTOLOGY;
use rade_ontology::names;
use rade_ontology::resource::ONTOLOGY;

use crate::delegation::{DelegationAgent, TeamKnowledge};
use crate::discsp::DisCspHost;
use crate::execution::{AsPlanned, ExecutionAgent, LegacySystem};
use crate::interface::{Admitted, Approval, InterfaceAgent, Routes};
use crate::lending::LendingAgent;
use crate::resource::{Publish, ResourceAgent};

/// Starts the agents of platform `p` of `model` on `agent_platform`; `approval` is its
/// owner's policy for requests from other platforms, `publish` what its resource agent
/// publishes about it in the DF. Its resource agent consults only platform `p` of `model`;
/// its delegation agent knows the others only from the DF, through `knowledge`; its
/// execution agent runs elementary actions with `legacy`. Returns the interface's id.
pub fn spawn_platform<M: PlatformModel + 'static>(
    agent_platform: &Platform,
    model: Arc<M>,
    knowledge: Arc<dyn TeamKnowledge>,
    p: usize,
    approval: Approval,
    publish: Publish,
    legacy: Box<dyn LegacySystem>,
) -> Result<AgentId, AmsError> {
    spawn_platform_behind(
        agent_platform,
        model,
        knowledge,
        p,
        publish,
        legacy,
        |routes| InterfaceAgent::new(approval, routes),
    )
}

/// [`spawn_platform`] for a platform that station `owner` may lend: at first its interface
/// takes requests from `owner`'s agents and its own only, and `owner`'s lender extends
/// that by `(admit ...)` ([`InterfaceAgent::owned_by`], [`spawn_lender`]).
pub fn spawn_owned_platform<M: PlatformModel + 'static>(
    agent_platform: &Platform,
    model: Arc<M>,
    knowledge: Arc<dyn TeamKnowledge>,
    p: usize,
    owner: &str,
    publish: Publish,
    legacy: Box<dyn LegacySystem>,
) -> Result<AgentId, AmsError> {
    let admitted = Admitted::new([owner.to_string(), model.name(p).to_string()]);
    spawn_platform_behind(
        agent_platform,
        model,
        knowledge,
        p,
        publish,
        legacy,
        |routes| InterfaceAgent::owned_by(owner, admitted, routes),
    )
}

fn spawn_platform_behind<M: PlatformModel + 'static>(
    agent_platform: &Platform,
    model: Arc<M>,
    knowledge: Arc<dyn TeamKnowledge>,
    p: usize,
    publish: Publish,
    legacy: Box<dyn LegacySystem>,
    interface: impl FnOnce(Routes) -> InterfaceAgent,
) -> Result<AgentId, AmsError> {
    let id = model.name(p).to_string();
    let resource = agent_platform.spawn_on(
        &id,
        &names::resource(&id),
        ResourceAgent::new(model.clone(), p).publishing(publish),
    )?;
    agent_platform.spawn_on(&id, &names::discsp_host(&id), DisCspHost::new(&id))?;
    let execution = agent_platform.spawn_on(
        &id,
        &names::execution(&id),
        ExecutionAgent::with_legacy(legacy),
    )?;
    let delegation = agent_platform.spawn_on(
        &id,
        &names::delegation(&id),
        DelegationAgent::new(knowledge, Some(id.clone())),
    )?;
    agent_platform.spawn_on(
        &id,
        &names::interface(&id),
        interface(
            Routes::default()
                .route(ONTOLOGY, Some(Performative::Cfp), delegation.clone())
                .route(
                    rade_ontology::subtree::ALLOCATION_ONTOLOGY,
                    Some(Performative::Request),
                    delegation,
                )
                .route(ONTOLOGY, Some(Performative::Request), resource)
                .route(
                    rade_ontology::execution::EXECUTION_ONTOLOGY,
                    Some(Performative::Request),
                    execution,
                ),
        ),
    )
}

/// Starts every platform of `model` (platform `p` with the owner's policy `approval(p)`,
/// publishing its whole specification) and an operator station named `operator`; returns
/// the operator's delegation agent, which the user asks to allocate. `knowledge` is how
/// the delegation agents make a team model of what the platforms publish (for the carrier
/// benchmark `rade_platforms::told::CarrierKnowledge`).
pub fn spawn_team<M: PlatformModel + 'static>(
    agent_platform: &Platform,
    model: Arc<M>,
    knowledge: Arc<dyn TeamKnowledge>,
    approval: impl Fn(usize) -> Approval,
    operator: &str,
) -> Result<AgentId, AmsError> {
    spawn_team_publishing(
        agent_platform,
        model,
        knowledge,
        approval,
        |_| Publish::Specification,
        operator,
    )
}

/// [`spawn_team`] with platform `p` publishing `publish(p)`.
pub fn spawn_team_publishing<M: PlatformModel + 'static>(
    agent_platform: &Platform,
    model: Arc<M>,
    knowledge: Arc<dyn TeamKnowledge>,
    approval: impl Fn(usize) -> Approval,
    publish: impl Fn(usize) -> Publish,
    operator: &str,
) -> Result<AgentId, AmsError> {
    spawn_team_with(
        agent_platform,
        model,
        knowledge,
        approval,
        publish,
        |_| Box::new(AsPlanned),
        operator,
    )
}

/// [`spawn_team_publishing`] with platform `p`'s actions run by `legacy(p)` (for example
/// `rade_platforms::legacy`'s simulated UAVs, with faults).
pub fn spawn_team_with<M: PlatformModel + 'static>(
    agent_platform: &Platform,
    model: Arc<M>,
    knowledge: Arc<dyn TeamKnowledge>,
    approval: impl Fn(usize) -> Approval,
    publish: impl Fn(usize) -> Publish,
    legacy: impl Fn(usize) -> Box<dyn LegacySystem>,
    operator: &str,
) -> Result<AgentId, AmsError> {
    for p in 0..model.platforms() {
        spawn_platform(
            agent_platform,
            model.clone(),
            knowledge.clone(),
            p,
            approval(p),
            publish(p),
            legacy(p),
        )?;
    }
    spawn_operator(agent_platform, operator, knowledge)
}

/// Starts an operator station named `name`: its delegation agent (which the operator asks
/// to allocate TSTs; it knows the platforms from the DF through `knowledge`) and an
/// interface that refuses every request (it takes no tasks). Returns the delegation
/// agent's id.
pub fn spawn_operator(
    agent_platform: &Platform,
    name: &str,
    knowledge: Arc<dyn TeamKnowledge>,
) -> Result<AgentId, AmsError> {
    spawn_operator_with(
        agent_platform,
        name,
        knowledge,
        crate::delegation::operator::approve_everything(),
    )
}

/// [`spawn_operator`] whose delegator asks `judge` about every proposal before it is
/// executed (approve, reject, or reject and add a deadline:
/// [`crate::delegation::Verdict`]).
pub fn spawn_operator_with(
    agent_platform: &Platform,
    name: &str,
    knowledge: Arc<dyn TeamKnowledge>,
    judge: crate::delegation::Judge,
) -> Result<AgentId, AmsError> {
    agent_platform.spawn_on(
        name,
        &names::interface(name),
        InterfaceAgent::new(
            Box::new(|_| Err("an operator station takes no tasks".into())),
            Routes::default(),
        ),
    )?;
    agent_platform.spawn_on(
        name,
        &names::delegation(name),
        DelegationAgent::new(knowledge, None).with_judge(judge),
    )
}

/// Starts operator station `name`'s lender and an interface that routes lending requests
/// to it (and refuses everything else): other operators borrow `platforms` through it.
pub fn spawn_lender(
    agent_platform: &Platform,
    name: &str,
    platforms: Vec<String>,
) -> Result<AgentId, AmsError> {
    let lender = agent_platform.spawn_on(
        name,
        &format!("{name}-lending"),
        LendingAgent::new(platforms),
    )?;
    agent_platform.spawn_on(
        name,
        &names::interface(name),
        InterfaceAgent::new(
            Box::new(|_| Ok(())),
            Routes::default().route(LENDING_ONTOLOGY, None, lender.clone()),
        ),
    )
}

/// Messages by kind, as section 7.1 counts them (between different platforms) and the rest.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, serde::Deserialize)]
pub struct MessageCounts {
    /// Auction messages between platforms (bid requests and answers).
    pub auction: u64,
    /// Delegation Protocol messages between platforms.
    pub delegation: u64,
    /// Constraint (DisCSP) messages between platforms.
    pub constraint: u64,
    /// Of `constraint`, those between the DisCSP node agents of a check (the algorithm's
    /// and its termination detection's). Their number depends on the order in which
    /// messages arrive, so it can differ between runs whose nodes run in parallel (on
    /// several threads or processes); the rest of `constraint` (gathering the platforms'
    /// constraints, starting the nodes, results and verdicts) does not.
    #[serde(default)]
    pub discsp_nodes: u64,
    /// Capability lookups: messages with the DF.
    pub lookup: u64,
    /// Messages inside a platform (interface relays, bookings, execution hand-overs).
    pub local: u64,
    /// Everything else (the operator's request to its own delegator, the AMS).
    pub other: u64,
}

impl std::ops::AddAssign for MessageCounts {
    fn add_assign(&mut self, o: MessageCounts) {
        self.auction += o.auction;
        self.delegation += o.delegation;
        self.constraint += o.constraint;
        self.discsp_nodes += o.discsp_nodes;
        self.lookup += o.lookup;
        self.local += o.local;
        self.other += o.other;
    }
}

impl MessageCounts {
    /// The section 7.1 total: auction + delegation + constraint between platforms.
    pub fn between_platforms(&self) -> u64 {
        self.auction + self.delegation + self.constraint
    }

    /// Counts a trace (messages in the order sent).
    pub fn of(trace: &[AclMessage]) -> MessageCounts {
        let mut c = MessageCounter::default();
        for m in trace {
            c.add(m);
        }
        c.counts
    }
}

/// Counts messages as they are routed (see [`MessageCounter::attach`]), without keeping them.
#[derive(Debug, Default)]
pub struct MessageCounter {
    /// Conversation id → kind, from the message that opened it: the newest conversations.
    kinds: HashMap<String, Kind>,
    /// The generation before `kinds`, still looked up. When `kinds` fills up it becomes
    /// this one and the one before is dropped, so a long run's memory stays bounded; only a
    /// conversation that outlives [`KIND_GENERATION`] newer ones is classified again from
    /// its next message.
    older: HashMap<String, Kind>,
    pub counts: MessageCounts,
}

/// How many conversations one generation of [`MessageCounter`]'s kinds holds.
pub const KIND_GENERATION: usize = 1 << 16;

impl MessageCounter {
    /// Counts every message `agent_platform` routes from now on. With agents in several
    /// processes, each process counts the messages its own agents send (those that came in
    /// from another process were counted there), while still learning each conversation's
    /// kind from its opening message whichever process sent it: the counts of all the
    /// processes add up to those of the same run in one process.
    pub fn attach(agent_platform: &Platform) -> Arc<std::sync::Mutex<MessageCounter>> {
        let counter = Arc::new(std::sync::Mutex::new(MessageCounter::default()));
        let c = counter.clone();
        agent_platform.observe_directed(move |m, inbound| {
            if let Ok(mut c) = c.lock() {
                if inbound {
                    c.learn(m);
                } else {
                    c.add(m);
                }
            }
        });
        counter
    }

    /// Learns the kind of `m`'s conversation, if it opens one, without counting it.
    pub fn learn(&mut self, m: &AclMessage) {
        if let Some(cid) = m.conversation_id.as_deref() {
            if self
                .kinds
                .get(cid)
                .or_else(|| self.older.get(cid))
                .is_none()
            {
                if self.kinds.len() >= KIND_GENERATION {
                    self.older = std::mem::take(&mut self.kinds);
                }
                self.kinds.insert(cid.to_string(), Kind::of(m));
            }
        }
    }

    /// Counts one message.
    pub fn add(&mut self, m: &AclMessage) {
        let c = &mut self.counts;
        let kind = match m.conversation_id.as_deref() {
            Some(cid) => match self.kinds.get(cid).or_else(|| self.older.get(cid)) {
                Some(k) => *k,
                None => {
                    let k = Kind::of(m);
                    if self.kinds.len() >= KIND_GENERATION {
                        self.older = std::mem::take(&mut self.kinds);
                    }
                    self.kinds.insert(cid.to_string(), k);
                    k
                }
            },
            None => Kind::of(m),
        };
        let from = names::platform_of(m.sender_name());
        for r in &m.receivers {
            match (from, names::platform_of(&r.name)) {
                (Some(a), Some(b)) if a != b => match kind {
                    Kind::Auction => c.auction += 1,
                    Kind::Delegation => c.delegation += 1,
                    Kind::Constraint => {
                        c.constraint += 1;
                        if names::is_discsp_node(m.sender_name()) && names::is_discsp_node(&r.name)
                        {
                            c.discsp_nodes += 1;
                        }
                    }
                    Kind::Lookup | Kind::Other => c.other += 1,
                },
                (Some(_), Some(_)) => c.local += 1,
                // A platform's agent and the DF.
                (Some(_), None) | (None, Some(_)) if kind == Kind::Lookup => c.lookup += 1,
                _ => c.other += 1,
            }
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Auction,
    Delegation,
    Constraint,
    Lookup,
    Other,
}

impl Kind {
    fn of(m: &AclMessage) -> Kind {
        // (The content is scanned, not parsed: see `act_head`.)
        match m.ontology.as_deref() {
            Some(rade_ontology::discsp::ONTOLOGY) => return Kind::Constraint,
            Some(o) if o.eq_ignore_ascii_case(content::AGENT_MANAGEMENT) => {
                let to_df = m.receivers.iter().any(|r| r.name.starts_with("df@"));
                let search = act_head(m.content.as_deref().unwrap_or("")) == Some("search")
                    || m.performative == Performative::Subscribe;
                // A search of the DF (or a standing one: the delegators' subscription to
                // the team's entries) is a lookup; registrations are not.
                return if to_df && search {
                    Kind::Lookup
                } else {
                    Kind::Other
                };
            }
            // Allocating a delegated subtree is part of delegating it.
            Some(rade_ontology::subtree::ALLOCATION_ONTOLOGY) => return Kind::Delegation,
            Some(ONTOLOGY) => {}
            _ => return Kind::Other,
        }
        if m.performative == Performative::Cfp {
            return Kind::Delegation;
        }
        match act_head(m.content.as_deref().unwrap_or("")) {
            Some("bid") => Kind::Auction,
            // A platform's own constraints for a DisCSP check.
            Some("constraints") => Kind::Constraint,
            _ => Kind::Other,
        }
    }
}

/// The head of the act in `((action <agent> (<head> ...)))`, found by scanning rather than
/// parsing the whole content: counting must stay cheap next to the messages it counts
/// (a bid request carries the bidder's tentative history). `None` if it is not of that form.
fn act_head(content: &str) -> Option<&str> {
    let rest = content.trim_start().strip_prefix('(')?.trim_start();
    let rest = rest.strip_prefix('(')?.trim_start();
    let rest = rest.strip_prefix("action")?.trim_start();
    let bytes = rest.as_bytes();
    // The actor is a bare word (`P0-resource@x`) or a string up to the next delimiter...
    if !rest.starts_with('(') {
        let i = if rest.starts_with('"') {
            let mut i = 1;
            while i < bytes.len() && bytes[i] != b'"' {
                i += if bytes[i] == b'\\' { 2 } else { 1 };
            }
            i + 1
        } else {
            rest.find(|c: char| c.is_whitespace() || c == '(' || c == ')')?
        };
        return head_of(rest.get(i..)?);
    }
    // ...or one balanced expression (an agent-identifier), minding strings.
    let mut depth = 0usize;
    let mut i = 0;
    let mut in_string = false;
    while i < bytes.len() {
        let b = bytes[i];
        if in_string {
            match b {
                b'\\' => i += 1,
                b'"' => in_string = false,
                _ => {}
            }
        } else {
            match b {
                b'"' => in_string = true,
                b'(' => depth += 1,
                b')' => {
                    depth = depth.checked_sub(1)?;
                    if depth == 0 {
                        i += 1;
                        break;
                    }
                }
                _ => {}
            }
        }
        i += 1;
    }
    head_of(rest.get(i..)?)
}

/// The head word of the expression `(<head> ...)` that `rest` starts with.
fn head_of(rest: &str) -> Option<&str> {
    let act = rest.trim_start().strip_prefix('(')?;
    let end = act
        .find(|c: char| c.is_whitespace() || c == '(' || c == ')')
        .unwrap_or(act.len());
    Some(&act[..end])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_counter_keeps_two_generations_of_conversations_at_most() {
        let mut c = MessageCounter::default();
        let bid = |cid: String| {
            AclMessage::new(Performative::Request)
                .with_sender("P0-delegation@x")
                .with_receiver("P1-interface@x")
                .with_ontology(ONTOLOGY)
                .with_conversation_id(cid)
                .with_content("((action P1-resource@x (bid :node a)))")
        };
        for i in 0..3 * KIND_GENERATION + 5 {
            c.add(&bid(format!("c{i}")));
        }
        assert!(c.kinds.len() + c.older.len() <= 2 * KIND_GENERATION);
        // Every one was counted as an auction message, the bare-word actor included.
        assert_eq!(c.counts.auction, 3 * KIND_GENERATION as u64 + 5);
    }

    #[test]
    fn the_act_head_is_found_without_parsing() {
        let aid = AgentId::new("P0-resource@x");
        let leaf = |name: &str| {
            rade_tst::Node::new(
                name,
                rade_tst::Task::Action {
                    name: "load-box".into(),
                    args: vec![rade_tst::Arg::Num(0), rade_tst::Arg::Num(1)],
                },
            )
        };
        let (a, b) = (leaf("a"), leaf("b"));
        let act = rade_ontology::resource::what_if_bid_act(&leaf("load0_0"), 3, 4, &[&a, &b]);
        let text = content::content_of([content::action(&aid, act)]);
        assert_eq!(act_head(&text), Some("bid"));
        let tricky =
            r#"((action (agent-identifier :name "a)(b" :addresses (sequence)) (book :node x)))"#;
        assert_eq!(act_head(tricky), Some("book"));
        assert_eq!(act_head("((done x))"), None);
        assert_eq!(act_head("((action (unbalanced"), None);
        // A bare-word or string actor (FIPA-SL allows both) used to be misread.
        assert_eq!(
            act_head("((action P0-resource@x (bid :node a)))"),
            Some("bid")
        );
        assert_eq!(
            act_head(r#"((action "P0 (x)" (book :node a)))"#),
            Some("book")
        );
        assert_eq!(act_head("((action P0-resource@x))"), None);
        assert_eq!(act_head(""), None);
    }
}
