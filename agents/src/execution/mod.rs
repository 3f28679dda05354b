//! The execution agent of a platform (thesis section 5.3.1): it executes what the platform
//! accepted through delegation, in virtual time, by the node semantics ([`Mission`]), its
//! elementary actions run by the platform's legacy system ([`LegacySystem`]; the simulated
//! ones are in `rade_platforms::legacy`).
//!
//! It answers `fipa-request`s in ontology [`rade_ontology::execution::EXECUTION_ONTOLOGY`]
//! (contents in [`rade_ontology::execution`]): `execute-tst` from its own delegation agent when a delegation is accepted (the sub-TST
//! and its allocation, for a mission), `start-node` from whoever starts a sub-TST it holds
//! (the operator's delegation agent for the root, the execution agent of the platform
//! holding the parent otherwise, through this platform's interface), answered when the node
//! is over with `inform (node-done ...)` or `failure (node-failed ...)`, and `(tasks)`.
//! A child on another platform is started with `start-node` to that platform's interface
//! and waited for with a deadline: a platform that stops answering is noticed then, and
//! the node fails with that reason.
//!
//! Virtual time: every time is a number carried in the messages (a node's ready time, a
//! child's end), never read from a clock, so an execution is deterministic and a long
//! mission executes in the time its messages take. A platform the legacy system says is
//! lost (`--fault lose:P@T`) stops answering from virtual time `T` on.

mod late;
mod mission;
#[cfg(test)]
mod props;
mod requests;

use std::collections::HashMap;
use std::time::{Duration, Instant};

use rade_acl::{content, AclMessage, AgentId, Expr, Protocol};
use rade_runtime::{Agent, AgentContext, InitiatorHandler, Reply};

use rade_tst::Node;
use requests::Requests;

pub use mission::{Command, Mission, MissionError};
pub use rade_tst::{LeafRun, LegacySystem};

use rade_allocate::{Executed, NodeOutcome};
use rade_ontology::execution::{outcome_expr, read_outcome, request, start_node_act, WAIT_STEP};
use rade_ontology::names;

/// A legacy system whose every action takes exactly its booked time: what the allocation
/// planned, executed.
#[derive(Debug, Default, Clone, Copy)]
pub struct AsPlanned;

impl LegacySystem for AsPlanned {
    fn run(
        &mut self,
        _: &Node,
        _: &[Node],
        start: i64,
        window: i64,
        planned: i64,
        booked: &[(String, String)],
    ) -> LeafRun {
        if planned > window {
            return LeafRun::Late {
                end: start + planned,
                parameters: booked.to_vec(),
                reason: format!("it takes {planned}, {window} are left until its booked end"),
            };
        }
        LeafRun::Done {
            end: start + planned,
            parameters: booked.to_vec(),
        }
    }
}

/// Who started a held root, to be answered when it is over.
#[derive(Debug, Clone)]
struct Starter {
    cid: String,
    initiator: String,
    act: Expr,
    /// When the starter stops waiting: children are given until a step before.
    deadline: Instant,
}

/// An `await-node` answer for a root that was over already: (who, node, outcome, records,
/// platforms found silent).
type Deferred = (Starter, String, NodeOutcome, Vec<Executed>, Vec<String>);

/// A `start-node` being served, or waiting for its sub-TST's hand-over.
#[derive(Debug, Clone)]
struct Start {
    mission: String,
    node: String,
    at: i64,
    realtime: Option<f64>,
    monitor: Option<String>,
    starter: Starter,
    /// How long it waits for the hand-over (the Delegation Protocol's acceptance and this
    /// start travel different ways: either may come first).
    hold_by: Instant,
}

