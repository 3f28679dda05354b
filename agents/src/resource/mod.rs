//! The resource agent of a platform (thesis sections 5.3.1, 5.4.2 and 5.4.8).
//!
//! It owns the platform's capabilities and its resource database. At setup it registers
//! one DF service per capability (type = the capability name, property `platform` = the
//! platform's id, and, unless told to publish only its capabilities ([`Publish`]), the
//! platform's specification as further properties), which is what the Capability Lookup
//! finds and what delegators model the platform from. It answers `fipa-request`s in
//! the ontology [`ONTOLOGY`]:
//!
//! Every request describes the tasks it is about: `:node N :task T`, where `T` is what the
//! node does ([`rade_ontology::resource::task_expr`]: `(elementary load-box 0 1)`, or a composite node's kind). The
//! agent is given no TST and keeps no copy of one, so it prices and books the nodes of any
//! mission, and it knows of its platform only its own model.
//!
//! * **Auction** (section 5.4.2): `(bid :node N :task T :earliest E [:free F]
//!   [:after (sequence (task :node A :task TA) ...)])` → `inform`
//!   `((result <action> (bid :node N :cost C :start S :end E)))`, where the task would run
//!   from `S = max(E, free)` to `E = S + duration` given the platform's bookings (and, in an
//!   auction within an allocation in progress, the auctioneer's tentative tasks `A ...` for
//!   this platform, free from `F`), and the cost is the thesis's marginal cost `E - free`;
//!   or `refuse` with `(unsupported-capability ...)` when the platform cannot do N. A bid
//!   for a composite node at the head of a compound task may add `:compound (sequence
//!   (task :node A :task TA) ...)`, the compound's leaves ([`rade_ontology::resource::compound_bid_act`]): the
//!   duration is then theirs, the exclusive ones one after another after the tentative
//!   tasks, and a leaf the platform cannot do refuses the bid.
//! * **Resource database** (section 5.4.8): `(book :node N :task T :start S :end E)` adds a
//!   booking and answers `((result <action> (booked :node N :parameters (sequence
//!   (parameter :name V :value X) ...))))`, the values the platform gives the node's free
//!   parameters for that interval (a flying action's speed within its range:
//!   [`PlatformModel::parameters`]); `failure` with `(booking-conflict ...)` if it overlaps
//!   one, or `(too-short ...)` if it is shorter than the task's minimum duration;
//!   `(unbook :node N)` removes one, `(bookings)` returns them as booking constraints
//!   `(sequence (booking :node N :start S :end E) ...)`. Both `book` and `unbook` may name
//!   the node's `:mission M`: node names are unique within a mission, not across missions
//!   (the same TST delegated again is a new mission with the same names).
//! * **A cancelled mission** (repair, issue 14): `(cancel-mission :mission M :keep (sequence
//!   N ...) :free-from F)` releases `M`'s bookings of the nodes not kept (those that did not
//!   run), makes the platform free from `F` at the earliest, and publishes the new state in
//!   the DF like `(publish-state)`; answered `inform` done once the DF has it.
//! * **Its own constraints** (for the DisCSP check, section 4.4): `(constraints :tasks
//!   (sequence (task :node N :task T) ...))`, the tasks an allocation gives this platform in
//!   the order it would do them → `inform` `((result <action> (constraints :free F :least
//!   (sequence (least :node N :duration D) ...))))`: no task may start before `F` (the end of
//!   its bookings), and each exclusive leaf takes at least `D` after the bookings and the
//!   tasks before it. This is the platform's private view, which its DisCSP node holds and
//!   the delegator's own model may not share.
//!
//! Durations come from the platform's [`PlatformModel`], evaluated for the platform's state
//! after its booked tasks (the capability loader's abstract → concrete step).

use std::sync::Arc;

use rade_acl::content;
use rade_acl::Expr;
use rade_acl::{AclMessage, Protocol};
use rade_df::{client, df_aid, DfAgentDescription, ServiceDescription};
use rade_runtime::{Agent, AgentContext, Reply, ResponderHandler};
use rade_tst::Node;

use rade_ontology::resource::{
    bid_answer, booked_answer, bookings_answer, constraints_answer, number, read_named_task,
    read_task, OwnConstraints, ONTOLOGY,
};
use rade_tst::PlatformModel;

