//! The operator's side of monitoring (thesis section 4.2, step 4): each mission this agent
//! starts gets a [`Monitor`] of its allocation, named in the root's `start-node`
//! (`:monitor`); a platform whose action ends past its booked end even at its best asks
//! it `absorb` and waits for the answer before the action counts as ended. The decisions
//! join the mission's report (`deviations`).

use rade_acl::{content, Expr};
use rade_allocate::monitor::{Deviation, Monitor};
use rade_ontology::execution::{absorbed_expr, read_absorb};
use rade_runtime::{AgentContext, Reply};

use super::DelegationAgent;

impl DelegationAgent {
    /// Job `id` starts `mission`'s allocation `entries` of `tst` at virtual time `at`
    /// (within `bound`, the request's):
    /// its monitor from now on (a repair's replaces the one before, whose decisions the
    /// job's report keeps).
    pub(super) fn monitor_mission(
        &mut self,
        id: u64,
        mission: &str,
        tst: &rade_tst::Node,
        entries: &[rade_allocate::Entry],
        at: i64,
        bound: Option<i64>,
    ) -> Vec<Deviation> {
        let before = self.monitors.remove(mission);
        self.monitors.insert(
            mission.to_string(),
            (id, Monitor::new(tst, entries, at, bound)),
        );
        before.map(|(_, m)| m.deviations()).unwrap_or_default()
    }

    /// Job `id`'s mission is over: the decisions of its monitor.
    pub(super) fn monitor_over(&mut self, id: u64) -> Vec<Deviation> {
        let Some(mission) = self
            .monitors
            .iter()
            .find(|(_, (j, _))| *j == id)
            .map(|(m, _)| m.clone())
        else {
            return Vec::new();
        };
        self.monitors
            .remove(&mission)
            .map(|(_, m)| m.deviations())
            .unwrap_or_default()
    }

    /// `(absorb ...)`: may a late action's delay stand?
    pub(super) fn absorb(&mut self, ctx: &mut AgentContext<Self>, act: &Expr) -> Reply {
        let action = content::action(ctx.aid(), act.clone());
        let refuse = |reason: &str, why: &str| {
            Reply::Refuse(content::reason(Some(&action), reason, Some(why)))
        };
        let q = match act
            .frame()
            .ok_or("not a term".to_string())
            .and_then(|f| read_absorb(&f))
        {
            Ok(q) => q,
            Err(why) => return refuse("unrecognised-value", &why),
        };
        let Some((_, monitor)) = self.monitors.get_mut(&q.mission) else {
            return refuse(
                "unrecognised-value",
                &format!("no mission {} is monitored here", q.mission),
            );
        };
        match monitor.absorb(&q.node, &q.platform, q.start, q.end) {
            Ok(end) => {
                tracing::info!(agent = %ctx.aid(), "{} on {} ends at {}: the delay stands, the mission ends at {end}", q.node, q.platform, q.end);
                Reply::Inform(content::result(&action, absorbed_expr(&q.node, end)))
            }
            Err(e) => {
                tracing::info!(agent = %ctx.aid(), "{} on {} cannot end at {}: {e}", q.node, q.platform, q.end);
                refuse("constraint-violated", &e.to_string())
            }
        }
    }
}
