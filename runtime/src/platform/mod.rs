//! The agent platform: directory (the AMS's white pages), message transport, sniffer.
//!
//! A [`Platform`] is a cheap, cloneable handle. Routing reads the directory under a read
//! lock and hands the message straight to the receiver's mailbox, so a message costs one
//! hop, as with a raw actix `do_send`. A message to an unknown, deleted or stopped agent
//! comes back to its sender as a `failure` from the AMS, with the reason in the content and
//! the receiver's name in the `X-rade-undeliverable` parameter; a failure that cannot be
//! returned either is logged and counted, never dropped silently.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, RwLock};
use std::time::Duration;

use actix::prelude::*;
use dashmap::DashMap;
use rade_acl::protocol::{Timeouts, UNDELIVERABLE_PARAM};
use rade_acl::{content, AclMessage, AgentId, Expr, Performative, Timestamp};

mod ending;
mod nodes;
mod remote;
mod view;

pub use remote::{InboundError, Transport};

pub use view::{AgentPlatform, Names};

use crate::agent::{Agent, AgentActor, Control, Deliver, RestartPolicy};
use crate::ams::AmsAgent;
use crate::lifecycle::{AgentState, AmsError, Transition};
use crate::liveness::{Liveness, LivenessConfig};

/// How to build a platform.
#[derive(Debug, Clone)]
pub struct PlatformConfig {
    /// The platform name; agents are named `local@name`.
    pub name: String,
    /// Default protocol deadlines.
    pub timeouts: Timeouts,
    /// Record every routed message (see [`Platform::trace`]).
    pub sniff: bool,
    /// How many messages an agent's mailbox holds ([`DEFAULT_MAILBOX`] by default; 0:
    /// unbounded). A message routed to a full mailbox is not delivered: its sender gets
    /// the AMS's `failure` `(MTS-error <receiver> "mailbox-full: ...")` and the platform
    /// counts it in [`Stats::full`] (and [`Stats::undeliverable`]).
    pub mailbox: usize,
    /// Leases of the nodes (see [`crate::liveness`]): a node whose agents stop beating for
    /// a lease (1 s by default) is lost, and every open conversation with its agents ends
    /// with the AMS's `failure`.
    pub liveness: LivenessConfig,
    /// How many arbiters (threads) run the nodes' agents: with more than one, the agents
    /// of each node ([`Platform::spawn_on`]) run together on one arbiter of a pool, the
    /// nodes spread over the pool in the order they first spawn an agent. 1 (the default):
    /// every agent runs on the arbiter that spawns it.
    pub arbiters: usize,
}

/// The default mailbox capacity: 2^20 messages, far above what rade's benchmarks queue
/// (the throughput benchmark sends 200,000 messages to one agent before it reads one), and
/// a bound on what one agent's backlog can cost.
pub const DEFAULT_MAILBOX: usize = 1 << 20;

impl Default for PlatformConfig {
    fn default() -> Self {
        PlatformConfig {
            name: "rade".into(),
            timeouts: Timeouts::default(),
            sniff: false,
            mailbox: DEFAULT_MAILBOX,
            liveness: LivenessConfig::default(),
            arbiters: 1,
        }
    }
}

impl PlatformConfig {
    /// A config with this platform name.
    pub fn named(name: impl Into<String>) -> Self {
        PlatformConfig {
            name: name.into(),
            ..Default::default()
        }
    }

    /// Turns the sniffer on.
    pub fn sniffing(mut self) -> Self {
        self.sniff = true;
        self
    }

    /// Sets the default deadlines.
    pub fn with_timeouts(mut self, t: Timeouts) -> Self {
        self.timeouts = t;
        self
    }

    /// Sets the mailbox capacity of every agent (0: unbounded).
    pub fn with_mailbox(mut self, capacity: usize) -> Self {
        self.mailbox = capacity;
        self
    }