/// One booked task.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Booking {
    /// The mission the node is part of (empty: a booking outside any mission).
    pub mission: String,
    pub node: String,
    pub start: i64,
    pub end: i64,
}

/// What a resource agent publishes about its platform in the DF.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Publish {
    /// Its capabilities and its specification ([`PlatformModel::published`]): what lets a
    /// delegator model it exactly.
    #[default]
    Specification,
    /// Its capabilities only: delegators then know its durations only as lower bounds, and
    /// learn the rest from its bids and its own constraints.
    Capabilities,
}

/// A platform's resource agent.
pub struct ResourceAgent<M: PlatformModel + 'static> {
    model: Arc<M>,
    platform: usize,
    publish: Publish,
    bookings: Vec<Booking>,
    /// The booked tasks, as the booking requests described them (parallel to `bookings`).
    booked: Vec<Node>,
    /// Free no earlier than this, whatever the bookings say: a cancelled mission's tasks
    /// ran until then (`cancel-mission :free-from`).
    floor: i64,
    /// The platform's private bookings (start, end): honoured, never published
    /// ([`PlatformModel::private_bookings`]).
    private: Vec<(i64, i64)>,
}

impl<M: PlatformModel + 'static> std::fmt::Debug for ResourceAgent<M> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ResourceAgent")
            .field("platform", &self.model.name(self.platform))
            .field("bookings", &self.bookings)
            .finish()
    }
}

impl<M: PlatformModel + 'static> ResourceAgent<M> {
    /// The resource agent of platform `platform` of `model`. It knows no TST: every request
    /// describes the tasks it is about (see [`rade_ontology::resource::task_expr`]), so it prices and books the nodes
    /// of any mission. Only platform `platform` of `model` is ever consulted; a model that
    /// holds that platform alone (e.g. `rade_platforms::carrier::Instance::only`) is all it
    /// needs.
    pub fn new(model: Arc<M>, platform: usize) -> Self {
        let private = model.private_bookings(platform);
        ResourceAgent {
            private,
            model,
            platform,
            publish: Publish::default(),
            bookings: Vec::new(),
            booked: Vec::new(),
            floor: 0,
        }
    }

    /// Publishing `publish` in the DF.
    pub fn publishing(mut self, publish: Publish) -> Self {
        self.publish = publish;
        self
    }

    /// The bookings, in the order they were made.
    pub fn bookings(&self) -> &[Booking] {
        &self.bookings
    }

    /// When the platform is free: after its bookings, its private ones included.
    fn free(&self) -> i64 {
        self.private
            .iter()
            .map(|b| b.1)
            .max()
            .unwrap_or(0)
            .max(self.public_free())
    }

    /// When the platform says it is free: after the bookings it publishes.
    fn public_free(&self) -> i64 {
        self.bookings
            .iter()
            .map(|b| b.end)
            .max()
            .unwrap_or(0)
            .max(self.floor)
    }

    /// `(cancel-mission :mission M :keep (sequence N ...) :free-from F)`: mission `M`'s
    /// bookings of nodes not in `keep` (those that did not run) are released, the
    /// platform is free from `F` at the earliest (when its part of `M` stopped), and the
    /// DF description is brought up to date, as after `publish-state`.
    fn cancel_mission(
        &mut self,
        request: &AclMessage,
        action: &Expr,
        f: &rade_acl::expr::Frame<'_>,
        ctx: &mut AgentContext<Self>,
    ) -> Reply {
        let mission = mission_of(f);
        let keep: Vec<String> = match f.slot("keep").map(names_of) {
            Some(Ok(k)) => k,
            Some(Err(why)) => return unrecognised(action, &why),
            None => Vec::new(),
        };
        if let Some(slot) = bad_time(f, &["free-from"]) {
            return refuse_time(action, slot);
        }
        let mut i = 0;
        while i < self.bookings.len() {
            let b = &self.bookings[i];
            if b.mission == mission && !keep.contains(&b.node) {
                self.bookings.remove(i);
                self.booked.remove(i);
            } else {
                i += 1;
            }
        }
        self.floor = self.floor.max(number(f, "free-from").unwrap_or(0));
        self.publish_state(request, action, ctx)
    }

    fn duration(&self, node: &Node) -> i64 {
        self.duration_after(node, &[])
    }

    /// The duration of `node` after the booked tasks and then the tentative ones in
    /// `after` (an auctioneer's allocation in progress), in order.
    fn duration_after(&self, node: &Node, after: &[Node]) -> i64 {
        self.model
            .duration(self.platform, &self.history(after), node)
    }

    /// The exclusive tasks before whatever comes next: the bookings, then `after`.
    fn history<'a>(&'a self, after: &'a [Node]) -> Vec<&'a Node> {
        self.booked
            .iter()
            .chain(after)
            .filter(|n| self.model.exclusive(n))
            .collect()
    }

    /// How long a compound task's leaves `work` take after the bookings and the tentative
    /// tasks `after` ([`rade_tst::compound_work`]).
    fn compound_duration(&self, work: &[Node], after: &[Node]) -> Option<i64> {
        let work: Vec<&Node> = work.iter().collect();
        rade_tst::compound_work(&*self.model, self.platform, &self.history(after), &work)
    }
}

