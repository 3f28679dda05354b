//! Missions with loop and select nodes (issue 14; thesis sections 3.1-3.2), run in stages
//! by the delegator that was asked: the part before the first such node is allocated and
//! executed like any mission (`repair.rs`'s [`Carry`] carries the mission from one
//! allocation to the next), then that node's condition, a FIPA `query-if`, is sent to the
//! agent it names (`fipa-query`, with a deadline), the node is expanded by the answer
//! ([`rade_allocate::expand`]) and the next stage follows, from when the last ended.

use rade_acl::{content, AclMessage, AgentId, Protocol};
use rade_allocate::expand::{self, Expansion};
use rade_ontology::allocation::AllocateRequest;
use rade_runtime::{AgentContext, InitiatorHandler, Reply};
use rade_tst::Node;

use super::repair::Carry;
use super::{DelegationAgent, Job, Phase};

impl DelegationAgent {
    /// An `allocate` request whose TST has loop or select nodes: with `:execute`, its
    /// mission runs in stages; without, it is refused (they are expanded at run time).
    pub(super) fn start_staged(
        &mut self,
        opening: &AclMessage,
        request: AllocateRequest,
        tst: Node,
        ctx: &mut AgentContext<Self>,
    ) -> Reply {
        if !request.execute {
            return Reply::Refuse(content::reason(
                None,
                "unrecognised-value",
                Some(
                    "the TST has loop or select nodes, which are expanded at run time: \
                     execute the mission (ask with :execute true; rade execute)",
                ),
            ));
        }
        let mission = request
            .mission
            .clone()
            .unwrap_or_else(|| uuid::Uuid::new_v4().to_string());
        let mut job = Job::new_waiting(opening, request, tst.clone());
        job.mission = Some(mission.clone());
        job.repair = Some(Box::new(Carry::new(mission, tst, None)));
        let id = self.id();
        self.jobs.insert(id, job);
        self.next_stage(id, ctx);
        Reply::Agree
    }

    /// Asks the condition of loop or select node `node` of job `id`'s mission.
    pub(super) fn ask_condition(&mut self, id: u64, node: &Node, ctx: &mut AgentContext<Self>) {
        let Some(condition) = expand::condition(node) else {
            return;
        };
        let mut q = condition.clone();
        // A receiver named without a platform is one of this agent platform's agents.
        for r in q.receivers.iter_mut() {
            if !r.name.contains('@') {
                *r = AgentId::new(ctx.platform().full_name(&r.name));
            }
        }
        let Some(asked) = q.receivers.first().map(|r| r.name.clone()) else {
            self.condition_answered(
                id,
                &node.name,
                "",
                Err(format!(
                    "the condition of {} names no agent to ask",
                    node.name
                )),
                ctx,
            );
            return;
        };
        q.protocol = Some("fipa-query".into());
        q.reply_by = Some(rade_acl::AclDateTime::from_timestamp(
            rade_acl::Timestamp::now().after(rade_ontology::conditions::CONDITION_WAIT),
        ));
        if let Some(job) = self.jobs.get_mut(&id) {
            job.phase = Phase::Expanding;
        }
        let handler = ConditionAnswer {
            job: id,
            node: node.name.clone(),
            asked: asked.clone(),
        };
        if let Err(e) = ctx.initiate(Protocol::Query, q, handler) {
            let why = format!("the condition of {} could not be asked: {e}", node.name);
            self.condition_answered(id, &node.name, &asked, Err(why), ctx);
        }
    }

    /// The answer to node `node`'s condition: the node is expanded and the mission goes on,
    /// or, without an answer, it fails.
    fn condition_answered(
        &mut self,
        id: u64,
        node: &str,
        asked: &str,
        answer: Result<bool, String>,
        ctx: &mut AgentContext<Self>,
    ) {
        let Some(job) = self.jobs.get_mut(&id) else {
            return;
        };
        let Some(mut carry) = job.repair.take() else {
            return;
        };
        job.phase = Phase::Delegating;
        let holds = match answer {
            Ok(h) => h,
            Err(why) => {
                self.mission_failed(id, carry, why, ctx);
                return;
            }
        };
        let is_loop = carry
            .tst
            .find(node)
            .is_some_and(|n| matches!(n.task, rade_tst::Task::Loop { .. }));
        let iteration = is_loop.then(|| {
            let k = carry
                .iterations
                .entry(expand::base_loop(node).to_string())
                .or_insert(0);
            *k += 1;
            *k
        });
        if let Err(e) = expand::expand(&mut carry.tst, node, holds, iteration.unwrap_or(1)) {
            self.mission_failed(id, carry, format!("expanding {node}: {e}"), ctx);
            return;
        }
        tracing::info!(agent = %ctx.aid(), "{node}'s condition ({asked}): {holds}; expanded");
        carry.expansions.push(Expansion {
            node: node.to_string(),
            holds,
            iteration,
            at: carry.at,
            asked: asked.to_string(),
        });
        if let Some(job) = self.jobs.get_mut(&id) {
            job.repair = Some(carry);
        }
        self.next_stage(id, ctx);
    }
}

/// The answer to a condition's `query-if`.
struct ConditionAnswer {
    job: u64,
    node: String,
    asked: String,
}

impl InitiatorHandler<DelegationAgent> for ConditionAnswer {
    fn handle_inform(
        &mut self,
        a: &mut DelegationAgent,
        m: &AclMessage,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        let answer = rade_ontology::conditions::read_answer(m.content.as_deref().unwrap_or(""))
            .map_err(|e| {
                format!(
                    "{} answered {}'s condition unreadably: {e}",
                    self.asked, self.node
                )
            });
        a.condition_answered(self.job, &self.node, &self.asked, answer, ctx);
    }
    fn handle_no_result(
        &mut self,
        a: &mut DelegationAgent,
        why: &str,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        let why = format!("{}'s condition was not answered: {why}", self.node);
        a.condition_answered(self.job, &self.node, &self.asked, Err(why), ctx);
    }
}
