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

mod mission;
#[cfg(test)]
mod props;

use std::collections::HashMap;
use std::time::{Duration, Instant};

use rade_acl::{content, AclMessage, AgentId, Expr, Protocol};
use rade_runtime::{Agent, AgentContext, InitiatorHandler, Reply, ResponderHandler};
use rade_tst::Node;

pub use mission::{Command, Mission, MissionError};
pub use rade_tst::{LeafRun, LegacySystem};

use rade_allocate::{Executed, NodeOutcome};
use rade_ontology::execution::{
    outcome_expr, read_execute_tst, read_outcome, read_start_node, request, start_node_act,
    tasks_answer, WAIT_STEP,
};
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
                    if let (LeafRun::Late { end, .. }, Some(monitor)) = (&run, &state.monitor) {
                        // Past its booked end even at its best: the monitor decides.
                        let to = AgentId::new(ctx.platform().full_name(monitor));
                        let act = rade_ontology::execution::absorb_act(
                            mission,
                            &node,
                            &self.me.clone().unwrap_or_default(),
                            start,
                            *end,
                        );
                        let msg = request(&to, act, WAIT_STEP);
                        let handler = Absorbing {
                            mission: mission.to_string(),
                            node: node.clone(),
                            run: Some(run),
                        };
                        if let Err(e) = ctx.initiate(Protocol::Request, msg, handler) {
                            tracing::warn!(agent = %ctx.aid(), "cannot ask the monitor: {e}");
                        }
                        continue;
                    }
                    let end = match &run {
                        LeafRun::Done { end, .. } | LeafRun::Late { end, .. } => *end,
                        LeafRun::Failed { at, .. } => *at,
                    };
                    if self.legacy.lost_at().is_some_and(|t| t <= end) {
                        tracing::info!(agent = %ctx.aid(), "lost at {:?} during {node}: silent from now on", self.legacy.lost_at());
                        state.silent = true;
                        ctx.silence_node();
                        continue;
                    }
                    if let Some(f) = state.realtime {
                        // The answer comes when the wall clock has caught up.
                        let tag = self.next_tag;
                        self.next_tag += 1;
                        self.running.insert(tag, (mission.to_string(), node, run));
                        let secs = ((end - start).max(0) as f64 / f).min(86_400.0);
                        ctx.schedule(Duration::from_secs_f64(secs), tag);
                        continue;
                    }
                    match state.m.leaf_ran(&node, run) {
                        Ok(more) => cmds.extend(more),
                        Err(e) => tracing::warn!(agent = %ctx.aid(), "{e}"),
                    }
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
                    let Some(s) = state.starters.remove(&node) else {
                        continue;
                    };
                    let action = content::action(ctx.aid(), s.act.clone());
                    let mut value = outcome_expr(&node, &outcome, &executed);
                    if outcome.is_err() {
                        value = rade_ontology::execution::with_silent(value, &state.silent_seen);
                    }
                    let reply = match outcome {
                        Ok(_) => Reply::Inform(content::result(&action, value)),
                        Err(_) => Reply::Failure(content::content_of([action, value])),
                    };
                    if let Err(e) = ctx.respond(&s.cid, &s.initiator, reply) {
                        tracing::warn!(agent = %ctx.aid(), "cannot report {node}: {e}");
                    }
                }
            }
        }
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

impl ExecutionAgent {
    /// What the legacy system did with `node`, once decided (the monitor's answer to a
    /// late action): the machine is told, against the wall clock if the mission runs so.
    fn leaf_decided(
        &mut self,
        mission: &str,
        node: &str,
        start: i64,
        run: LeafRun,
        ctx: &mut AgentContext<Self>,
    ) {
        let Some(state) = self.missions.get_mut(mission) else {
            return;
        };
        if state.silent || state.aborted {
            return;
        }
        let end = match &run {
            LeafRun::Done { end, .. } | LeafRun::Late { end, .. } => *end,
            LeafRun::Failed { at, .. } => *at,
        };
        if self.legacy.lost_at().is_some_and(|t| t <= end) {
            tracing::info!(agent = %ctx.aid(), "lost at {:?} during {node}: silent from now on", self.legacy.lost_at());
            state.silent = true;
            ctx.silence_node();
            return;
        }
        if let Some(f) = state.realtime {
            let tag = self.next_tag;
            self.next_tag += 1;
            self.running
                .insert(tag, (mission.to_string(), node.to_string(), run));
            let secs = ((end - start).max(0) as f64 / f).min(86_400.0);
            ctx.schedule(Duration::from_secs_f64(secs), tag);
            return;
        }
        match state.m.leaf_ran(node, run) {
            Ok(more) => self.obey(mission, more, ctx),
            Err(e) => tracing::warn!(agent = %ctx.aid(), "{e}"),
        }
    }
}

/// A late action's question to the mission's monitor.
struct Absorbing {
    mission: String,
    node: String,
    run: Option<LeafRun>,
}