impl<M: PlatformModel + 'static> ResourceAgent<M> {
    /// The DF description of this platform as it stands: its capabilities, and as service
    /// properties its name, what it publishes of its specification in its state after its
    /// bookings, and when it is free (`free-from`, once it has bookings).
    fn description(&self, me: rade_acl::AgentId) -> DfAgentDescription {
        let id = self.model.name(self.platform).to_string();
        let mut properties = vec![("platform".to_string(), id.clone())];
        if self.publish == Publish::Specification {
            properties.extend(
                self.model
                    .published_after(self.platform, &self.history(&[])),
            );
        }
        if !self.bookings.is_empty() || self.floor > 0 {
            properties.push(("free-from".into(), self.public_free().to_string()));
        }
        let services = self
            .model
            .capabilities(self.platform)
            .into_iter()
            .map(|cap| {
                let mut s = ServiceDescription::new(&format!("{id}-{cap}"), &cap);
                s.ontologies = vec![ONTOLOGY.into()];
                s.properties = properties.clone();
                s
            })
            .collect();
        DfAgentDescription::new(me, services)
    }

    /// `(publish-state)`: the DF description is brought up to date with the bookings (a
    /// delegation was accepted: the next mission is allocated around them); answered
    /// `inform` done once the DF has it, so that every delegator subscribed has been told.
    fn publish_state(
        &mut self,
        request: &AclMessage,
        action: &Expr,
        ctx: &mut AgentContext<Self>,
    ) -> Reply {
        let df = df_aid(ctx.platform());
        let msg = client::modify(&df, &self.description(ctx.aid().clone()));
        let handler = Republished {
            cid: request.conversation_id.clone().unwrap_or_default(),
            initiator: request.sender_name().to_string(),
            action: action.clone(),
        };
        match ctx.initiate(Protocol::Request, msg, handler) {
            Ok(_) => Reply::Later,
            Err(e) => Reply::Failure(content::reason(
                Some(action),
                "internal-error",
                Some(&format!("the DF: {e}")),
            )),
        }
    }
}

/// The DF's answer to a `publish-state`'s modification, passed on.
struct Republished {
    cid: String,
    initiator: String,
    action: Expr,
}

impl<M: PlatformModel + 'static> rade_runtime::InitiatorHandler<ResourceAgent<M>> for Republished {
    fn handle_inform(
        &mut self,
        _: &mut ResourceAgent<M>,
        _: &AclMessage,
        ctx: &mut AgentContext<ResourceAgent<M>>,
    ) {
        let _ = ctx.respond(
            &self.cid,
            &self.initiator,
            Reply::Inform(content::done(&self.action)),
        );
    }
    fn handle_no_result(
        &mut self,
        _: &mut ResourceAgent<M>,
        why: &str,
        ctx: &mut AgentContext<ResourceAgent<M>>,
    ) {
        let reply = Reply::Failure(content::reason(
            Some(&self.action),
            "internal-error",
            Some(why),
        ));
        let _ = ctx.respond(&self.cid, &self.initiator, reply);
    }
}