    /// Sets the nodes' lease.
    pub fn with_lease(mut self, lease: Duration) -> Self {
        self.liveness = LivenessConfig::with_lease(lease);
        self
    }

    /// Runs the nodes' agents on `n` arbiters (see [`PlatformConfig::arbiters`]).
    pub fn with_arbiters(mut self, n: usize) -> Self {
        self.arbiters = n.max(1);
        self
    }
}

/// What the AMS knows of one agent.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AgentInfo {
    /// Its identifier.
    pub aid: AgentId,
    /// Its life-cycle state.
    pub state: AgentState,
}

struct Entry {
    aid: AgentId,
    state: AgentState,
    mailbox: Recipient<Deliver>,
    control: Recipient<Control>,
    /// Signals the agent's end, for [`Platform::shutdown_and_wait`].
    ending: Arc<crate::handle::Ending>,
    /// The node (robotic platform or operator station) whose agent it is, if any.
    node: Option<Arc<str>>,
}

/// Counters of the message transport.
#[derive(Debug, Default)]
pub struct Stats {
    /// Messages handed to the transport.
    pub routed: AtomicU64,
    /// Copies put into a receiver's mailbox.
    pub delivered: AtomicU64,
    /// Copies that could not be delivered (a failure went back to the sender).
    pub undeliverable: AtomicU64,
    /// Failures that could not be returned to their sender either (logged).
    pub lost: AtomicU64,
    /// Messages an agent sent with a `:sender` naming another agent: refused, never
    /// delivered; the agent got a `failure` from the AMS.
    pub forged: AtomicU64,
    /// Agent handlers that panicked.
    pub panics: AtomicU64,
    /// Copies not delivered because the receiver's mailbox was full (each also counted in
    /// `undeliverable`: its sender got a `failure`).
    pub full: AtomicU64,
    /// Agents restarted after a panic.
    pub restarts: AtomicU64,
    /// Delivered copies an agent has taken from its mailbox and handled (or, suspended,
    /// buffered): with `delivered`, whether any message is still waiting or being handled
    /// ([`Platform::quiescent`]). A handler's own sends are delivered before it counts.
    pub handled: AtomicU64,
    /// Nodes found lost (their lease ran out; see [`crate::liveness`]).
    pub nodes_lost: AtomicU64,
    /// Copies handed to the transport for another process's agent ([`Platform::attach`]).
    pub carried: AtomicU64,
    /// Copies a transport brought from another process and delivered here.
    pub inbound: AtomicU64,
}

/// One recorded message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TraceEntry {
    /// When it was routed.
    pub at: Timestamp,
    /// The message, as routed.
    pub msg: AclMessage,
}

/// A function that sees every routed message ([`Platform::observe`]), and whether it came
/// in from another process ([`Platform::observe_directed`]).
type Observer = Box<dyn Fn(&AclMessage, bool) + Send + Sync>;

struct Inner {
    name: String,
    timeouts: Timeouts,
    /// The white pages: concurrent, so that routing takes no global lock.
    directory: DashMap<String, Entry>,
    /// This platform instance, unique across processes and runs: conversation ids carry
    /// it, so that two processes never make the same one.
    instance: uuid::Uuid,
    /// Short form of `instance` in conversation ids.
    instance_tag: String,
    liveness: Liveness,
    /// Carries messages to other processes' agents, once attached.
    transport: std::sync::OnceLock<Arc<dyn Transport>>,
    /// The arbiters the nodes' agents run on (empty: the spawning one), and which node
    /// runs on which.
    pool: Mutex<Vec<Arbiter>>,
    handles: Vec<ArbiterHandle>,
    node_arbiter: DashMap<String, usize>,
    sniffing: AtomicBool,
    trace: Mutex<Vec<TraceEntry>>,
    observers: RwLock<Vec<Observer>>,
    stats: Stats,
    conversation_counter: AtomicU64,
    shut_down: AtomicBool,
    mailbox: usize,
    /// Local names of the platform's services (see [`Platform::mark_service`]).
    services: RwLock<std::collections::HashSet<String>>,
}