#[derive(Debug)]
struct MissionState {
    m: Mission,
    starters: HashMap<String, Starter>,
    /// The platform is lost for this mission: it answers nothing more.
    silent: bool,
    /// The mission was aborted here (`abort-mission`): nothing more of it runs.
    aborted: bool,
    /// Platforms found silent below this platform's nodes (its own waits, and what its
    /// children reported): carried up with a failure.
    silent_seen: Vec<String>,
    /// `--realtime F` (carried by `start-node`): an action of `d` time steps takes `d / F`
    /// seconds of wall time; `None`: virtual time only.
    realtime: Option<f64>,
    /// The mission's monitor (carried by `start-node`), asked whether a late action's
    /// delay may stand; `None`: a late action fails at its booked end.
    monitor: Option<String>,
    /// Who awaits a held root's end (`await-node`: the delegation agent that handed it
    /// over, for its Delegation Protocol answer), by node.
    awaiters: HashMap<String, Vec<Starter>>,
    /// Held roots that are over, with their outcome and records (an `await-node` that
    /// comes later is answered at once).
    over: HashMap<String, (NodeOutcome, Vec<Executed>)>,
}

/// A platform's execution agent.
pub struct ExecutionAgent {
    legacy: Box<dyn LegacySystem>,
    missions: HashMap<String, MissionState>,
    me: Option<String>,
    /// Commands to carry out once the request that caused them is answered `Later`.
    pending: Vec<(String, Vec<Command>)>,
    /// Actions running against the wall clock, by timer tag: (mission, node, what the
    /// legacy system did).
    running: HashMap<u64, (String, String, LeafRun)>,
    next_tag: u64,
    /// Starts of sub-TSTs not handed over yet, by timer tag.
    waiting: HashMap<u64, Start>,
    /// `await-node` answers for roots already over, sent once their `Later` is registered.
    answers: Vec<Deferred>,
}

impl std::fmt::Debug for ExecutionAgent {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ExecutionAgent")
            .field("missions", &self.missions.len())
            .finish()
    }
}

impl Default for ExecutionAgent {
    fn default() -> Self {
        Self::new()
    }
}

impl ExecutionAgent {
    /// An execution agent whose actions take their booked time ([`AsPlanned`]).
    pub fn new() -> Self {
        Self::with_legacy(Box::new(AsPlanned))
    }

    /// An execution agent whose actions `legacy` runs.
    pub fn with_legacy(legacy: Box<dyn LegacySystem>) -> Self {
        ExecutionAgent {
            legacy,
            missions: HashMap::new(),
            me: None,
            pending: Vec::new(),
            running: HashMap::new(),
            next_tag: 1,
            waiting: HashMap::new(),
            answers: Vec::new(),
        }
    }

    /// Every node held, with its planned times, by mission.
    pub fn held(&self) -> Vec<rade_allocate::Entry> {
        let mut v: Vec<_> = self
            .missions
            .values()
            .flat_map(|s| s.m.held_entries())
            .collect();
        v.sort_by(|a, b| (a.start, a.end, &a.node).cmp(&(b.start, b.end, &b.node)));
        v
    }

    fn platform(&self) -> String {
        self.me.clone().unwrap_or_default()
    }

