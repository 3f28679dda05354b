//! The delegator's view of the team: what the platforms publish in the DF, and nothing
//! else (thesis section 4.2: the delegator keeps no knowledge base of the others).
//!
//! At setup the delegation agent subscribes (`fipa-subscribe`) to every DF entry with a
//! service in the delegation ontology: the resource agents' registrations, each service
//! carrying the platform's name and the specification it chose to publish
//! ([`rade_tst::PlatformModel::published`]). Every notification updates the view, and its
//! [`TeamKnowledge`] turns the view into the model the searches use. Platforms keep the
//! index they were first seen with (one that deregisters keeps its slot with no
//! capabilities), so a job's indices stay valid while the view grows. Requests that arrive
//! before the DF's first answer wait for it, at most [`TEAM_WAIT`].

use std::collections::HashMap;
use std::sync::Arc;
use std::time::Duration;

use rade_acl::{content, AclMessage, Protocol};
use rade_df::{client, df_aid, DfAgentDescription, ServiceDescription};
use rade_ontology::names;
use rade_ontology::resource::ONTOLOGY;
use rade_runtime::{AgentContext, InitiatorHandler, Reply, ResponderHandler};
use rade_tst::{Published, TeamKnowledge};

use super::allocator::Allocations;
use super::{DelegationAgent, Team};

/// How long a request waits for the DF's first answer about the team.
pub const TEAM_WAIT: Duration = Duration::from_secs(5);

/// Timer tag: the requests waiting for the team have waited long enough.
pub(super) const TEAM_TIMER: u64 = 1 << 61;

/// The team as the DF describes it.
pub(super) struct TeamView {
    knowledge: Arc<dyn TeamKnowledge>,
    /// Platforms in the order first seen.
    platforms: Vec<Published>,
    /// Each registered agent's platform index (a removal names only the agent).
    agents: HashMap<String, usize>,
    /// The DF has answered the subscription.
    pub(super) heard: bool,
    /// Requests that came before it did.
    pub(super) waiting: Vec<AclMessage>,
    /// Why the DF will not describe the team (the subscription failed): requests are
    /// refused with this.
    pub(super) failed: Option<String>,
}

impl TeamView {
    pub(super) fn new(knowledge: Arc<dyn TeamKnowledge>) -> Self {
        TeamView {
            knowledge,
            platforms: Vec::new(),
            agents: HashMap::new(),
            heard: false,
            waiting: Vec::new(),
            failed: None,
        }
    }

    /// The DF's template: every entry with a service in the delegation ontology.
    pub(super) fn template() -> DfAgentDescription {
        DfAgentDescription {
            services: vec![ServiceDescription {
                ontologies: vec![ONTOLOGY.into()],
                ..Default::default()
            }],
            ..Default::default()
        }
    }

    /// The team model with the platforms named in `left_out` taking nothing (their slots
    /// kept, as for a platform the DF no longer lists).
    pub(super) fn without(&self, left_out: &[String]) -> Arc<Team> {
        let mut platforms = self.platforms.clone();
        for p in platforms
            .iter_mut()
            .filter(|p| left_out.contains(&p.platform))
        {
            p.capabilities.clear();
            p.properties.clear();
        }
        self.knowledge.team(&platforms)
    }

    /// Takes in the entries of a DF answer or notification; the team model they make.
    pub(super) fn apply(&mut self, entries: &[DfAgentDescription]) -> Arc<Team> {
        self.heard = true;
        for d in entries {
            let Some(agent) = d.name.as_ref().map(|a| a.name.clone()) else {
                continue;
            };
            let services: Vec<&ServiceDescription> = d
                .services
                .iter()
                .filter(|s| s.ontologies.iter().any(|o| o == ONTOLOGY))
                .collect();
            let platform = services.iter().find_map(|s| {
                s.properties
                    .iter()
                    .find(|(k, _)| k == "platform")
                    .map(|(_, v)| v.clone())
            });
            // A platform is described by its own resource agent (`{platform}-resource`);
            // an entry naming a platform it does not belong to is not that platform's word.
            let platform = platform.filter(|p| {
                let local = agent.split('@').next().unwrap_or(&agent);
                local == names::resource(p)
            });
            let Some(platform) = platform else {
                // Removed (or never a platform's): it can take nothing now.
                if let Some(&p) = self.agents.get(&agent) {
                    self.platforms[p].capabilities.clear();
                    self.platforms[p].properties.clear();
                }
                continue;
            };
            let mut published = Published {
                platform: platform.clone(),
                ..Default::default()
            };
            for s in &services {
                if let Some(t) = &s.service_type {
                    if !published.capabilities.contains(t) {
                        published.capabilities.push(t.clone());
                    }
                }
                for (k, v) in &s.properties {
                    if k != "platform" && published.property(k).is_none() {
                        published.properties.push((k.clone(), v.clone()));
                    }
                }
            }
            let p = match self.platforms.iter().position(|x| x.platform == platform) {
                Some(p) => {
                    self.platforms[p] = published;
                    p
                }
                None => {
                    self.platforms.push(published);
                    self.platforms.len() - 1
                }
            };
            self.agents.insert(agent, p);
        }
        self.knowledge.team(&self.platforms)
    }
}

/// The subscription's answers.
pub(super) struct TeamChanges;