/// A handle on a running agent platform.
#[derive(Clone)]
pub struct Platform {
    inner: Arc<Inner>,
}

impl std::fmt::Debug for Platform {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Platform")
            .field("name", &self.inner.name)
            .finish()
    }
}

impl Platform {
    /// Starts a platform with its AMS. Must be called inside a running actix `System`
    /// (`#[actix::main]`, `#[actix::test]`, or `System::new().block_on`).
    pub fn start(config: PlatformConfig) -> Platform {
        let instance = uuid::Uuid::new_v4();
        let pool: Vec<Arbiter> = if config.arbiters > 1 {
            (0..config.arbiters).map(|_| Arbiter::new()).collect()
        } else {
            Vec::new()
        };
        let p = Platform {
            inner: Arc::new(Inner {
                name: config.name,
                timeouts: config.timeouts,
                directory: DashMap::new(),
                instance,
                instance_tag: instance.simple().to_string()[..12].to_string(),
                liveness: Liveness::new(config.liveness),
                transport: std::sync::OnceLock::new(),
                handles: pool.iter().map(|a| a.handle()).collect(),
                pool: Mutex::new(pool),
                node_arbiter: DashMap::new(),
                services: RwLock::new(["ams".to_string()].into_iter().collect()),
                mailbox: config.mailbox,
                sniffing: AtomicBool::new(config.sniff),
                trace: Mutex::new(Vec::new()),
                observers: RwLock::new(Vec::new()),
                stats: Stats::default(),
                conversation_counter: AtomicU64::new(0),
                shut_down: AtomicBool::new(false),
            }),
        };
        if let Err(e) = p.spawn("ams", AmsAgent) {
            tracing::error!("could not start the AMS: {e}");
        }
        p.start_keeper();
        p
    }

    /// This platform instance's id, unique across processes.
    pub fn instance(&self) -> uuid::Uuid {
        self.inner.instance
    }

    /// The platform name.
    pub fn name(&self) -> &str {
        &self.inner.name
    }

    /// The default protocol deadlines.
    pub fn timeouts(&self) -> Timeouts {
        self.inner.timeouts
    }

    /// The AMS's identifier.
    pub fn ams(&self) -> AgentId {
        AgentId::new(self.full_name("ams"))
    }

    /// `local@platform` for a local name; a name with `@` is returned as it is.
    pub fn full_name(&self, name: &str) -> String {
        if name.contains('@') {
            name.to_string()
        } else {
            format!("{name}@{}", self.inner.name)
        }
    }

    /// Rewrites local names (without `@`) of sender, receivers and reply-to as
    /// `local@platform`, so that replies from the full name match.
    pub fn qualify(&self, msg: &mut AclMessage) {
        let fix = |a: &mut AgentId| {
            if !a.name.contains('@') {
                a.name = self.full_name(&a.name);
            }
        };
        if let Some(s) = msg.sender.as_mut() {
            fix(s);
        }
        msg.receivers.iter_mut().for_each(fix);
        msg.reply_to.iter_mut().for_each(fix);
    }

    /// How many messages an agent's mailbox holds (0: unbounded); see
    /// [`PlatformConfig::mailbox`].
    pub fn mailbox_capacity(&self) -> usize {
        self.inner.mailbox
    }

    /// True if the two names denote the same agent of this platform (a local name and its
    /// qualified `local@platform` form are the same agent). Allocates nothing: the
    /// transport asks it of every message an agent sends.
    pub fn same_agent(&self, a: &str, b: &str) -> bool {
        if a == b {
            return true;
        }
        let platform = self.inner.name.as_str();
        let own = |n| own_name(n, platform);
        match (own(a), own(b)) {
            ((true, x), (true, y)) => x == y,
            ((false, x), (false, y)) => x == y,
            _ => false,
        }
    }