    /// Carries out the machine's commands for `mission`.
    fn obey(&mut self, mission: &str, mut cmds: Vec<Command>, ctx: &mut AgentContext<Self>) {
        while let Some(c) = cmds.pop() {
            let Some(state) = self.missions.get_mut(mission) else {
                return;
            };
            if state.aborted {
                return;
            }
            if state.silent {
                // Lost from `lost_at` on: what it did before still happened (a child it
                // started then, on another platform, runs).
                let before = self.legacy.lost_at().unwrap_or(i64::MIN);
                if !matches!(&c, Command::StartRemote { at, .. } if *at < before) {
                    continue;
                }
            }
            match c {
                Command::RunLeaf {
                    node,
                    start,
                    window,
                } => {
                    let Some(e) = state.m.entry(&node).cloned() else {
                        continue;
                    };
                    let Some(task) = state.m.task(&node).cloned() else {
                        continue;
                    };
                    let planned = e.end - e.start;
                    let run = self.legacy.run(
                        &task,
                        state.m.history(),
                        start,
                        window,
                        planned,
                        &e.parameters,
                    );
                    if let (LeafRun::Late { .. }, Some(monitor)) = (&run, &state.monitor) {
                        // Past its booked end even at its best: the monitor decides.
                        let monitor = monitor.clone();
                        self.ask_monitor(&monitor, mission, &node, start, run, ctx);
                        continue;
                    }
                    cmds.extend(self.settle(mission, &node, start, run, ctx));
                }
                Command::StartRemote { node, platform, at } => {
                    // Until a step before this platform's own asker gives up.
                    let within = state
                        .starters
                        .values()
                        .map(|s| s.deadline.saturating_duration_since(Instant::now()))
                        .min()
                        .unwrap_or(WAIT_STEP * 4)
                        .saturating_sub(WAIT_STEP)
                        .max(WAIT_STEP);
                    let to = AgentId::new(ctx.platform().full_name(&names::interface(&platform)));
                    let act = rade_ontology::execution::with_monitor(
                        start_node_act(
                            mission,
                            &node,
                            at,
                            within.as_millis() as u64,
                            state.realtime,
                        ),
                        state.monitor.as_deref(),
                    );
                    let msg = request(&to, act, within);
                    let handler = Started {
                        mission: mission.to_string(),
                        node: node.clone(),
                        platform,
                    };
                    if let Err(e) = ctx.initiate(Protocol::Request, msg, handler) {
                        let why = format!("cannot start {node}: {e}");
                        if let Ok(more) = state.m.remote_done(&node, Err(why), Vec::new()) {
                            cmds.extend(more);
                        }
                    }
                }
                Command::Report {
                    node,
                    outcome,
                    executed,
                } => {
                    let waiting = state.awaiters.remove(&node).unwrap_or_default();
                    for w in waiting.iter().chain(state.starters.remove(&node).as_ref()) {
                        answer_end(ctx, w, &node, &outcome, &executed, &state.silent_seen);
                    }
                    // Kept for an `await-node` that comes later.
                    state.over.insert(node, (outcome, executed));
                }
            }
        }
    }

    /// What the legacy system did with `node` (started at `start`), decided: a platform
    /// lost by then goes silent; against the wall clock the answer waits for it (a timer);
    /// otherwise the machine is told at once, and its next commands are returned.
    fn settle(
        &mut self,
        mission: &str,
        node: &str,
        start: i64,
        run: LeafRun,
        ctx: &mut AgentContext<Self>,
    ) -> Vec<Command> {
        let Some(state) = self.missions.get_mut(mission) else {
            return Vec::new();
        };
        if state.silent || state.aborted {
            return Vec::new();
        }
        let end = match &run {
            LeafRun::Done { end, .. } | LeafRun::Late { end, .. } => *end,
            LeafRun::Failed { at, .. } => *at,
        };
        if self.legacy.lost_at().is_some_and(|t| t <= end) {
            tracing::info!(agent = %ctx.aid(), "lost at {:?} during {node}: silent from now on", self.legacy.lost_at());
            state.silent = true;
            ctx.silence_node();
            return Vec::new();
        }
        if let Some(f) = state.realtime {
            // The answer comes when the wall clock has caught up.
            let tag = self.next_tag;
            self.next_tag += 1;
            self.running
                .insert(tag, (mission.to_string(), node.to_string(), run));
            let secs = ((end - start).max(0) as f64 / f).min(86_400.0);
            ctx.schedule(Duration::from_secs_f64(secs), tag);
            return Vec::new();
        }
        state.m.leaf_ran(node, run).unwrap_or_else(|e| {
            tracing::warn!(agent = %ctx.aid(), "{e}");
            Vec::new()
        })
    }