impl<M: PlatformModel + 'static> Agent for ResourceAgent<M> {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        let me = ctx.aid().clone();
        let id = self.model.name(self.platform).to_string();
        let description = self.description(me);
        let df = df_aid(ctx.platform());
        ctx.register_responder(Protocol::Request, ResourceRequests);
        if let Err(e) = ctx.initiate(
            Protocol::Request,
            client::register(&df, &description),
            Registration,
        ) {
            tracing::error!("resource agent of {id}: cannot register with the DF: {e}");
        }
    }

    fn handle_message(&mut self, msg: AclMessage, _ctx: &mut AgentContext<Self>) {
        // The DF's answer to our registration, and anything else unsolicited.
        if msg.performative != rade_acl::Performative::Inform {
            tracing::warn!(
                "resource agent of {}: {}",
                self.model.name(self.platform),
                msg.to_fipa_string()
            );
        }
    }
}

/// Watches the DF registration.
struct Registration;

impl<M: PlatformModel + 'static> rade_runtime::InitiatorHandler<ResourceAgent<M>> for Registration {
    fn handle_no_result(
        &mut self,
        r: &mut ResourceAgent<M>,
        why: &str,
        _: &mut AgentContext<ResourceAgent<M>>,
    ) {
        tracing::error!(
            "the DF did not register {}'s capabilities: {why}",
            r.model.name(r.platform)
        );
    }
}

struct ResourceRequests;

/// The time slots of a request that are present but not a time in `0..=MAX_TIME`
/// ([`rade_constraints::limits`]): a peer's number that rade could not add to exactly.
fn bad_time<'a>(f: &rade_acl::expr::Frame<'_>, slots: &[&'a str]) -> Option<&'a str> {
    let limit = rade_constraints::limits::MAX_TIME;
    slots
        .iter()
        .copied()
        .find(|s| f.slot(s).is_some() && !number(f, s).is_some_and(|v| (0..=limit).contains(&v)))
}

/// The refusal of a request whose slot `slot` is not a usable time.
/// `refuse` with `(unrecognised-value why)`.
fn unrecognised(action: &Expr, why: &str) -> Reply {
    Reply::Refuse(content::reason(
        Some(action),
        "unrecognised-value",
        Some(why),
    ))
}

fn refuse_time(action: &Expr, slot: &str) -> Reply {
    Reply::Refuse(content::reason(
        Some(action),
        "unrecognised-value",
        Some(&format!(
            ":{slot} must be a whole number of time steps from 0 to {}",
            rade_constraints::limits::MAX_TIME
        )),
    ))
}

impl<M: PlatformModel + 'static> ResponderHandler<ResourceAgent<M>> for ResourceRequests {
    fn prepare_response(
        &mut self,
        r: &mut ResourceAgent<M>,
        request: &AclMessage,
        ctx: &mut AgentContext<ResourceAgent<M>>,
    ) -> Reply {
        let (action, act) = match content::read_request(request.content.as_deref().unwrap_or("")) {
            Ok(x) => x,
            Err(why) => return Reply::NotUnderstood(why),
        };
        let action = &action;
        let Some(f) = act.frame() else {
            return Reply::NotUnderstood(content::reason(Some(action), "unsupported-act", None));
        };
        if f.is("publish-state") {
            return r.publish_state(request, action, ctx);
        }
        if f.is("cancel-mission") {
            return r.cancel_mission(request, action, &f, ctx);
        }
        let node_name = f.slot("node").and_then(Expr::as_text).map(str::to_string);
        r.answer(action, &f, node_name)
    }
}

/// A request's `:task` slot read as the node `name` (see [`rade_ontology::resource::task_expr`]); `Err` is the
/// refusal to send.
fn slot_task(
    action: &Expr,
    f: &rade_acl::expr::Frame<'_>,
    name: Option<&str>,
) -> Result<Node, Reply> {
    let (Some(name), Some(task)) = (name, f.slot("task")) else {
        return Err(Reply::Refuse(content::reason(
            Some(action),
            "missing-argument",
            Some(":node and :task (what it does, e.g. (elementary load-box 0 1))"),
        )));
    };
    read_task(name, task).map_err(|why| {
        Reply::Refuse(content::reason(
            Some(action),
            "unrecognised-value",
            Some(&why),
        ))
    })
}

/// The `:after` slot of a bid: the auctioneer's tentative tasks for this platform, each
/// `(task :node N :task T)`.
fn slot_after(f: &rade_acl::expr::Frame<'_>) -> Result<Vec<Node>, String> {
    match f.slot("after") {
        Some(list) => slot_after_list(list),
        None => Ok(Vec::new()),
    }
}