    /// A conversation id unique across processes: a counter, the agent's local name and
    /// 48 bits of this platform instance's uuid.
    pub fn new_conversation_id(&self, who: &str) -> String {
        let n = self
            .inner
            .conversation_counter
            .fetch_add(1, Ordering::Relaxed);
        format!(
            "C{n}-{}-{}",
            who.split('@').next().unwrap_or(who),
            self.inner.instance_tag
        )
    }

    /// Registers and starts an agent on the current arbiter. If the agent panics it is
    /// deregistered (use [`Platform::spawn_supervised`] to restart it instead).
    pub fn spawn<A: Agent>(&self, local_name: &str, agent: A) -> Result<AgentId, AmsError> {
        self.spawn_inner(local_name, agent, None, RestartPolicy::Deregister, None)
            .map(|h| h.aid().clone())
    }

    /// [`Platform::spawn`], returning a handle that can await the agent's end and the value
    /// it finishes with ([`crate::AgentContext::finish`]) and run closures on it
    /// ([`crate::AgentHandle::call`]).
    pub fn spawn_with_handle<A: Agent>(
        &self,
        local_name: &str,
        agent: A,
    ) -> Result<crate::AgentHandle<A>, AmsError> {
        self.spawn_inner(local_name, agent, None, RestartPolicy::Deregister, None)
    }

    /// Registers and starts an agent that the platform rebuilds with `factory` after a
    /// panicking handler, up to `max_restarts` times; after that it is deregistered.
    pub fn spawn_supervised<A: Agent>(
        &self,
        local_name: &str,
        factory: impl Fn() -> A + 'static,
        max_restarts: u32,
    ) -> Result<AgentId, AmsError> {
        self.spawn_inner(
            local_name,
            factory(),
            Some(Box::new(factory)),
            RestartPolicy::Restart { max_restarts },
            None,
        )
        .map(|h| h.aid().clone())
    }

    /// The white pages' place for a new agent `local_name`: refused if the platform is
    /// shutting down, the name is no word, or an agent has it already.
    fn reserve(
        &self,
        local_name: &str,
    ) -> Result<
        (
            AgentId,
            dashmap::mapref::entry::VacantEntry<'_, String, Entry>,
        ),
        AmsError,
    > {
        if self.inner.shut_down.load(Ordering::Relaxed) {
            return Err(AmsError::ShutDown);
        }
        if !rade_acl::expr::is_word(local_name) {
            return Err(AmsError::BadName(local_name.to_string()));
        }
        let full = self.full_name(local_name);
        match self.inner.directory.entry(full.clone()) {
            dashmap::Entry::Occupied(_) => Err(AmsError::AlreadyRegistered(full)),
            dashmap::Entry::Vacant(v) => Ok((AgentId::new(full), v)),
        }
    }

    fn spawn_inner<A: Agent>(
        &self,
        local_name: &str,
        agent: A,
        factory: Option<Box<dyn Fn() -> A>>,
        policy: RestartPolicy,
        node: Option<Arc<str>>,
    ) -> Result<crate::AgentHandle<A>, AmsError> {
        let (aid, slot) = self.reserve(local_name)?;
        let ending = crate::handle::Ending::new();
        let actor = AgentActor::new(
            aid.clone(),
            self.clone(),
            agent,
            factory,
            policy,
            ending.clone(),
        );
        // The capacity is set before the actor runs: messages routed to it before it starts
        // (actix's default holds 16) see the platform's capacity too.
        let mut actor_ctx = actix::Context::new();
        actor_ctx.set_mailbox_capacity(self.inner.mailbox);
        let addr = actor_ctx.run(actor);
        slot.insert(Entry {
            aid: aid.clone(),
            state: AgentState::Initiated,
            mailbox: addr.clone().recipient(),
            control: addr.clone().recipient(),
            ending: ending.clone(),
            node,
        });
        Ok(crate::AgentHandle::new(aid, addr, ending))
    }

