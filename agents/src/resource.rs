//! The resource agent of a platform (thesis sections 5.3.1, 5.4.2 and 5.4.8).
//!
//! It owns the platform's capabilities and its resource database. At setup it registers
//! one DF service per capability (type = the capability name, property `platform` = the
//! platform's id), which is what the Capability Lookup finds. It answers `fipa-request`s in
//! the ontology [`ONTOLOGY`]:
//!
//! * **Auction** (section 5.4.2): `(bid :node N :earliest T [:free F] [:after (A ...)])` →
//!   `inform` `((result <action> (bid :node N :cost C :start S :end E)))`, where the task
//!   would run from `S = max(T, free)` to `E = S + duration` given the platform's bookings
//!   (and, in an auction within an allocation in progress, the auctioneer's tentative tasks
//!   `A ...` for this platform, free from `F`), and the cost is the thesis's marginal cost
//!   `E - free`; or `refuse` with `(unsupported-capability ...)` when the platform cannot
//!   do N.
//! * **Resource database** (section 5.4.8): `(book :node N :start S :end E)` adds a
//!   booking (`failure` with `(booking-conflict ...)` if it overlaps one, or
//!   `(too-short ...)` if it is shorter than the task's minimum duration),
//!   `(unbook :node N)` removes one, `(bookings)` returns them as booking constraints
//!   `(sequence (booking :node N :start S :end E) ...)`.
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

/// A platform's resource agent.
pub struct ResourceAgent<M: PlatformModel + 'static> {
    model: Arc<M>,
    platform: usize,
    /// The TST's nodes by name (a walk of the tree per lookup would make a bid linear in
    /// the TST's size times the platform's history).
    nodes: Arc<std::collections::HashMap<String, Node>>,
    bookings: Vec<Booking>,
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
    /// The resource agent of platform `platform` of `model`, for the nodes of `tst`.
    pub fn new(model: Arc<M>, platform: usize, tst: Arc<Node>) -> Self {
        let nodes = Arc::new(
            tst.walk()
                .into_iter()
                .map(|n| (n.name.clone(), n.clone()))
                .collect(),
        );
        ResourceAgent {
            model,
            platform,
            nodes,
            bookings: Vec::new(),
        }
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

    /// The duration of `node` after the booked tasks and then the tentative ones named in
    /// `after` (an auctioneer's allocation in progress).
    fn duration_after(&self, node: &Node, after: &[String]) -> i64 {
        let history: Vec<&Node> = self
            .bookings
            .iter()
            .map(|b| b.node.as_str())
            .chain(after.iter().map(String::as_str))
            .filter_map(|n| self.nodes.get(n))
            .filter(|n| self.model.exclusive(n))
            .collect();
        self.model.duration(self.platform, &history, node)
    }
}

impl<M: PlatformModel + 'static> Agent for ResourceAgent<M> {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        let me = ctx.aid().clone();
        let id = self.model.name(self.platform).to_string();
        let services = self
            .model
            .capabilities(self.platform)
            .into_iter()
            .map(|cap| {
                let mut s = ServiceDescription::new(&format!("{id}-{cap}"), &cap);
                s.ontologies = vec![ONTOLOGY.into()];
                s.properties = vec![("platform".into(), id.clone())];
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
        let nodes = r.nodes.clone();
        r.answer(&nodes, action, &f, node_name)
    }
}

impl<M: PlatformModel + 'static> ResourceAgent<M> {
    fn answer(
        &mut self,
        nodes: &std::collections::HashMap<String, Node>,
        action: &Expr,
        f: &rade_acl::expr::Frame<'_>,
        node_name: Option<String>,
    ) -> Reply {
        let r = self;
        let node = node_name.as_deref().and_then(|n| nodes.get(n));
        match f.head {
            "bid" => {
                let Some(node) = node else {
                    return Reply::Refuse(content::reason(
                        Some(action),
                        "unrecognised-value",
                        Some(&format!("no node {:?} in the TST", node_name)),
                    ));
                };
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
                let after: Vec<String> = f
                    .slot("after")
                    .and_then(Expr::as_list)
                    .map(|l| {
                        l.iter()
                            .filter_map(Expr::as_text)
                            .map(str::to_string)
                            .collect()
                    })
                    .unwrap_or_default();
                if let Some(unknown) = after.iter().find(|n| !nodes.contains_key(*n)) {
                    return Reply::Refuse(content::reason(
                        Some(action),
                        "unrecognised-value",
                        Some(&format!("no node {unknown:?} in the TST")),
                    ));
                }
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
                let (Some(node), Some(start), Some(end)) =
                    (node, number(f, "start"), number(f, "end"))
                else {
                    return Reply::Refuse(content::reason(
                        Some(action),
                        "missing-argument",
                        Some(":node, :start and :end"),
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
                    let exclusive =
                        |b: &&Booking| nodes.get(&b.node).is_some_and(|n| r.model.exclusive(n));
                    if let Some(b) = r
                        .bookings
                        .iter()
                        .filter(exclusive)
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
                        Reply::Inform(content::done(action))
                    }
                    None => {
                        Reply::Failure(content::reason(Some(action), "not-booked", Some(&name)))
                    }
                }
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

/// `(bid :node N :earliest T)`.
pub fn bid_act(node: &str, earliest: i64) -> Expr {
    Expr::list([
        Expr::word("bid"),
        Expr::word(":node"),
        Expr::word(node.to_string()),
        Expr::word(":earliest"),
        Expr::Num(earliest.to_string()),
    ])
}

/// `(bid :node N :earliest T :free F :after (A B ...))`: a bid within an allocation in
/// progress, where the platform is free from `F` after the tentative tasks `A B ...`.
pub fn what_if_bid_act(node: &str, earliest: i64, free: i64, after: &[String]) -> Expr {
    Expr::list([
        Expr::word("bid"),
        Expr::word(":node"),
        Expr::word(node.to_string()),
        Expr::word(":earliest"),
        Expr::Num(earliest.to_string()),
        Expr::word(":free"),
        Expr::Num(free.to_string()),
        Expr::word(":after"),
        Expr::list(after.iter().map(|n| Expr::word(n.clone()))),
    ])
}

/// `(book :node N :start S :end E)`.
pub fn book_act(node: &str, start: i64, end: i64) -> Expr {
    Expr::list([
        Expr::word("book"),
        Expr::word(":node"),
        Expr::word(node.to_string()),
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
