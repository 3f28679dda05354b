//! The Directory Facilitator: the yellow pages of a rade platform (SC00023K).
//!
//! This crate owns service registration and discovery: [`model`] (the
//! `df-agent-description` and `service-description` terms), [`store`] (the registrations
//! with owners and lease times, and subscriptions, as a plain data structure), the
//! [`DfAgent`] that serves them over `fipa-request` (register, deregister, modify, search)
//! and `fipa-subscribe`, and [`client`] functions that build those requests and read the
//! answers. It depends on `rade-acl` and `rade-runtime`, never on the delegation agents.
//!
//! Rules: only the agent that registered an entry may modify or deregister it (others get
//! `refuse` with `unauthorised`); an entry whose lease time has passed is no longer found
//! and is swept within [`SWEEP_INTERVAL`], and subscribers hear of it; a search without
//! `:max-results` (or with a negative one) returns every match (JADE's `DFService`
//! behaviour, not FIPA's default of 1). Subscription notifications carry the matching
//! entries; a removed entry is notified as its description without services (JADE's
//! convention). Searches answer in the order entries were registered.
//!
//! **FIPA Subscribe with the DF** (`cargo run -p rade --example subscribe_df`, the program
//! in `scenarios/examples/`, run as this crate's doc test): a watcher subscribes to the services
//! of type `scan`, then starts a UAV that registers one, and the DF tells the watcher.
//!
#![doc = concat!("```\n", include_str!("../../scenarios/examples/subscribe_df.rs"), "```")]
#![warn(missing_docs)]

pub mod client;
pub mod model;
pub mod store;

use std::time::Duration;

use rade_acl::content::{self, ContentError};
use rade_acl::{AclMessage, AgentId, Expr, Performative, Protocol, Timestamp};
use rade_runtime::{Agent, AgentContext, AmsError, Platform, Reply, ResponderHandler};

pub use model::{DfAgentDescription, ServiceDescription};
pub use store::{Change, DfError, Directory, Subscription};

/// How often the DF sweeps expired leases.
pub const SWEEP_INTERVAL: Duration = Duration::from_millis(100);

/// The DF's identifier on `platform`.
pub fn df_aid(platform: &(impl rade_runtime::Names + ?Sized)) -> AgentId {
    AgentId::new(rade_runtime::Names::full_name(platform, "df"))
}

/// Starts the DF on `platform` under the name `df`, one of the platform's services
/// ([`Platform::mark_service`]: `Platform::run_until_done` does not wait for it).
pub fn start(platform: &Platform) -> Result<AgentId, AmsError> {
    let aid = platform.spawn("df", DfAgent::default())?;
    platform.mark_service("df");
    Ok(aid)
}

/// The DF as an agent.
#[derive(Debug, Default)]
pub struct DfAgent {
    directory: Directory,
}

impl DfAgent {
    /// The registrations.
    pub fn directory(&self) -> &Directory {
        &self.directory
    }
}

impl Agent for DfAgent {
    fn setup(&mut self, ctx: &mut AgentContext<Self>) {
        ctx.register_responder(Protocol::Request, DfRequests);
        ctx.register_responder(Protocol::Subscribe, DfSubscriptions::default());
        ctx.schedule(SWEEP_INTERVAL, 0);
    }

    fn handle_message(&mut self, msg: AclMessage, ctx: &mut AgentContext<Self>) {
        // A notification came back: the subscriber stopped, or its node was lost. Its
        // subscription ends (as JADE's DF drops a dead agent's), so nothing more is sent.
        if let Some(to) = rade_acl::protocol::undeliverable_to(&msg) {
            if ctx.is_from(&msg, "ams") {
                let to = ctx.platform().full_name(to);
                if let Some(cid) = msg.conversation_id.as_deref() {
                    if self.directory.unsubscribe(cid, &to) {
                        tracing::info!("DF: {to} is unreachable, its subscription {cid} ends");
                    }
                }
                return;
            }
        }
        if matches!(
            msg.performative,
            Performative::NotUnderstood | Performative::Failure
        ) {
            return;
        }
        let mut r = msg.reply(Performative::NotUnderstood);
        r.content = Some(content::reason(
            None,
            "unsupported-act",
            Some("the DF speaks fipa-request and fipa-subscribe"),
        ));
        ctx.send(r);
    }

    fn node_lost(&mut self, node: &str, ctx: &mut AgentContext<Self>) {
        let platform = ctx.platform().clone();
        let changes = self
            .directory
            .drop_owners(|owner| platform.node_of(owner).as_deref() == Some(node));
        if !changes.is_empty() {
            tracing::info!("DF: {node} was lost, its registrations are dropped");
        }
        notify(ctx, changes);
    }

    fn handle_timer(&mut self, _tag: u64, ctx: &mut AgentContext<Self>) {
        let changes = self.directory.expire(Timestamp::now());
        notify(ctx, changes);
        ctx.schedule(SWEEP_INTERVAL, 0);
    }
}

fn notify(ctx: &mut AgentContext<DfAgent>, changes: Vec<(Subscription, Change)>) {
    for (sub, change) in changes {
        let d = match change {
            Change::Registered(d) => d,
            Change::Removed(d) => DfAgentDescription {
                name: d.name,
                ..Default::default()
            },
        };
        let c = client::notification_content(&df_aid(ctx.platform()), &sub.template, &[d]);
        if let Err(e) = ctx.respond(&sub.conversation_id, &sub.subscriber, Reply::Inform(c)) {
            tracing::warn!("DF notification to {} failed: {e}", sub.subscriber);
        }
    }
}