    /// Applies a life-cycle transition in the white pages.
    pub(crate) fn transition(&self, name: &str, t: Transition) -> Result<AgentState, AmsError> {
        let full = self.full_name(name);
        let mut e = self
            .inner
            .directory
            .get_mut(&full)
            .ok_or_else(|| AmsError::NotRegistered(full.clone()))?;
        let next = e.state.apply(t)?;
        if next == AgentState::Deleted {
            drop(e);
            self.inner.directory.remove(&full);
        } else {
            e.state = next;
        }
        Ok(next)
    }

    fn control(&self, name: &str, t: Transition, c: Control) -> Result<(), AmsError> {
        let full = self.full_name(name);
        let target = {
            let e = self
                .inner
                .directory
                .get(&full)
                .ok_or_else(|| AmsError::NotRegistered(full.clone()))?;
            e.state.apply(t)?;
            e.control.clone()
        };
        self.transition(&full, t)?;
        target.do_send(c);
        Ok(())
    }

    /// Suspends an agent: its messages wait until it is resumed.
    pub fn suspend(&self, name: &str) -> Result<(), AmsError> {
        self.control(name, Transition::Suspend, Control::Suspend)
    }

    /// Resumes a suspended agent; the messages that waited are handled in order.
    pub fn resume(&self, name: &str) -> Result<(), AmsError> {
        self.control(name, Transition::Resume, Control::Resume)
    }

    /// Deletes an agent (its takedown runs); later messages to it fail.
    pub fn kill(&self, name: &str) -> Result<(), AmsError> {
        self.control(name, Transition::Destroy, Control::Kill)
    }

    /// The state of an agent.
    pub fn state_of(&self, name: &str) -> Option<AgentState> {
        self.inner
            .directory
            .get(&self.full_name(name))
            .map(|e| e.state)
    }

    /// Every registered agent.
    pub fn agents(&self) -> Vec<AgentInfo> {
        let mut v: Vec<AgentInfo> = self
            .inner
            .directory
            .iter()
            .map(|e| AgentInfo {
                aid: e.aid.clone(),
                state: e.state,
            })
            .collect();
        v.sort_by(|a, b| a.aid.name.cmp(&b.aid.name));
        v
    }

    /// Transport counters.
    pub fn stats(&self) -> &Stats {
        &self.inner.stats
    }

    /// Whether no delivered message is waiting in a mailbox or being handled right now:
    /// every copy delivered has been handled. (A timer may still send later; an agent that
    /// stopped with messages in its mailbox keeps this false.)
    pub fn quiescent(&self) -> bool {
        let s = &self.inner.stats;
        // Handled first: a copy handled after this read was delivered before the next one.
        let handled = s.handled.load(Ordering::SeqCst);
        s.delivered.load(Ordering::SeqCst) == handled
    }

    /// Calls `f` with every message routed from now on, before it is delivered (a sniffer
    /// that keeps nothing: counters, filters, live displays). `f` must be quick: it runs in
    /// the sender's turn.
    pub fn observe(&self, f: impl Fn(&AclMessage) + Send + Sync + 'static) {
        self.observe_directed(move |m, _| f(m));
    }

    /// [`Platform::observe`], told whether each message came in from another process (a
    /// transport's [`Platform::deliver_inbound`]: `true`) or was sent by an agent of this
    /// one (`false`): what counting each message once across processes needs.
    pub fn observe_directed(&self, f: impl Fn(&AclMessage, bool) + Send + Sync + 'static) {
        if let Ok(mut o) = self.inner.observers.write() {
            o.push(Box::new(f));
        }
    }

    /// Turns the sniffer on or off.
    pub fn set_sniffing(&self, on: bool) {
        self.inner.sniffing.store(on, Ordering::Relaxed);
    }

