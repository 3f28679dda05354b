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
//! node does ([`task_expr`]: `(elementary load-box 0 1)`, or a composite node's kind). The
//! agent is given no TST and keeps no copy of one, so it prices and books the nodes of any
//! mission, and it knows of its platform only its own model.
//!
//! * **Auction** (section 5.4.2): `(bid :node N :task T :earliest E [:free F]
//!   [:after (sequence (task :node A :task TA) ...)])` → `inform`
//!   `((result <action> (bid :node N :cost C :start S :end E)))`, where the task would run
//!   from `S = max(E, free)` to `E = S + duration` given the platform's bookings (and, in an
//!   auction within an allocation in progress, the auctioneer's tentative tasks `A ...` for
//!   this platform, free from `F`), and the cost is the thesis's marginal cost `E - free`;
//!   or `refuse` with `(unsupported-capability ...)` when the platform cannot do N.
//! * **Resource database** (section 5.4.8): `(book :node N :task T :start S :end E)` adds a
//!   booking (`failure` with `(booking-conflict ...)` if it overlaps one, or
//!   `(too-short ...)` if it is shorter than the task's minimum duration),
//!   `(unbook :node N)` removes one, `(bookings)` returns them as booking constraints
//!   `(sequence (booking :node N :start S :end E) ...)`.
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

use crate::allocate::PlatformModel;

/// The ontology of the delegation framework's messages.
pub const ONTOLOGY: &str = "rade-delegation";

/// One booked task.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Booking {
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
    /// describes the tasks it is about (see [`task_expr`]), so it prices and books the nodes
    /// of any mission. Only platform `platform` of `model` is ever consulted; a model that
    /// holds that platform alone (e.g. `rade_platforms::carrier::Instance::only`) is all it
    /// needs.
    pub fn new(model: Arc<M>, platform: usize) -> Self {
        ResourceAgent {
            model,
            platform,
            publish: Publish::default(),
            bookings: Vec::new(),
            booked: Vec::new(),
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

    fn free(&self) -> i64 {
        self.bookings.iter().map(|b| b.end).max().unwrap_or(0)
    }

    fn duration(&self, node: &Node) -> i64 {
        self.duration_after(node, &[])
    }

    /// The duration of `node` after the booked tasks and then the tentative ones in
    /// `after` (an auctioneer's allocation in progress), in order.
    fn duration_after(&self, node: &Node, after: &[Node]) -> i64 {
        let history: Vec<&Node> = self
            .booked
            .iter()
            .chain(after)
            .filter(|n| self.model.exclusive(n))
            .collect();
        self.model.duration(self.platform, &history, node)
    }
}

impl<M: PlatformModel + 'static> Agent for ResourceAgent<M> {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        let me = ctx.aid().clone();
        let id = self.model.name(self.platform).to_string();
        let mut properties = vec![("platform".to_string(), id.clone())];
        if self.publish == Publish::Specification {
            properties.extend(self.model.published(self.platform));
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
        let df = df_aid(ctx.platform());
        ctx.register_responder(Protocol::Request, ResourceRequests);
        if let Err(e) = ctx.initiate(
            Protocol::Request,
            client::register(&df, &DfAgentDescription::new(me, services)),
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

/// A frame slot's integer value.
pub(crate) fn number(f: &rade_acl::expr::Frame<'_>, slot: &str) -> Option<i64> {
    f.slot(slot)
        .and_then(Expr::as_text)
        .and_then(|t| t.parse().ok())
}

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
        _ctx: &mut AgentContext<ResourceAgent<M>>,
    ) -> Reply {
        let (action, act) = match content::read_request(request.content.as_deref().unwrap_or("")) {
            Ok(x) => x,
            Err(why) => return Reply::NotUnderstood(why),
        };
        let action = &action;
        let Some(f) = act.frame() else {
            return Reply::NotUnderstood(content::reason(Some(action), "unsupported-act", None));
        };
        let node_name = f.slot("node").and_then(Expr::as_text).map(str::to_string);
        r.answer(action, &f, node_name)
    }
}

/// A request's `:task` slot read as the node `name` (see [`task_expr`]); `Err` is the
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
    items.iter().map(read_named_task).collect()
}

/// Reads `(task :node N :task T)`.
pub fn read_named_task(e: &Expr) -> Result<Node, String> {
    let f = e
        .frame()
        .filter(|f| f.is("task"))
        .ok_or_else(|| format!("expected (task :node N :task T), got {e}"))?;
    let name = f
        .slot("node")
        .and_then(Expr::as_text)
        .ok_or("a task without :node")?;
    let task = f.slot("task").ok_or("a task without :task")?;
    read_task(name, task)
}