impl InitiatorHandler<DelegationAgent> for TeamChanges {
    fn handle_inform(
        &mut self,
        a: &mut DelegationAgent,
        m: &AclMessage,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        match client::read_descriptions(m.content.as_deref().unwrap_or("")) {
            Ok(entries) => a.team_changed(&entries, ctx),
            Err(e) => tracing::warn!(agent = %ctx.aid(), "an unreadable DF notification: {e}"),
        }
    }
    fn handle_no_result(
        &mut self,
        a: &mut DelegationAgent,
        why: &str,
        ctx: &mut AgentContext<DelegationAgent>,
    ) {
        tracing::error!(agent = %ctx.aid(), "the DF will not tell this delegator about the team: {why}");
        let why = format!("the DF did not describe the team: {why}");
        a.view.failed = Some(why.clone());
        a.refuse_waiting(ctx, &why);
    }
}

impl DelegationAgent {
    /// Subscribes to the team's DF entries.
    pub(super) fn subscribe_team(&mut self, ctx: &mut AgentContext<Self>) {
        let df = df_aid(ctx.platform());
        if let Err(e) = ctx.initiate(
            Protocol::Subscribe,
            client::subscribe(&df, &TeamView::template()),
            TeamChanges,
        ) {
            tracing::error!(agent = %ctx.aid(), "cannot subscribe to the DF: {e}");
        }
    }

    fn team_changed(&mut self, entries: &[DfAgentDescription], ctx: &mut AgentContext<Self>) {
        self.team = self.view.apply(entries);
        for opening in std::mem::take(&mut self.view.waiting) {
            let reply = Allocations.prepare_response(self, &opening, ctx);
            if !matches!(reply, Reply::Later) {
                let cid = opening.conversation_id.as_deref().unwrap_or("");
                if let Err(e) = ctx.respond(cid, opening.sender_name(), reply) {
                    tracing::warn!(agent = %ctx.aid(), "cannot answer a request that waited for the team: {e}");
                }
            }
        }
    }

    /// Refuses every request still waiting for the team.
    pub(super) fn refuse_waiting(&mut self, ctx: &mut AgentContext<Self>, why: &str) {
        for opening in std::mem::take(&mut self.view.waiting) {
            let cid = opening.conversation_id.as_deref().unwrap_or("");
            let reply = Reply::Refuse(content::reason(None, "unavailable", Some(why)));
            if let Err(e) = ctx.respond(cid, opening.sender_name(), reply) {
                tracing::warn!(agent = %ctx.aid(), "cannot refuse a waiting request: {e}");
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rade_acl::AgentId;
    use rade_allocate::PlatformModel;
    use rade_tst::Node;

    /// A knowledge that models nothing (the view is what the test reads).
    struct Nothing;
    impl TeamKnowledge for Nothing {
        fn team(&self, _: &[Published]) -> Arc<dyn PlatformModel> {
            Arc::new(Empty)
        }
    }
    struct Empty;
    impl PlatformModel for Empty {
        fn platforms(&self) -> usize {
            0
        }
        fn name(&self, _: usize) -> &str {
            ""
        }
        fn capabilities(&self, _: usize) -> Vec<String> {
            Vec::new()
        }
        fn capable(&self, _: usize, _: &Node) -> bool {
            false
        }
        fn duration(&self, _: usize, _: &[&Node], _: &Node) -> i64 {
            0
        }
        fn min_duration(&self, _: &Node) -> i64 {
            0
        }
        fn exclusive(&self, _: &Node) -> bool {
            false
        }
    }

    fn entry(
        agent: &str,
        platform: &str,
        caps: &[&str],
        props: &[(&str, &str)],
    ) -> DfAgentDescription {
        let services = caps
            .iter()
            .map(|c| {
                let mut s = ServiceDescription::new(&format!("{platform}-{c}"), c);
                s.ontologies = vec![ONTOLOGY.into()];
                s.properties = std::iter::once(("platform".to_string(), platform.to_string()))
                    .chain(props.iter().map(|(k, v)| (k.to_string(), v.to_string())))
                    .collect();
                s
            })
            .collect();
        DfAgentDescription::new(AgentId::new(agent), services)
    }

    #[test]
    fn the_view_keeps_each_platforms_place_and_only_its_own_word() {
        let mut v = TeamView::new(Arc::new(Nothing));
        v.apply(&[
            entry(
                "P1-resource@x",
                "P1",
                &["scan", "coordinate"],
                &[("speed", "8")],
            ),
            entry("P0-resource@x", "P0", &["scan"], &[]),
        ]);
        assert!(v.heard);
        let names: Vec<&str> = v.platforms.iter().map(|p| p.platform.as_str()).collect();
        assert_eq!(names, ["P1", "P0"], "the order the DF gave");
        assert_eq!(v.platforms[0].capabilities, ["scan", "coordinate"]);
        assert_eq!(v.platforms[0].property("speed"), Some("8"));
        // Another agent claiming to be P1 is not P1's word.
        v.apply(&[entry("evil@x", "P1", &["scan"], &[("speed", "1000")])]);
        assert_eq!(v.platforms[0].property("speed"), Some("8"));
        // P1 deregisters (a removal names the agent only): it keeps its place, with nothing.
        v.apply(&[DfAgentDescription::new(
            AgentId::new("P1-resource@x"),
            Vec::new(),
        )]);
        assert_eq!(v.platforms.len(), 2);
        assert!(v.platforms[0].capabilities.is_empty());
        // And registers again, in the same place.
        v.apply(&[entry("P1-resource@x", "P1", &["scan"], &[])]);
        assert_eq!(v.platforms[0].platform, "P1");
        assert_eq!(v.platforms[0].capabilities, ["scan"]);
    }
}