    /// The messages routed while the sniffer was on, in routing order.
    pub fn trace(&self) -> Vec<TraceEntry> {
        self.inner
            .trace
            .lock()
            .map(|t| t.clone())
            .unwrap_or_default()
    }

    /// The trace in FIPA string form, one message per line (what `rade trace check` reads).
    pub fn trace_fipa(&self) -> String {
        let mut s = String::new();
        for e in self.trace() {
            s.push_str(&e.msg.to_fipa_string());
            s.push('\n');
        }
        s
    }

    /// The trace as JSON lines: `{"at": <ms>, "message": {...}}`.
    pub fn trace_json(&self) -> String {
        let mut s = String::new();
        for e in self.trace() {
            let v = serde_json::json!({ "at": e.at.0, "message": e.msg });
            s.push_str(&v.to_string());
            s.push('\n');
        }
        s
    }

    /// Sends a message that agent `from` sent: the transport stamps `:sender` as `from`
    /// when it is unset, and refuses a message whose `:sender` names another agent (it is
    /// counted in [`Stats::forged`], logged, and `from` gets a `failure` from the AMS), so
    /// that no agent can speak as another and receivers may trust `:sender`. Every
    /// [`crate::AgentContext`] send goes through here.
    #[inline]
    pub(crate) fn route_from(&self, from: &AgentId, mut msg: AclMessage) {
        match msg.sender.as_ref() {
            None => msg.sender = Some(from.clone()),
            Some(s) if self.same_agent(&s.name, &from.name) => {}
            Some(s) => {
                self.inner.stats.forged.fetch_add(1, Ordering::Relaxed);
                tracing::warn!(agent = %from, claimed = %s.name, "message with a forged sender refused");
                let why = format!(
                    "the sender is {}, not {}",
                    from.name,
                    self.full_name(&s.name)
                );
                let f = self.mts_error(&msg, from.clone(), s, why);
                self.route(f);
                return;
            }
        }
        self.route(msg);
    }