/// `(task :node N :task T)`: a node named and described for a resource agent.
pub fn named_task_expr(node: &Node) -> Expr {
    Expr::list([
        Expr::word("task"),
        Expr::word(":node"),
        Expr::word(node.name.clone()),
        Expr::word(":task"),
        task_expr(node),
    ])
}

/// What a node does, as a resource agent is told it: a leaf `(elementary NAME ARG ...)` or
/// `(goal NAME ARG ...)` (names as words, numbers as numbers, strings as strings), a
/// composite node its kind alone (`(sequence)`, `(concurrent)`, `(while)`, `(if)`): what a
/// platform needs to price a node it has never seen, whatever TST it belongs to.
pub fn task_expr(node: &Node) -> Expr {
    use rade_tst::{Arg, Task};
    let (head, name, args) = match &node.task {
        Task::Action { name, args } => ("elementary", name, args),
        Task::Goal { name, args } => ("goal", name, args),
        _ => return Expr::list([Expr::word(node.kind())]),
    };
    let mut items = vec![Expr::word(head), Expr::word(name.clone())];
    items.extend(args.iter().map(|a| match a {
        Arg::Name(n) => Expr::word(n.clone()),
        Arg::Num(x) => Expr::Num(x.to_string()),
        Arg::Str(s) => Expr::string(s.clone()),
    }));
    Expr::List(items)
}

/// Reads [`task_expr`]'s form back as a node named `name` (a composite one without
/// children: only its kind matters to a resource model).
pub fn read_task(name: &str, e: &Expr) -> Result<Node, String> {
    use rade_tst::{Arg, Task};
    let bad = || format!("{name}: unreadable task {e}");
    let items = e.as_list().ok_or_else(bad)?;
    let head = match items.first() {
        Some(Expr::Word(w)) => w.as_str(),
        _ => return Err(bad()),
    };
    let leaf = |items: &[Expr]| -> Result<(String, Vec<Arg>), String> {
        let Some(Expr::Word(n)) = items.first() else {
            return Err(bad());
        };
        let args = items[1..]
            .iter()
            .map(|a| match a {
                Expr::Word(w) => Ok(Arg::Name(w.clone())),
                Expr::Str(s) => Ok(Arg::Str(s.clone())),
                Expr::Num(x) => x
                    .parse()
                    .map(Arg::Num)
                    .map_err(|_| format!("{name}: {x} is not a whole number")),
                _ => Err(bad()),
            })
            .collect::<Result<_, _>>()?;
        Ok((n.clone(), args))
    };
    let task = match head {
        "elementary" => {
            let (name, args) = leaf(&items[1..])?;
            Task::Action { name, args }
        }
        "goal" => {
            let (name, args) = leaf(&items[1..])?;
            Task::Goal { name, args }
        }
        "sequence" if items.len() == 1 => Task::Sequence(Vec::new()),
        "concurrent" if items.len() == 1 => Task::Concurrent(Vec::new()),
        // A loop or select node takes no time itself; as a resource model sees it, it is a
        // composite node like the others.
        "while" | "if" if items.len() == 1 => Task::Sequence(Vec::new()),
        _ => return Err(bad()),
    };
    Ok(Node::new(name, task))
}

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
                    Err(why) => {
                        return Reply::Refuse(content::reason(
                            Some(action),
                            "unrecognised-value",
                            Some(&why),
                        ))
                    }
                };
                let free = r.free().max(number(f, "free").unwrap_or(0));
                let start = earliest.max(free);
                // Both within MAX_TIME, and so is any duration a validated model gives; a
                // model that gives more is refused rather than wrapped.
                let Some(end) = start.checked_add(r.duration_after(node, &after)) else {
                    return Reply::Failure(content::reason(
                        Some(action),
                        "internal-error",
                        Some("the duration does not fit in 64 bits"),
                    ));
                };
                let bid = Expr::list([
                    Expr::word("bid"),
                    Expr::word(":node"),
                    Expr::word(node.name.clone()),
                    Expr::word(":cost"),
                    Expr::Num((end - free).to_string()),
                    Expr::word(":start"),
                    Expr::Num(start.to_string()),
                    Expr::word(":end"),
                    Expr::Num(end.to_string()),
                ]);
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
                if r.bookings.iter().any(|b| b.node == node.name) {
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
                }
                let need = r.duration(node);
                if end - start < need {
                    return Reply::Failure(content::reason(
                        Some(action),
                        "too-short",
                        Some(&format!("{} needs at least {need}", node.name)),
                    ));
                }
                r.bookings.push(Booking {
                    node: node.name.clone(),
                    start,
                    end,
                });
                r.booked.push(node.clone());
                Reply::Inform(content::done(action))
            }
            "unbook" => {
                let Some(name) = node_name else {
                    return Reply::Refuse(content::reason(
                        Some(action),
                        "missing-argument",
                        Some(":node"),
                    ));
                };
                match r.bookings.iter().position(|b| b.node == name) {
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
                    Err(why) => {
                        return Reply::Refuse(content::reason(
                            Some(action),
                            "unrecognised-value",
                            Some(&why),
                        ))
                    }
                };
                if let Some(n) = tasks.iter().find(|n| !r.model.capable(r.platform, n)) {
                    return Reply::Refuse(content::reason(
                        Some(action),
                        "unsupported-capability",
                        Some(&format!("{} ({})", n.name, n.kind())),
                    ));
                }
                let mut least = vec![Expr::word("sequence")];
                let mut before: Vec<Node> = Vec::new();
                for n in &tasks {
                    if n.is_leaf() {
                        least.push(Expr::list([
                            Expr::word("least"),
                            Expr::word(":node"),
                            Expr::word(n.name.clone()),
                            Expr::word(":duration"),
                            Expr::Num(r.duration_after(n, &before).to_string()),
                        ]));
                        before.push(n.clone());
                    }
                }
                let answer = Expr::list([
                    Expr::word("constraints"),
                    Expr::word(":free"),
                    Expr::Num(r.free().to_string()),
                    Expr::word(":least"),
                    Expr::List(least),
                ]);
                Reply::Inform(content::result(action, answer))
            }
            "bookings" => {
                let mut seq = vec![Expr::word("sequence")];
                for b in &r.bookings {
                    seq.push(Expr::list([
                        Expr::word("booking"),
                        Expr::word(":node"),
                        Expr::word(b.node.clone()),
                        Expr::word(":start"),
                        Expr::Num(b.start.to_string()),
                        Expr::word(":end"),
                        Expr::Num(b.end.to_string()),
                    ]));
                }
                Reply::Inform(content::result(action, Expr::List(seq)))
            }
            other => Reply::Refuse(content::reason(
                Some(action),
                "unsupported-function",
                Some(other),
            )),
        }
    }
}