impl Absorbing {
    /// The answer: `Ok` the delay stands, `Err` why not.
    fn decided(
        &mut self,
        a: &mut ExecutionAgent,
        answer: Result<(), String>,
        ctx: &mut AgentContext<ExecutionAgent>,
    ) {
        let Some(LeafRun::Late {
            end,
            parameters,
            reason,
        }) = self.run.take()
        else {
            return;
        };
        let start = a
            .missions
            .get(&self.mission)
            .and_then(|s| s.m.in_flight_start(&self.node))
            .unwrap_or(end);
        if answer.is_ok() {
            if let Some(task) = a
                .missions
                .get(&self.mission)
                .and_then(|s| s.m.task(&self.node))
            {
                let task = task.clone();
                a.legacy.ran_late(&task);
            }
        }
        let run = match answer {
            Ok(()) => LeafRun::Done { end, parameters },
            Err(why) => LeafRun::Late {
                end,
                parameters,
                reason: format!("{reason}; the monitor: {why}"),
            },
        };
        a.leaf_decided(&self.mission, &self.node, start, run, ctx);
    }
}

impl InitiatorHandler<ExecutionAgent> for Absorbing {
    fn handle_inform(
        &mut self,
        a: &mut ExecutionAgent,
        _: &AclMessage,
        ctx: &mut AgentContext<ExecutionAgent>,
    ) {
        self.decided(a, Ok(()), ctx);
    }
    fn handle_refuse(
        &mut self,
        a: &mut ExecutionAgent,
        m: &AclMessage,
        ctx: &mut AgentContext<ExecutionAgent>,
    ) {
        // `(<action> (<reason> "detail"))`: the detail says which constraint breaks.
        let text = m.content.as_deref().unwrap_or("");
        let why = content::terms(text)
            .ok()
            .and_then(|t| {
                t.last()
                    .and_then(Expr::as_list)
                    .and_then(|r| r.get(1))
                    .and_then(Expr::as_text)
                    .map(str::to_string)
            })
            .unwrap_or_else(|| text.to_string());
        self.decided(a, Err(why), ctx);
    }
    fn handle_no_result(
        &mut self,
        a: &mut ExecutionAgent,
        why: &str,
        ctx: &mut AgentContext<ExecutionAgent>,
    ) {
        self.decided(a, Err(format!("no answer ({why})")), ctx);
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

struct Requests;

impl ResponderHandler<ExecutionAgent> for Requests {
    fn prepare_response(
        &mut self,
        agent: &mut ExecutionAgent,
        request: &AclMessage,
        ctx: &mut AgentContext<ExecutionAgent>,
    ) -> Reply {
        let (action, act) = match content::read_request(request.content.as_deref().unwrap_or("")) {
            Ok(x) => x,
            Err(why) => return Reply::NotUnderstood(why),
        };
        let Some(f) = act.frame() else {
            return Reply::NotUnderstood(content::reason(Some(&action), "unsupported-act", None));
        };
        let refuse = |why: String| {
            Reply::Refuse(content::reason(
                Some(&action),
                "unrecognised-value",
                Some(&why),
            ))
        };
        match f.head {
            "execute-tst" => {
                let (mission, tst, entries) = match read_execute_tst(&f) {
                    Ok(x) => x,
                    Err(why) => return refuse(why),
                };
                let me = agent.platform();
                let state = agent
                    .missions
                    .entry(mission)
                    .or_insert_with(|| MissionState {
                        m: Mission::new(&me),
                        starters: HashMap::new(),
                        silent: false,
                        aborted: false,
                        silent_seen: Vec::new(),
                        realtime: None,
                        monitor: None,
                    });
                match state.m.hold(&tst, &entries) {
                    Ok(()) => Reply::Inform(content::done(&action)),
                    Err(e) => refuse(e.to_string()),
                }
            }
            "start-node" => {
                let (mission, node, at, within, realtime) = match read_start_node(&f) {
                    Ok(x) => x,
                    Err(why) => return refuse(why),
                };
                let lost = agent.legacy.lost_at().is_some_and(|t| t <= at);
                let Some(state) = agent.missions.get_mut(&mission) else {
                    return refuse(format!("no mission {mission} is held here"));
                };
                if state.silent || lost {
                    state.silent = true;
                    ctx.silence_node();
                    // Lost: no answer at all; the asker notices by its deadline.
                    return Reply::Later;
                }
                if realtime.is_some() {
                    state.realtime = realtime;
                }
                if let Some(m) = rade_ontology::execution::monitor_of(&f) {
                    state.monitor = Some(m);
                }
                let cmds = match state.m.start(&node, at) {
                    Ok(c) => c,
                    Err(e) => return refuse(e.to_string()),
                };
                state.starters.insert(
                    node,
                    Starter {
                        cid: request.conversation_id.clone().unwrap_or_default(),
                        initiator: request.sender_name().to_string(),
                        act: act.clone(),
                        deadline: Instant::now() + Duration::from_millis(within),
                    },
                );
                // Carried out after this answer (`Later`) is registered.
                agent.pending.push((mission, cmds));
                ctx.schedule(Duration::ZERO, 0);
                Reply::Later
            }
            "abort-mission" => match f.slot("mission").and_then(Expr::as_text) {
                None => refuse(":mission is missing or not a word".into()),
                Some(mission) => agent.abort(mission.to_string(), request, &action, ctx),
            },
            "tasks" => {
                let held: Vec<(String, i64, i64)> = agent
                    .held()
                    .into_iter()
                    .map(|t| (t.node, t.start, t.end))
                    .collect();
                Reply::Inform(content::result(&action, tasks_answer(&held)))
            }
            other => Reply::Refuse(content::reason(
                Some(&action),
                "unsupported-function",
                Some(other),
            )),
        }
    }
}
