//! A late action (`LeafRun::Late`) and the mission's monitor: the question (`absorb`),
//! and the action decided by its answer, against the wall clock if the mission runs so.

use std::time::Duration;

use rade_acl::{content, AclMessage, Expr};
use rade_runtime::{AgentContext, InitiatorHandler};

use super::{ExecutionAgent, LeafRun};

impl ExecutionAgent {
    /// What the legacy system did with `node`, once decided (the monitor's answer to a
    /// late action): the machine is told, against the wall clock if the mission runs so.
    pub(super) fn leaf_decided(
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
pub(super) struct Absorbing {
    pub(super) mission: String,
    pub(super) node: String,
    pub(super) run: Option<LeafRun>,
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