    /// A remote child answered (or not: `None`).
    fn remote_answered(
        &mut self,
        mission: &str,
        node: &str,
        answer: Result<(NodeOutcome, Vec<Executed>), String>,
        ctx: &mut AgentContext<Self>,
    ) {
        let Some(state) = self.missions.get_mut(mission) else {
            return;
        };
        if state.silent || state.aborted {
            return;
        }
        let (outcome, executed) = match answer {
            Ok(x) => x,
            Err(why) => (Err(why), Vec::new()),
        };
        match state.m.remote_done(node, outcome, executed) {
            Ok(more) => self.obey(mission, more, ctx),
            Err(e) => tracing::info!(agent = %ctx.aid(), "late answer: {e}"),
        }
    }
}

impl ExecutionAgent {
    /// Serves `start`: the held root starts at its virtual time (its answer owed, `Later`),
    /// or, if its sub-TST has not been handed over yet, waits for it until `hold_by`; `Err`
    /// with the refusal otherwise.
    fn begin(&mut self, start: Start, ctx: &mut AgentContext<Self>) -> Result<(), String> {
        let lost = self.legacy.lost_at().is_some_and(|t| t <= start.at);
        let held = self
            .missions
            .get(&start.mission)
            .is_some_and(|s| s.m.roots().any(|r| r == start.node));
        if !held {
            if Instant::now() >= start.hold_by {
                return Err(match self.missions.contains_key(&start.mission) {
                    true => format!("{} is not the root of a sub-TST held here", start.node),
                    false => format!("no mission {} is held here", start.mission),
                });
            }
            let tag = self.next_tag;
            self.next_tag += 1;
            ctx.schedule(start.hold_by.saturating_duration_since(Instant::now()), tag);
            self.waiting.insert(tag, start);
            return Ok(());
        }
        let Some(state) = self.missions.get_mut(&start.mission) else {
            return Err(format!("no mission {} is held here", start.mission));
        };
        if state.silent || lost {
            state.silent = true;
            ctx.silence_node();
            // Lost: no answer at all; the asker notices by its deadline.
            return Ok(());
        }
        if start.realtime.is_some() {
            state.realtime = start.realtime;
        }
        if let Some(m) = start.monitor {
            state.monitor = Some(m);
        }
        let cmds = state
            .m
            .start(&start.node, start.at)
            .map_err(|e| e.to_string())?;
        state.starters.insert(start.node, start.starter);
        // Carried out after this answer (`Later`) is registered.
        self.pending.push((start.mission, cmds));
        ctx.schedule(Duration::ZERO, 0);
        Ok(())
    }

    /// Platforms found silent below this platform's part of `mission`.
    fn saw_silent(&mut self, mission: &str, silent: Vec<String>) {
        if let Some(s) = self.missions.get_mut(mission) {
            for p in silent {
                if !s.silent_seen.contains(&p) {
                    s.silent_seen.push(p);
                }
            }
        }
    }