/// Finds the first `(head ...)` list anywhere inside `e`.
fn find<'a>(e: &'a Expr, head: &str) -> Option<&'a Expr> {
    let items = e.as_list()?;
    if items.first().is_some_and(|h| h.is_word(head)) {
        return Some(e);
    }
    items.iter().find_map(|i| find(i, head))
}

fn not_understood(e: &ContentError) -> Reply {
    Reply::NotUnderstood(content::reason(
        None,
        "unrecognised-value",
        Some(&e.to_string()),
    ))
}

struct DfRequests;

impl ResponderHandler<DfAgent> for DfRequests {
    fn prepare_response(
        &mut self,
        df: &mut DfAgent,
        request: &AclMessage,
        ctx: &mut AgentContext<DfAgent>,
    ) -> Reply {
        let (action, act) = match content::read_request(request.content.as_deref().unwrap_or("")) {
            Ok(x) => x,
            Err(why) => return Reply::NotUnderstood(why),
        };
        let action = &action;
        let Some(frame) = act.frame() else {
            return Reply::NotUnderstood(content::reason(Some(action), "unsupported-act", None));
        };
        let description = match frame
            .positional
            .first()
            .map(|e| DfAgentDescription::from_expr(e))
        {
            Some(Ok(d)) => d,
            Some(Err(e)) => return not_understood(&e),
            None => {
                return Reply::Refuse(content::reason(
                    Some(action),
                    "missing-argument",
                    Some("df-agent-description"),
                ))
            }
        };
        let now = Timestamp::now();
        let requester = request.sender_name().to_string();
        let outcome = match frame.head.to_ascii_lowercase().as_str() {
            "register" => df.directory.register(&requester, description, now),
            "modify" => df.directory.modify(&requester, description, now),
            "deregister" => match &description.name {
                Some(n) => df.directory.deregister(&requester, &n.name),
                None => Err(DfError::MissingName),
            },
            "search" => {
                let max = content::max_results(&frame);
                let found = df.directory.search(&description, max, now);
                let mut seq = vec![Expr::word("sequence")];
                seq.extend(found.iter().map(DfAgentDescription::to_expr));
                return Reply::Inform(content::result(action, Expr::List(seq)));
            }
            other => {
                return Reply::Refuse(content::reason(
                    Some(action),
                    "unsupported-function",
                    Some(other),
                ))
            }
        };
        match outcome {
            Ok(changes) => {
                notify(ctx, changes);
                Reply::Inform(content::done(action))
            }
            Err(e @ DfError::Unauthorised { .. }) => Reply::Refuse(content::reason(
                Some(action),
                "unauthorised",
                Some(&e.to_string()),
            )),
            Err(e @ DfError::MissingName) => Reply::Refuse(content::reason(
                Some(action),
                "missing-argument",
                Some(&e.to_string()),
            )),
            Err(e @ DfError::AlreadyRegistered(_)) => Reply::Failure(content::reason(
                Some(action),
                "already-registered",
                Some(&e.to_string()),
            )),
            Err(e @ DfError::NotRegistered(_)) => Reply::Failure(content::reason(
                Some(action),
                "not-registered",
                Some(&e.to_string()),
            )),
        }
    }
}

#[derive(Default)]
struct DfSubscriptions {
    /// The entries that match a subscription just agreed to, sent as its first inform.
    initial: Option<Vec<DfAgentDescription>>,
}

impl ResponderHandler<DfAgent> for DfSubscriptions {
    fn prepare_response(
        &mut self,
        df: &mut DfAgent,
        opening: &AclMessage,
        _ctx: &mut AgentContext<DfAgent>,
    ) -> Reply {
        let terms = match content::terms(opening.content.as_deref().unwrap_or("")) {
            Ok(t) => t,
            Err(e) => return not_understood(&e),
        };
        let template = match terms.iter().find_map(|t| find(t, "df-agent-description")) {
            Some(e) => match DfAgentDescription::from_expr(e) {
                Ok(d) => d,
                Err(e) => return not_understood(&e),
            },
            None => {
                return Reply::Refuse(content::reason(
                    None,
                    "missing-argument",
                    Some("df-agent-description template"),
                ))
            }
        };
        let s = Subscription {
            conversation_id: opening.conversation_id.clone().unwrap_or_default(),
            subscriber: opening.sender_name().to_string(),
            template,
        };
        self.initial = Some(df.directory.subscribe(s, Timestamp::now()));
        Reply::Agree
    }

    fn prepare_result(
        &mut self,
        _df: &mut DfAgent,
        opening: &AclMessage,
        ctx: &mut AgentContext<DfAgent>,
    ) -> Reply {
        match self.initial.take() {
            Some(found) if !found.is_empty() => {
                let template = terms_template(opening).unwrap_or_default();
                Reply::Inform(client::notification_content(
                    &df_aid(ctx.platform()),
                    &template,
                    &found,
                ))
            }
            _ => Reply::Later,
        }
    }

    fn handle_cancel(
        &mut self,
        df: &mut DfAgent,
        opening: &AclMessage,
        cancel: &AclMessage,
        _ctx: &mut AgentContext<DfAgent>,
    ) -> Reply {
        let cid = opening.conversation_id.clone().unwrap_or_default();
        if df.directory.unsubscribe(&cid, cancel.sender_name()) {
            Reply::Inform(String::new())
        } else {
            Reply::Failure(content::reason(
                None,
                "not-registered",
                Some("no such subscription"),
            ))
        }
    }
}

fn terms_template(opening: &AclMessage) -> Option<DfAgentDescription> {
    let terms = content::terms(opening.content.as_deref()?).ok()?;
    let e = terms.iter().find_map(|t| find(t, "df-agent-description"))?;
    DfAgentDescription::from_expr(e).ok()
}