/// A list of `(task :node N :task T)`, bare or as `(sequence ...)`.
fn slot_after_list(list: &Expr) -> Result<Vec<Node>, String> {
    let items = list
        .as_list()
        .ok_or("expected a list of (task :node N :task T)")?;
    let items = match items.first() {
        Some(Expr::Word(w)) if w == "sequence" || w == "set" => &items[1..],
        _ => items,
    };
    if items.len() > MAX_TASKS {
        // Each task's duration reads the ones before it: a longer list is a peer's way of
        // keeping the agent busy, not a mission.
        return Err(format!(
            "{} tasks in one request; at most {MAX_TASKS}",
            items.len()
        ));
    }
    items.iter().map(read_named_task).collect()
}

/// A list of node names, bare or as `(sequence ...)`.
fn names_of(list: &Expr) -> Result<Vec<String>, String> {
    let items = list.as_list().ok_or(":keep is not a list of node names")?;
    let items = match items.first() {
        Some(Expr::Word(w)) if w == "sequence" || w == "set" => &items[1..],
        _ => items,
    };
    if items.len() > MAX_TASKS {
        return Err(format!(
            "{} names in one request; at most {MAX_TASKS}",
            items.len()
        ));
    }
    items
        .iter()
        .map(|e| {
            e.as_text()
                .map(str::to_string)
                .ok_or_else(|| ":keep holds something that is not a node name".to_string())
        })
        .collect()
}

/// The `:mission` slot of a request: the mission its node belongs to (empty if absent).
fn mission_of(f: &rade_acl::expr::Frame<'_>) -> String {
    f.slot("mission")
        .and_then(Expr::as_text)
        .unwrap_or_default()
        .to_string()
}

/// At most how many tasks one request may describe (`:after`, `:tasks`).
pub const MAX_TASKS: usize = 10_000;