    /// `abort-mission`: this platform's part of `mission` stops (the starts it serves are
    /// answered `failure` "aborted"), the bookings of its nodes that did not run are
    /// released from when it stopped, and the answer carries its own records. A platform
    /// lost for the mission answers nothing (its asker notices by the deadline).
    fn abort(
        &mut self,
        mission: String,
        request: &AclMessage,
        action: &Expr,
        ctx: &mut AgentContext<Self>,
    ) -> Reply {
        let me = self.platform();
        let Some(state) = self.missions.get_mut(&mission) else {
            return Reply::Refuse(content::reason(
                Some(action),
                "unrecognised-value",
                Some(&format!("no mission {mission} is held here")),
            ));
        };
        if state.silent {
            return Reply::Later;
        }
        state.aborted = true;
        let now = Instant::now();
        for (node, s) in std::mem::take(&mut state.starters) {
            if s.deadline <= now {
                // Its asker stopped waiting: an answer now would only be late.
                continue;
            }
            let asked = content::action(ctx.aid(), s.act.clone());
            let value = outcome_expr(
                &node,
                &Err("the mission was aborted".into()),
                state.m.own_records(),
            );
            let reply = Reply::Failure(content::content_of([asked, value]));
            let _ = ctx.respond(&s.cid, &s.initiator, reply);
        }
        for (node, waiting) in std::mem::take(&mut state.awaiters) {
            for w in waiting.into_iter().filter(|w| w.deadline > now) {
                let err = Err("the mission was aborted".to_string());
                answer_end(ctx, &w, &node, &err, state.m.own_records(), &[]);
            }
        }
        let records = state.m.own_records().to_vec();
        let keep: Vec<String> = records
            .iter()
            .filter(|r| r.status == "done")
            .map(|r| r.node.clone())
            .collect();
        let free = state.m.last_end().unwrap_or(0).max(0);
        let to = AgentId::new(ctx.platform().full_name(&names::resource(&me)));
        let msg = rade_ontology::resource::request(
            &to,
            rade_ontology::resource::cancel_mission_act(&mission, &keep, free),
        );
        let handler = Cancelled {
            cid: request.conversation_id.clone().unwrap_or_default(),
            initiator: request.sender_name().to_string(),
            action: action.clone(),
            answer: rade_ontology::execution::aborted_expr(&mission, &me, free, &records),
        };
        match ctx.initiate(Protocol::Request, msg, handler) {
            Ok(_) => Reply::Later,
            Err(e) => Reply::Failure(content::reason(
                Some(action),
                "internal-error",
                Some(&format!("the resource agent: {e}")),
            )),
        }
    }
}

/// Answers `w` (a starter or an awaiter of held root `node`) with its end or failure.
fn answer_end(
    ctx: &mut AgentContext<ExecutionAgent>,
    w: &Starter,
    node: &str,
    outcome: &Result<(i64, i64), String>,
    executed: &[Executed],
    silent: &[String],
) {
    let action = content::action(ctx.aid(), w.act.clone());
    let mut value = outcome_expr(node, outcome, executed);
    if outcome.is_err() {
        value = rade_ontology::execution::with_silent(value, silent);
    }
    let reply = match outcome {
        Ok(_) => Reply::Inform(content::result(&action, value)),
        Err(_) => Reply::Failure(content::content_of([action, value])),
    };
    if let Err(e) = ctx.respond(&w.cid, &w.initiator, reply) {
        tracing::warn!(agent = %ctx.aid(), "cannot report {node}: {e}");
    }
}

/// The resource agent's answer to an abort's `cancel-mission`: the abort is answered
/// with the platform's records either way (a booking left behind only makes the
/// platform look busier; the log says so).
struct Cancelled {
    cid: String,
    initiator: String,
    action: Expr,
    answer: Expr,
}

impl Cancelled {
    fn answer(&self, ctx: &mut AgentContext<ExecutionAgent>) {
        let reply = Reply::Inform(content::result(&self.action, self.answer.clone()));
        if let Err(e) = ctx.respond(&self.cid, &self.initiator, reply) {
            tracing::warn!(agent = %ctx.aid(), "cannot answer the abort: {e}");
        }
    }
}

impl InitiatorHandler<ExecutionAgent> for Cancelled {
    fn handle_inform(
        &mut self,
        _: &mut ExecutionAgent,
        _: &AclMessage,
        ctx: &mut AgentContext<ExecutionAgent>,
    ) {
        self.answer(ctx);
    }
    fn handle_no_result(
        &mut self,
        _: &mut ExecutionAgent,
        why: &str,
        ctx: &mut AgentContext<ExecutionAgent>,
    ) {
        tracing::warn!(agent = %ctx.aid(), "cancel-mission: {why}");
        self.answer(ctx);
    }
}

