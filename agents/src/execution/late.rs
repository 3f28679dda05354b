//! A late action (`LeafRun::Late`) and the mission's monitor: the question (`absorb`),
//! and the action decided by its answer, against the wall clock if the mission runs so.

use rade_acl::{content, AclMessage, AgentId, Expr, Protocol};
use rade_ontology::execution::WAIT_STEP;
use rade_runtime::{AgentContext, InitiatorHandler};

use super::{ExecutionAgent, LeafRun};

impl ExecutionAgent {
    /// Asks `monitor` whether `node` of `mission`, started at `start`, may end when `run`
    /// (a [`LeafRun::Late`], which waits for the answer) says.
    pub(super) fn ask_monitor(
        &mut self,
        monitor: &str,
        mission: &str,
        node: &str,
        start: i64,
        run: LeafRun,
        ctx: &mut AgentContext<Self>,
    ) {
        let LeafRun::Late { end, .. } = &run else {
            // Not late: nothing to ask.
            self.leaf_decided(mission, node, start, run, ctx);
            return;
        };
        let end = *end;
        let to = AgentId::new(ctx.platform().full_name(monitor));
        let me = self.me.clone().unwrap_or_default();
        let act = rade_ontology::execution::absorb_act(mission, node, &me, start, end);
        let msg = rade_ontology::execution::request(&to, act, WAIT_STEP);
        let handler = Absorbing {
            mission: mission.to_string(),
            node: node.to_string(),
            run: Some(run),
        };
        if let Err(e) = ctx.initiate(Protocol::Request, msg, handler) {
            tracing::warn!(agent = %ctx.aid(), "cannot ask the monitor: {e}");
        }
    }

    /// What the legacy system did with a late `node`, decided by the monitor's answer.
    fn leaf_decided(
        &mut self,
        mission: &str,
        node: &str,
        start: i64,
        run: LeafRun,
        ctx: &mut AgentContext<Self>,
    ) {
        let more = self.settle(mission, node, start, run, ctx);
        self.obey(mission, more, ctx);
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