/// A request to a resource agent.
pub fn request(to: &rade_acl::AgentId, act: Expr) -> AclMessage {
    AclMessage::new(rade_acl::Performative::Request)
        .with_receiver(to.clone())
        .with_protocol("fipa-request")
        .with_language(content::SL0)
        .with_ontology(ONTOLOGY)
        .with_content(content::content_of([content::action(to, act)]))
}

/// `(bid :node N :task T :earliest E)`: what `node` would cost this platform, starting no
/// earlier than `earliest`.
pub fn bid_act(node: &Node, earliest: i64) -> Expr {
    Expr::list([
        Expr::word("bid"),
        Expr::word(":node"),
        Expr::word(node.name.clone()),
        Expr::word(":task"),
        task_expr(node),
        Expr::word(":earliest"),
        Expr::Num(earliest.to_string()),
    ])
}

/// `(bid :node N :task T :earliest E :free F :after (sequence (task :node A :task TA) ...))`:
/// a bid within an allocation in progress, where the platform is free from `F` after the
/// tentative tasks `after`, in order. Every task is described, not only named: the bidder
/// needs no copy of the TST.
pub fn what_if_bid_act(node: &Node, earliest: i64, free: i64, after: &[&Node]) -> Expr {
    let mut seq = vec![Expr::word("sequence")];
    seq.extend(after.iter().map(|n| named_task_expr(n)));
    Expr::list([
        Expr::word("bid"),
        Expr::word(":node"),
        Expr::word(node.name.clone()),
        Expr::word(":task"),
        task_expr(node),
        Expr::word(":earliest"),
        Expr::Num(earliest.to_string()),
        Expr::word(":free"),
        Expr::Num(free.to_string()),
        Expr::word(":after"),
        Expr::List(seq),
    ])
}