    /// Sends a message on behalf of its sender, taken as it is: for trusted code that holds
    /// the platform (tests, benchmarks, an embedding program). Agents send through their
    /// [`crate::AgentContext`], where the transport stamps the sender
    /// (`Platform::route_from`). Every receiver gets its own copy; each copy that cannot be
    /// delivered produces a failure back to the sender.
    pub fn route(&self, mut msg: AclMessage) {
        let inner = &*self.inner;
        self.qualify(&mut msg);
        inner.stats.routed.fetch_add(1, Ordering::Relaxed);
        self.witness(&msg, false);
        let n = msg.receivers.len();
        if n == 0 {
            self.bounce(&msg, "", "the message has no receiver");
            return;
        }
        let mut failed: Vec<(String, std::borrow::Cow<'static, str>)> = Vec::new();
        {
            let dir = &inner.directory;
            // The AMS's notice that a message was not delivered reaches its sender even past
            // a full mailbox (at most one per message the sender sent): else it would be lost.
            let notice = msg.performative == Performative::Failure
                && msg
                    .sender
                    .as_ref()
                    .is_some_and(|s| self.same_agent(&s.name, "ams"));
            for i in 0..n {
                let name = &msg.receivers[i].name;
                let entry = dir.get(name.as_str());
                let Some(entry) = entry else {
                    match self.carry(&msg.receivers[i], &msg) {
                        Some(Ok(())) => {}
                        Some(Err(why)) => failed.push((name.clone(), why)),
                        None => failed.push((name.clone(), "agent not found".into())),
                    }
                    continue;
                };
                if entry
                    .node
                    .as_deref()
                    .is_some_and(|n| inner.liveness.is_lost(n))
                {
                    failed.push((
                        entry.aid.name.clone(),
                        "agent unreachable: its node was found lost (no heartbeat within its lease)"
                            .into(),
                    ));
                    continue;
                }
                // The last copy takes the message itself, unless a failure still has to
                // quote it to its sender.
                let copy = if i + 1 == n && failed.is_empty() {
                    std::mem::replace(&mut msg, AclMessage::new(Performative::Inform))
                } else {
                    msg.clone()
                };
                match entry.mailbox.try_send(Deliver(copy)) {
                    Ok(()) => {
                        inner.stats.delivered.fetch_add(1, Ordering::SeqCst);
                    }
                    Err(SendError::Full(d)) if notice => {
                        entry.mailbox.do_send(d);
                        inner.stats.delivered.fetch_add(1, Ordering::SeqCst);
                    }
                    Err(SendError::Full(d)) => {
                        if i + 1 == n {
                            msg = d.0;
                        }
                        inner.stats.full.fetch_add(1, Ordering::Relaxed);
                        failed.push((
                            entry.aid.name.clone(),
                            "mailbox-full: the receiver has more messages waiting than its mailbox holds"
                                .into(),
                        ));
                    }
                    Err(SendError::Closed(d)) => {
                        if i + 1 == n {
                            msg = d.0;
                        }
                        failed.push((
                            entry.aid.name.clone(),
                            "agent unreachable: it has stopped".into(),
                        ));
                    }
                }
            }
        }
        for (to, why) in failed {
            self.bounce(&msg, &to, &why);
        }
    }

    /// Shows a message to the sniffer and the observers (`inbound`: a transport brought it
    /// from another process).
    fn witness(&self, msg: &AclMessage, inbound: bool) {
        let inner = &*self.inner;
        if inner.sniffing.load(Ordering::Relaxed) {
            if let Ok(mut t) = inner.trace.lock() {
                t.push(TraceEntry {
                    at: Timestamp::now(),
                    msg: msg.clone(),
                });
            }
        }
        if let Ok(observers) = inner.observers.read() {
            for f in observers.iter() {
                f(msg, inbound);
            }
        }
    }

    /// The AMS's `failure` answering `original`, sent to `to`: `(MTS-error <about> "why")`.
    fn mts_error(
        &self,
        original: &AclMessage,
        to: AgentId,
        about: &AgentId,
        why: String,
    ) -> AclMessage {
        let mut f = original.reply(Performative::Failure);
        f.receivers = vec![to];
        f.sender = Some(self.ams());
        f.content = Some(content::content_of([Expr::list([
            Expr::word("MTS-error"),
            content::aid_expr(about),
            Expr::string(why),
        ])]));
        f
    }

    /// The AMS's `failure` telling `to` that its conversation `cid` with `about` ended
    /// because `about`'s node was lost: the same form as an undeliverable message's.
    pub(crate) fn lost_notice(
        &self,
        cid: &str,
        to: &AgentId,
        about: &AgentId,
        why: &str,
    ) -> AclMessage {
        let mut f = AclMessage::new(Performative::Failure);
        f.receivers = vec![to.clone()];
        f.sender = Some(self.ams());
        f.conversation_id = Some(cid.to_string());
        f.content = Some(content::content_of([Expr::list([
            Expr::word("MTS-error"),
            content::aid_expr(about),
            Expr::string(format!("agent unreachable: {why}")),
        ])]));
        f.user_params.push(rade_acl::UserParam {
            name: UNDELIVERABLE_PARAM.into(),
            value: Expr::string(about.name.clone()),
        });
        f
    }

    /// Returns a failure from the AMS to the sender of `original`.
    fn bounce(&self, original: &AclMessage, to: &str, why: &str) {
        let inner = &*self.inner;
        inner.stats.undeliverable.fetch_add(1, Ordering::Relaxed);
        let ams = self.ams();
        let Some(sender) = original.sender.clone() else {
            inner.stats.lost.fetch_add(1, Ordering::Relaxed);
            tracing::warn!(to, why, "undeliverable anonymous message");
            return;
        };
        if original.performative == Performative::Failure && original.sender_name() == ams.name {
            inner.stats.lost.fetch_add(1, Ordering::Relaxed);
            tracing::warn!(to, why, "undeliverable AMS failure");
            return;
        }
        let mut f = self.mts_error(original, sender, &AgentId::new(to), format!("{why}: {to}"));
        let value = if rade_acl::expr::is_word(to) {
            Expr::word(to.to_string())
        } else {
            Expr::string(to.to_string())
        };
        f.user_params.push(rade_acl::UserParam {
            name: UNDELIVERABLE_PARAM.into(),
            value,
        });
        self.route(f);
    }

    /// Sends `msg` from a temporary gateway agent and waits for the first reply in its
    /// conversation, for at most `deadline` (JADE's gateway, for code that is not an agent).
    /// A message that names no `:protocol` gets the one its performative opens
    /// ([`rade_acl::Protocol::opened_by`]: a `request` is a fipa-request), so that the
    /// receiver's protocol handlers see it; an `agree` is not the reply waited for (the
    /// result after it is).
    pub async fn request(
        &self,
        mut msg: AclMessage,
        deadline: Duration,
    ) -> Result<AclMessage, GatewayError> {
        if msg.protocol.is_none() {
            if let Some(p) = rade_acl::Protocol::opened_by(msg.performative) {
                msg.protocol = Some(p.name().to_string());
            }
        }
        let (tx, rx) = tokio::sync::oneshot::channel();
        let n = self
            .inner
            .conversation_counter
            .fetch_add(1, Ordering::Relaxed);
        let name = format!("gateway-{n}");
        self.spawn(&name, crate::agent::Gateway::new(msg, tx, deadline))
            .map_err(GatewayError::Spawn)?;
        match actix::clock::timeout(deadline + Duration::from_millis(100), rx).await {
            Ok(Ok(r)) => r,
            _ => Err(GatewayError::Timeout(deadline)),
        }
    }

    /// Stops accepting new agents and deletes every agent; their takedowns run once the
    /// current callbacks return. Returns at once: [`Platform::shutdown_and_wait`] awaits
    /// them.
    pub fn shutdown(&self) {
        self.inner.shut_down.store(true, Ordering::Relaxed);
        for a in self.agents() {
            let _ = self.kill(&a.aid.name);
        }
    }
}

/// `(true, local)` for a name of an agent of `platform` (local, or qualified with it);
/// `(false, name)` for any other qualified name.
fn own_name<'a>(name: &'a str, platform: &str) -> (bool, &'a str) {
    match name.split_once('@') {
        Some((local, p)) if p == platform => (true, local),
        Some(_) => (false, name),
        None => (true, name),
    }
}