impl<M: PlatformModel + 'static> ResourceAgent<M> {
    fn answer(
        &mut self,
        action: &Expr,
        f: &rade_acl::expr::Frame<'_>,
        node_name: Option<String>,
    ) -> Reply {
        let r = self;
        match f.head {
            "bid" => {
                let node = match slot_task(action, f, node_name.as_deref()) {
                    Ok(n) => n,
                    Err(reply) => return reply,
                };
                let node = &node;
                if !r.model.capable(r.platform, node) {
                    return Reply::Refuse(content::reason(
                        Some(action),
                        "unsupported-capability",
                        Some(node.kind()),
                    ));
                }
                if let Some(slot) = bad_time(f, &["earliest", "free"]) {
                    return refuse_time(action, slot);
                }
                let earliest = number(f, "earliest").unwrap_or(0);
                // What-if bids: the auctioneer's tentative tasks for this platform.
                let after = match slot_after(f) {
                    Ok(a) => a,
                    Err(why) => return unrecognised(action, &why),
                };
                let work = match f.slot("compound").map(slot_after_list) {
                    None => Vec::new(),
                    Some(Ok(w)) => w,
                    Some(Err(why)) => return unrecognised(action, &why),
                };
                if let Some(leaf) = work.iter().find(|n| !r.model.capable(r.platform, n)) {
                    return Reply::Refuse(content::reason(
                        Some(action),
                        "unsupported-capability",
                        Some(leaf.kind()),
                    ));
                }
                let free = r.free().max(number(f, "free").unwrap_or(0));
                let start = earliest.max(free);
                let duration = if work.is_empty() {
                    Some(r.duration_after(node, &after))
                } else {
                    r.compound_duration(&work, &after)
                };
                // Both within MAX_TIME, and so is any duration a validated model gives; a
                // model that gives more is refused rather than wrapped.
                let Some(end) = duration.and_then(|d| start.checked_add(d)) else {
                    return Reply::Failure(content::reason(
                        Some(action),
                        "internal-error",
                        Some("the duration does not fit in 64 bits"),
                    ));
                };
                let bid = bid_answer(&node.name, end - free, start, end);
                Reply::Inform(content::result(action, bid))
            }
            "book" => {
                if let Some(slot) = bad_time(f, &["start", "end"]) {
                    return refuse_time(action, slot);
                }
                let node = match slot_task(action, f, node_name.as_deref()) {
                    Ok(n) => n,
                    Err(reply) => return reply,
                };
                let node = &node;
                let (Some(start), Some(end)) = (number(f, "start"), number(f, "end")) else {
                    return Reply::Refuse(content::reason(
                        Some(action),
                        "missing-argument",
                        Some(":node, :task, :start and :end"),
                    ));
                };
                if !r.model.capable(r.platform, node) {
                    return Reply::Refuse(content::reason(
                        Some(action),
                        "unsupported-capability",
                        Some(node.kind()),
                    ));
                }
                let mission = mission_of(f);
                if r.bookings
                    .iter()
                    .any(|b| b.node == node.name && b.mission == mission)
                {
                    return Reply::Failure(content::reason(
                        Some(action),
                        "already-booked",
                        Some(&node.name),
                    ));
                }
                if r.model.exclusive(node) {
                    if let Some(b) = r
                        .bookings
                        .iter()
                        .zip(&r.booked)
                        .filter(|(_, n)| r.model.exclusive(n))
                        .map(|(b, _)| b)
                        .find(|b| start < b.end && b.start < end)
                    {
                        return Reply::Failure(content::reason(
                            Some(action),
                            "booking-conflict",
                            Some(&format!("{} is booked {}..{}", b.node, b.start, b.end)),
                        ));
                    }
                    if let Some(&(a, b)) = r.private.iter().find(|&&(a, b)| start < b && a < end) {
                        return Reply::Failure(content::reason(
                            Some(action),
                            "booking-conflict",
                            Some(&format!("the platform is booked {a}..{b}")),
                        ));
                    }
                }
                let need = r.duration(node);
                if end - start < need {
                    return Reply::Failure(content::reason(
                        Some(action),
                        "too-short",
                        Some(&format!("{} needs at least {need}", node.name)),
                    ));
                }
                // The platform gives the node's free parameters values for this interval
                // (its speed within its range, say), after the tasks booked before it.
                let parameters = {
                    let history: Vec<&Node> =
                        r.booked.iter().filter(|n| r.model.exclusive(n)).collect();
                    r.model.parameters(r.platform, &history, node, end - start)
                };
                r.bookings.push(Booking {
                    mission,
                    node: node.name.clone(),
                    start,
                    end,
                });
                r.booked.push(node.clone());
                let answer = booked_answer(&node.name, &parameters);
                Reply::Inform(content::result(action, answer))
            }
            "unbook" => {
                let Some(name) = node_name else {
                    return Reply::Refuse(content::reason(
                        Some(action),
                        "missing-argument",
                        Some(":node"),
                    ));
                };
                let mission = mission_of(f);
                match r
                    .bookings
                    .iter()
                    .position(|b| b.node == name && b.mission == mission)
                {
                    Some(i) => {
                        r.bookings.remove(i);
                        r.booked.remove(i);
                        Reply::Inform(content::done(action))
                    }
                    None => {
                        Reply::Failure(content::reason(Some(action), "not-booked", Some(&name)))
                    }
                }
            }
            "constraints" => {
                let tasks = match f
                    .slot("tasks")
                    .map(slot_after_list)
                    .unwrap_or_else(|| Err(":tasks is missing".into()))
                {
                    Ok(t) => t,
                    Err(why) => return unrecognised(action, &why),
                };
                if let Some(n) = tasks.iter().find(|n| !r.model.capable(r.platform, n)) {
                    return Reply::Refuse(content::reason(
                        Some(action),
                        "unsupported-capability",
                        Some(&format!("{} ({})", n.name, n.kind())),
                    ));
                }
                let mut least = Vec::new();
                let mut before: Vec<Node> = Vec::new();
                for n in &tasks {
                    if n.is_leaf() {
                        least.push((n.name.clone(), r.duration_after(n, &before)));
                        before.push(n.clone());
                    }
                }
                let own = OwnConstraints {
                    free: r.free(),
                    least,
                };
                Reply::Inform(content::result(action, constraints_answer(&own)))
            }
            "bookings" => {
                let bookings: Vec<(String, i64, i64)> = r
                    .bookings
                    .iter()
                    .map(|b| (b.node.clone(), b.start, b.end))
                    .collect();
                Reply::Inform(content::result(action, bookings_answer(&bookings)))
            }
            other => Reply::Refuse(content::reason(
                Some(action),
                "unsupported-function",
                Some(other),
            )),
        }
    }
}