/// `(book :node N :task T :start S :end E)`.
pub fn book_act(node: &Node, start: i64, end: i64) -> Expr {
    Expr::list([
        Expr::word("book"),
        Expr::word(":node"),
        Expr::word(node.name.clone()),
        Expr::word(":task"),
        task_expr(node),
        Expr::word(":start"),
        Expr::Num(start.to_string()),
        Expr::word(":end"),
        Expr::Num(end.to_string()),
    ])
}

/// Reads `(bid :cost C :start S :end E)` out of an auction answer.
pub fn read_bid(content_text: &str) -> Option<(i64, i64, i64)> {
    let terms = content::terms(content_text).ok()?;
    let items = terms.first()?.as_list()?;
    let bid = items.last()?.frame()?;
    if !bid.is("bid") {
        return None;
    }
    Some((
        number(&bid, "cost")?,
        number(&bid, "start")?,
        number(&bid, "end")?,
    ))
}

/// `(constraints :tasks (sequence (task :node N :task T) ...))`: asks a platform for its own
/// constraints on `tasks` (in the order it would do them).
pub fn constraints_act(tasks: &[&Node]) -> Expr {
    let mut seq = vec![Expr::word("sequence")];
    seq.extend(tasks.iter().map(|n| named_task_expr(n)));
    Expr::list([
        Expr::word("constraints"),
        Expr::word(":tasks"),
        Expr::List(seq),
    ])
}

/// A platform's own constraints on the tasks of an allocation (see [`constraints_act`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OwnConstraints {
    /// No task starts before this (the end of the platform's bookings).
    pub free: i64,
    /// Each exclusive leaf's least duration, by node name.
    pub least: Vec<(String, i64)>,
}

/// Reads the answer to [`constraints_act`].
pub fn read_constraints(content_text: &str) -> Result<OwnConstraints, String> {
    let terms = content::terms(content_text).map_err(|e| e.to_string())?;
    let f = terms
        .first()
        .and_then(Expr::as_list)
        .and_then(|items| items.last())
        .and_then(Expr::frame)
        .filter(|f| f.is("constraints"))
        .ok_or("not a (result ... (constraints ...)) answer")?;
    let free = number(&f, "free").ok_or("no :free")?;
    let mut least = Vec::new();
    let items = f.slot("least").and_then(Expr::as_list).ok_or("no :least")?;
    for e in items.iter().skip(1) {
        let l = e
            .frame()
            .filter(|l| l.is("least"))
            .ok_or_else(|| format!("expected (least :node N :duration D), got {e}"))?;
        let node = l.slot("node").and_then(Expr::as_text).ok_or("no :node")?;
        let d = number(&l, "duration").ok_or("no :duration")?;
        least.push((node.to_string(), d));
    }
    Ok(OwnConstraints { free, least })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rade_tst::{Arg, Task};

    #[test]
    fn a_task_reads_back_as_it_was_described() {
        let leaf = Node::new(
            "tau3",
            Task::Action {
                name: "fly-to".into(),
                args: vec![
                    Arg::Name("AreaA".into()),
                    Arg::Num(-7),
                    Arg::Str("a \"b\"".into()),
                ],
            },
        );
        let back = read_task("tau3", &task_expr(&leaf)).expect("reads");
        assert_eq!(back, leaf);
        let goal = Node::new(
            "g",
            Task::Goal {
                name: "relay".into(),
                args: vec![Arg::Num(3)],
            },
        );
        assert_eq!(read_task("g", &task_expr(&goal)).expect("reads"), goal);
        let seq = Node::new("s", Task::Sequence(vec![leaf.clone()]));
        let back = read_task("s", &task_expr(&seq)).expect("reads");
        assert_eq!(back.kind(), "sequence");
        assert!(!back.is_leaf());
        // Through the text form, as a peer sends it.
        let text = named_task_expr(&leaf).to_string();
        let parsed = rade_acl::codec::parse_expr(&text).expect("SL");
        assert_eq!(read_named_task(&parsed).expect("reads"), leaf);
    }

    #[test]
    fn unreadable_tasks_are_errors_with_the_node_named() {
        for text in [
            "(elementary)",
            "(elementary load-box 1.5)",
            "(sequence x)",
            "(jump 3)",
            "load-box",
            "(elementary (a b))",
        ] {
            let e = rade_acl::codec::parse_expr(text).expect("SL");
            let err = read_task("tau9", &e).expect_err(text);
            assert!(err.contains("tau9"), "{text}: {err}");
        }
    }
}