/// [`Platform::shutdown_and_wait`]'s deadline passed with agents still running.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{} agents did not end within {deadline:?}: {}", running.len(), running.join(", "))]
pub struct ShutdownError {
    /// The deadline waited.
    pub deadline: Duration,
    /// The agents still running at the deadline.
    pub running: Vec<String>,
}

/// Why [`Platform::request`] got no reply.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum GatewayError {
    /// No reply came within the deadline.
    #[error("no reply within {0:?}")]
    Timeout(Duration),
    /// The gateway agent could not be started.
    #[error("could not start the gateway agent: {0}")]
    Spawn(AmsError),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_agent_matches_local_and_qualified_names_without_allocating() {
        actix::System::new().block_on(async {
            let p = Platform::start(PlatformConfig::named("base"));
            for (a, b, same) in [
                ("uav1", "uav1@base", true),
                ("uav1@base", "uav1", true),
                ("uav1", "uav1", true),
                ("uav1@other", "uav1@other", true),
                ("uav1@other", "uav1", false),
                ("uav1", "uav2@base", false),
                ("uav1@base@x", "uav1", false),
            ] {
                assert_eq!(p.same_agent(a, b), same, "{a} {b}");
                assert_eq!(
                    p.same_agent(a, b),
                    p.full_name(a) == p.full_name(b),
                    "{a} {b}"
                );
            }
        });
    }
}