impl Agent for ExecutionAgent {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        self.me = names::platform_of(&ctx.aid().name).map(str::to_string);
        ctx.register_responder(Protocol::Request, Requests);
    }

    fn handle_message(&mut self, msg: AclMessage, ctx: &mut AgentContext<Self>) {
        tracing::warn!(agent = %ctx.aid(), "unsolicited: {}", msg.to_fipa_string());
    }

    fn handle_timer(&mut self, tag: u64, ctx: &mut AgentContext<Self>) {
        if let Some(w) = self.waiting.remove(&tag) {
            // Not handed over in time: refused now.
            let (cid, initiator) = (w.starter.cid.clone(), w.starter.initiator.clone());
            if let Err(why) = self.begin(w, ctx) {
                let r = Reply::Refuse(content::reason(None, "unrecognised-value", Some(&why)));
                let _ = ctx.respond(&cid, &initiator, r);
            }
            return;
        }
        for (w, node, outcome, executed, silent) in std::mem::take(&mut self.answers) {
            answer_end(ctx, &w, &node, &outcome, &executed, &silent);
        }
        if let Some((mission, node, run)) = self.running.remove(&tag) {
            let more = match self.missions.get_mut(&mission) {
                Some(s) if !s.silent && !s.aborted => s.m.leaf_ran(&node, run),
                _ => return,
            };
            match more {
                Ok(cmds) => self.obey(&mission, cmds, ctx),
                Err(e) => tracing::warn!(agent = %ctx.aid(), "{e}"),
            }
            return;
        }
        for (mission, cmds) in std::mem::take(&mut self.pending) {
            self.obey(&mission, cmds, ctx);
        }
    }
}

struct Started {
    mission: String,
    node: String,
    platform: String,
}

impl InitiatorHandler<ExecutionAgent> for Started {
    fn handle_inform(
        &mut self,
        a: &mut ExecutionAgent,
        m: &AclMessage,
        ctx: &mut AgentContext<ExecutionAgent>,
    ) {
        let answer = read_outcome(m.content.as_deref().unwrap_or(""))
            .map(|(_, o, ex)| (o, ex))
            .map_err(|e| format!("{} answered {} unreadably: {e}", self.platform, self.node));
        a.remote_answered(&self.mission, &self.node, answer, ctx);
    }
    fn handle_failure(
        &mut self,
        a: &mut ExecutionAgent,
        m: &AclMessage,
        ctx: &mut AgentContext<ExecutionAgent>,
    ) {
        // A node's failure carries its records; any other failure (the interface's, for
        // one) means the platform could not execute it.
        let silent = rade_ontology::execution::silent_of(m.content.as_deref().unwrap_or(""));
        a.saw_silent(&self.mission, silent);
        let answer = match read_outcome(m.content.as_deref().unwrap_or("")) {
            Ok((_, o, ex)) => Ok((o, ex)),
            Err(_) => Err(format!(
                "{} did not execute {}: {}",
                self.platform,
                self.node,
                m.content.as_deref().unwrap_or("")
            )),
        };
        a.remote_answered(&self.mission, &self.node, answer, ctx);
    }
    fn handle_undeliverable(
        &mut self,
        a: &mut ExecutionAgent,
        _responder: &str,
        reason: &str,
        ctx: &mut AgentContext<ExecutionAgent>,
    ) {
        // The AMS's reason, without its SL wrapping: `(MTS-error <aid> "why")`.
        let why = reason
            .split_once('"')
            .and_then(|(_, r)| r.rsplit_once('"'))
            .map_or(reason, |(w, _)| w)
            .to_string();
        self.handle_no_result(a, &why, ctx);
    }
    fn handle_no_result(
        &mut self,
        a: &mut ExecutionAgent,
        why: &str,
        ctx: &mut AgentContext<ExecutionAgent>,
    ) {
        tracing::info!(agent = %ctx.aid(), "start-node {}: {why}", self.node);
        a.saw_silent(&self.mission, vec![self.platform.clone()]);
        let why = format!(
            "{} stopped answering: no end of {} ({why})",
            self.platform, self.node
        );
        a.remote_answered(&self.mission, &self.node, Err(why), ctx);
    }
}
