//! The actor that runs an [`Agent`]: it dispatches each message to the protocol session
//! that owns it (or opens one, or hands it to [`Agent::handle_message`]), drives the
//! protocol machines and their deadlines as actor timers, contains panics (restart or
//! deregister), and runs the takedown. One `impl` holds the dispatch because its steps share
//! the actor's borrow of the agent and its core; the agent-facing API is in the parent
//! module.

use super::*;

/// The actor that runs an [`Agent`].
pub(crate) struct AgentActor<A: Agent> {
    agent: A,
    core: Core<A>,
    factory: Option<Box<dyn Fn() -> A>>,
    policy: RestartPolicy,
}

impl<A: Agent> AgentActor<A> {
    pub(crate) fn new(
        aid: AgentId,
        platform: Platform,
        agent: A,
        factory: Option<Box<dyn Fn() -> A>>,
        policy: RestartPolicy,
        ending: std::sync::Arc<crate::handle::Ending>,
    ) -> Self {
        AgentActor {
            agent,
            core: Core {
                aid,
                view: platform.for_agents(),
                platform,
                initiators: HashMap::new(),
                responders: HashMap::new(),
                handlers: HashMap::new(),
                suspended: false,
                waiting: false,
                buffered: VecDeque::new(),
                ended: VecDeque::new(),
                next_timer: 0,
                timers: HashMap::new(),
                stop_requested: false,
                restarts: 0,
                rearm: Vec::new(),
                ending,
            },
            factory,
            policy,
        }
    }

    /// Runs user code with panics caught; afterwards re-arms protocol deadlines and honours
    /// a stop request.
    fn guarded(&mut self, ctx: &mut Context<Self>, f: impl FnOnce(&mut Self, &mut Context<Self>)) {
        let r = catch_unwind(AssertUnwindSafe(|| f(self, ctx)));
        if let Err(payload) = r {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "a non-string panic".into());
            self.crashed(&what, ctx);
            return;
        }
        self.rearm_all(ctx);
        if self.core.stop_requested {
            self.core.stop_requested = false;
            self.finish(ctx, Transition::Quit);
        }
    }

    fn cx<'a>(core: &'a mut Core<A>, actx: &'a mut Context<Self>) -> AgentContext<'a, A> {
        AgentContext { core, actx }
    }

    fn finish(&mut self, ctx: &mut Context<Self>, t: Transition) {
        let AgentActor { agent, core, .. } = self;
        let r = catch_unwind(AssertUnwindSafe(|| {
            agent.takedown(&mut Self::cx(core, ctx))
        }));
        if r.is_err() {
            core.platform
                .stats()
                .panics
                .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            tracing::error!(agent = %core.aid, "takedown panicked");
        }
        if t == Transition::Quit {
            let _ = core.platform.transition(&core.aid.name, Transition::Quit);
        }
        ctx.stop();
    }

    fn crashed(&mut self, what: &str, ctx: &mut Context<Self>) {
        let stats = self.core.platform.stats();
        stats
            .panics
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        tracing::error!(agent = %self.core.aid, "handler panicked: {what}");
        // Answer every open responder session: the work it promised will not happen.
        let keys: Vec<Key> = self.core.responders.keys().cloned().collect();
        for key in keys {
            if let Some(mut slot) = self.core.responders.remove(&key) {
                if let Ok(mut m) = slot.machine.reply(
                    Performative::Failure,
                    Some(rade_acl::content::reason(
                        None,
                        "internal-error",
                        Some("the agent crashed"),
                    )),
                    Timestamp::now(),
                ) {
                    m.sender = Some(self.core.aid.clone());
                    self.core.platform.route_from(&self.core.aid, m);
                }
                if let Some(t) = slot.timer {
                    ctx.cancel_future(t);
                }
            }
        }
        for (_, slot) in self.core.initiators.drain() {
            if let Some(t) = slot.timer {
                ctx.cancel_future(t);
            }
        }
        for (_, h) in self.core.timers.drain() {
            ctx.cancel_future(h);
        }
        self.core.handlers.clear();
        self.core.rearm.clear();
        self.core.stop_requested = false;
        match (self.policy, &self.factory) {
            (RestartPolicy::Restart { max_restarts }, Some(factory))
                if self.core.restarts < max_restarts =>
            {
                self.core.restarts += 1;
                stats
                    .restarts
                    .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                self.agent = factory();
                let AgentActor { agent, core, .. } = self;
                let r = catch_unwind(AssertUnwindSafe(|| agent.setup(&mut Self::cx(core, ctx))));
                if r.is_err() {
                    tracing::error!(agent = %self.core.aid, "setup panicked after a restart");
                    let _ = self
                        .core
                        .platform
                        .transition(&self.core.aid.name, Transition::Destroy);
                    ctx.stop();
                }
            }
            _ => {
                let _ = self
                    .core
                    .platform
                    .transition(&self.core.aid.name, Transition::Destroy);
                ctx.stop();
            }
        }
    }

    /// Every open initiator session with an agent of the lost `node` gets the AMS's
    /// `failure` for that agent (as if it were undeliverable): the conversation ends
    /// within the lease, and the handler hears it as it hears any unreachable responder.
    fn node_lost(&mut self, node: &str, why: &str, ctx: &mut Context<Self>) {
        let platform = self.core.platform.clone();
        let mut notices = Vec::new();
        for (cid, slot) in &self.core.initiators {
            for r in slot.machine.open_responders() {
                if platform.node_of(&r.name).as_deref() == Some(node) {
                    notices.push((
                        opened(cid),
                        platform.lost_notice(cid, &self.core.aid, r, why),
                    ));
                }
            }
        }
        // In the order the conversations were opened, whatever the map's order: what a
        // loss does next must not depend on a hash.
        notices.sort_by(|a, b| a.0.cmp(&b.0));
        for (_, m) in notices {
            self.guarded(ctx, |act, ctx| act.dispatch(m, ctx));
        }
        let node = node.to_string();
        self.guarded(ctx, |act, ctx| {
            let AgentActor { agent, core, .. } = act;
            agent.node_lost(&node, &mut Self::cx(core, ctx));
        });
    }

    pub(super) fn fire_timer(&mut self, id: u64, tag: u64, ctx: &mut Context<Self>) {
        if self.core.timers.remove(&id).is_none() {
            return;
        }
        self.guarded(ctx, |act, ctx| {
            let AgentActor { agent, core, .. } = act;
            agent.handle_timer(tag, &mut Self::cx(core, ctx));
        });
    }

    fn rearm_all(&mut self, ctx: &mut Context<Self>) {
        let work = std::mem::take(&mut self.core.rearm);
        for w in work {
            match w {
                Rearm::Initiator(cid) => self.rearm_initiator(&cid, ctx),
                Rearm::Responder(key) => self.rearm_responder(&key, ctx),
            }
        }
    }

    fn rearm_initiator(&mut self, cid: &str, ctx: &mut Context<Self>) {
        let Some(slot) = self.core.initiators.get_mut(cid) else {
            return;
        };
        // An award or cancel may have ended every session without a message to come.
        if slot.handler.is_some() {
            let events = slot.machine.settle();
            if !events.is_empty() {
                self.guarded(ctx, |act, ctx| act.initiator_events(cid, events, ctx));
            }
        }
        let Some(slot) = self.core.initiators.get_mut(cid) else {
            return;
        };
        if let Some(t) = slot.timer.take() {
            ctx.cancel_future(t);
        }
        if let Some(d) = slot.machine.next_deadline() {
            let wait = Timestamp::now().until(d) + Duration::from_millis(1);
            let cid = cid.to_string();
            slot.timer = Some(ctx.run_later(wait, move |act, ctx| {
                let Some(slot) = act.core.initiators.get_mut(&cid) else {
                    return;
                };
                slot.timer = None;
                let events = slot.machine.poll(Timestamp::now());
                act.guarded(ctx, |act, ctx| act.initiator_events(&cid, events, ctx));
                act.core.rearm.push(Rearm::Initiator(cid));
                act.rearm_all(ctx);
            }));
        }
    }

    fn rearm_responder(&mut self, key: &Key, ctx: &mut Context<Self>) {
        let Some(slot) = self.core.responders.get_mut(key) else {
            return;
        };
        if let Some(t) = slot.timer.take() {
            ctx.cancel_future(t);
        }
        if let Some(d) = slot.machine.next_deadline() {
            let wait = Timestamp::now().until(d) + Duration::from_millis(1);
            let key = key.clone();
            slot.timer = Some(ctx.run_later(wait, move |act, ctx| {
                let Some(slot) = act.core.responders.get_mut(&key) else {
                    return;
                };
                slot.timer = None;
                if let Some(ev) = slot.machine.poll(Timestamp::now()) {
                    act.guarded(ctx, |act, ctx| act.responder_event(&key, ev, ctx));
                } else {
                    act.core.rearm.push(Rearm::Responder(key));
                    act.rearm_all(ctx);
                }
            }));
        }
    }

    fn dispatch(&mut self, msg: AclMessage, ctx: &mut Context<Self>) {
        if self.core.waiting {
            self.core.waiting = false;
            let _ = self
                .core
                .platform
                .transition(&self.core.aid.name, Transition::WakeUp);
        }
        // The common case (no open sessions, no protocol) must not allocate: only clone the
        // conversation id on the branches that keep it.
        let claimed = match msg.conversation_id.as_deref() {
            None => false,
            Some(cid) => {
                self.core.initiators.contains_key(cid)
                    || (!self.core.responders.is_empty()
                        && self
                            .core
                            .responders
                            .contains_key(&(cid.to_string(), msg.sender_name().to_string())))
                    || msg.protocol.is_some()
            }
        };
        if !claimed {
            let AgentActor { agent, core, .. } = self;
            agent.handle_message(msg, &mut Self::cx(core, ctx));
            return;
        }
        if let Some(cid) = msg.conversation_id.clone() {
            if let Some(slot) = self.core.initiators.get_mut(&cid) {
                match slot.machine.handle(&msg, Timestamp::now()) {
                    Ok(events) => self.initiator_events(&cid, events, ctx),
                    Err(err) => {
                        if let Some(mut h) = slot.handler.take() {
                            let AgentActor { agent, core, .. } = self;
                            h.handle_out_of_sequence(agent, &msg, &err, &mut Self::cx(core, ctx));
                            if let Some(slot) = self.core.initiators.get_mut(&cid) {
                                slot.handler = Some(h);
                            }
                        }
                    }
                }
                self.core.rearm.push(Rearm::Initiator(cid));
                return;
            }
            let key = (cid.clone(), msg.sender_name().to_string());
            if let Some(slot) = self.core.responders.get_mut(&key) {
                match slot.machine.handle(&msg, Timestamp::now()) {
                    Ok(ev) => self.responder_event(&key, ev, ctx),
                    Err(err) => {
                        let AgentActor { agent, core, .. } = self;
                        agent.handle_protocol_error(msg, err, &mut Self::cx(core, ctx));
                    }
                }
                return;
            }
            let protocol = msg.protocol.as_deref().and_then(Protocol::from_name);
            if let Some(protocol) = protocol {
                if protocol.initiating().contains(&msg.performative)
                    && self.core.handlers.contains_key(&protocol)
                {
                    self.open_responder(protocol, msg, ctx);
                    return;
                }
                if self.core.ended.contains(&cid) {
                    let err = ProtocolError::ConversationEnded {
                        conversation: cid,
                        sender: msg.sender_name().to_string(),
                        got: msg.performative,
                    };
                    let AgentActor { agent, core, .. } = self;
                    agent.handle_protocol_error(msg, err, &mut Self::cx(core, ctx));
                    return;
                }
            }
        }
        let AgentActor { agent, core, .. } = self;
        agent.handle_message(msg, &mut Self::cx(core, ctx));
    }

    fn initiator_events(
        &mut self,
        cid: &str,
        events: Vec<InitiatorEvent>,
        ctx: &mut Context<Self>,
    ) {
        let Some(mut h) = self
            .core
            .initiators
            .get_mut(cid)
            .and_then(|s| s.handler.take())
        else {
            return;
        };
        let mut finished = false;
        for ev in events {
            let AgentActor { agent, core, .. } = self;
            let cx = &mut Self::cx(core, ctx);
            match ev {
                InitiatorEvent::Message(m) => match m.performative {
                    Performative::Agree => h.handle_agree(agent, &m, cx),
                    Performative::Refuse => h.handle_refuse(agent, &m, cx),
                    Performative::NotUnderstood => h.handle_not_understood(agent, &m, cx),
                    Performative::Failure => h.handle_failure(agent, &m, cx),
                    Performative::Inform => h.handle_inform(agent, &m, cx),
                    Performative::Propose => h.handle_propose(agent, &m, cx),
                    _ => h.handle_proposal_answer(agent, &m, cx),
                },
                InitiatorEvent::CancelAnswered {
                    responder,
                    cancelled,
                    ..
                } => h.handle_cancel_answered(agent, &responder, cancelled, cx),
                InitiatorEvent::Undeliverable { responder, reason } => {
                    h.handle_undeliverable(agent, &responder, &reason, cx)
                }
                InitiatorEvent::TimedOut {
                    responder,
                    expected,
                } => h.handle_timeout(agent, &responder, &expected, cx),
                InitiatorEvent::AllResponses => {
                    h.handle_all_responses(agent, cx);
                    let slot = cx.core.initiators.get_mut(cid);
                    if let Some(slot) = slot {
                        if slot.machine.protocol() == Protocol::ContractNet && !h.decides_later() {
                            let proposals: Vec<AclMessage> =
                                slot.machine.proposals().into_iter().cloned().collect();
                            let decisions = h.decide(agent, &proposals, cx);
                            if let Some(slot) = cx.core.initiators.get_mut(cid) {
                                let mut by_sender: HashMap<String, Decision> = proposals
                                    .iter()
                                    .map(|p| p.sender_name().to_string())
                                    .zip(decisions)
                                    .collect();
                                match slot.machine.award(Timestamp::now(), |p| {
                                    by_sender
                                        .remove(p.sender_name())
                                        .unwrap_or(Decision::Reject(None))
                                }) {
                                    Ok(out) => {
                                        for mut m in out {
                                            m.sender = Some(cx.core.aid.clone());
                                            cx.core.platform.route_from(&cx.core.aid, m);
                                        }
                                        // Accepting nobody may already end every session.
                                        if slot.machine.is_done() {
                                            finished = true;
                                        }
                                    }
                                    Err(e) => tracing::error!(agent = %cx.core.aid, "award: {e}"),
                                }
                            }
                        }
                    }
                }
                InitiatorEvent::Finished => finished = true,
            }
        }
        if finished {
            let AgentActor { agent, core, .. } = self;
            h.handle_finished(agent, &mut Self::cx(core, ctx));
            if let Some(slot) = self.core.initiators.remove(cid) {
                if let Some(t) = slot.timer {
                    ctx.cancel_future(t);
                }
            }
            self.core.remember_ended(cid.to_string());
        } else if let Some(slot) = self.core.initiators.get_mut(cid) {
            slot.handler = Some(h);
            self.core.rearm.push(Rearm::Initiator(cid.to_string()));
        }
    }

    fn open_responder(&mut self, protocol: Protocol, msg: AclMessage, ctx: &mut Context<Self>) {
        let machine = match Responder::new(&msg, Timestamp::now(), self.core.platform.timeouts()) {
            Ok(m) => m,
            Err(err) => {
                let mut r = msg.reply(Performative::NotUnderstood);
                r.content = Some(rade_acl::content::reason(
                    None,
                    "unexpected-act",
                    Some(&err.to_string()),
                ));
                r.sender = Some(self.core.aid.clone());
                self.core.platform.route_from(&self.core.aid, r);
                let AgentActor { agent, core, .. } = self;
                agent.handle_protocol_error(msg, err, &mut Self::cx(core, ctx));
                return;
            }
        };
        let key = (
            machine.conversation_id().to_string(),
            machine.initiator().name.clone(),
        );
        self.core.responders.insert(
            key.clone(),
            ResponderSlot {
                machine,
                timer: None,
            },
        );
        let Some(mut h) = self.core.handlers.remove(&protocol) else {
            return;
        };
        let reply = {
            let AgentActor { agent, core, .. } = self;
            h.prepare_response(agent, &msg, &mut Self::cx(core, ctx))
        };
        let agreed = reply == Reply::Agree;
        self.send_reply(&key, reply, ctx);
        if agreed && self.core.responders.contains_key(&key) {
            let reply = {
                let AgentActor { agent, core, .. } = self;
                h.prepare_result(agent, &msg, &mut Self::cx(core, ctx))
            };
            self.send_reply(&key, reply, ctx);
        }
        self.core.handlers.entry(protocol).or_insert(h);
    }

    fn send_reply(&mut self, key: &Key, reply: Reply, ctx: &mut Context<Self>) {
        let Some((p, c)) = reply.parts() else {
            return;
        };
        let Some(slot) = self.core.responders.get_mut(key) else {
            return;
        };
        match slot.machine.reply(p, c, Timestamp::now()) {
            Ok(mut m) => {
                m.sender = Some(self.core.aid.clone());
                let done = slot.machine.is_done();
                self.core.platform.route_from(&self.core.aid, m);
                if done {
                    self.core.end_responder(key, ctx);
                } else {
                    self.core.rearm.push(Rearm::Responder(key.clone()));
                }
            }
            Err(e) => {
                tracing::error!(agent = %self.core.aid, "the responder handler answered wrongly: {e}")
            }
        }
    }

    fn responder_event(&mut self, key: &Key, ev: ResponderEvent, ctx: &mut Context<Self>) {
        let Some(slot) = self.core.responders.get(key) else {
            return;
        };
        let protocol = slot.machine.protocol();
        let opening = slot.machine.initiating().clone();
        let Some(mut h) = self.core.handlers.remove(&protocol) else {
            self.core.end_responder(key, ctx);
            return;
        };
        let reply = {
            let AgentActor { agent, core, .. } = self;
            let cx = &mut Self::cx(core, ctx);
            match &ev {
                ResponderEvent::ProposalAccepted(m) => {
                    Some(h.handle_accept_proposal(agent, &opening, m, cx))
                }
                ResponderEvent::ProposalRejected(m) => {
                    h.handle_reject_proposal(agent, &opening, m, cx);
                    None
                }
                ResponderEvent::CancelRequested(m) => Some(h.handle_cancel(agent, &opening, m, cx)),
                ResponderEvent::NotUnderstood(m) => {
                    h.handle_not_understood(agent, &opening, m, cx);
                    None
                }
                ResponderEvent::TimedOut { .. } => {
                    h.handle_timeout(agent, &opening, cx);
                    None
                }
            }
        };
        self.core.handlers.entry(protocol).or_insert(h);
        match reply {
            Some(r) => self.send_reply(key, r, ctx),
            None => self.core.end_responder(key, ctx),
        }
    }
}

impl<A: Agent> Actor for AgentActor<A> {
    type Context = Context<Self>;

    fn started(&mut self, ctx: &mut Context<Self>) {
        // The platform's capacity (0 is actix's unbounded mailbox), set again for an actor
        // restarted after a panic: the transport's `try_send` reports a full one, and the
        // sender is told (see `PlatformConfig::mailbox`).
        ctx.set_mailbox_capacity(self.core.platform.mailbox_capacity());
        let _ = self
            .core
            .platform
            .transition(&self.core.aid.name, Transition::Invoke);
        self.guarded(ctx, |act, ctx| {
            let AgentActor { agent, core, .. } = act;
            agent.setup(&mut Self::cx(core, ctx));
        });
    }

    fn stopped(&mut self, _ctx: &mut Context<Self>) {
        let _ = self
            .core
            .platform
            .transition(&self.core.aid.name, Transition::Quit);
        // After the takedown: whoever awaits the agent's end may go on.
        self.core.ending.end();
    }
}

/// What [`Call`] carries: a closure over the agent and its context.
pub(crate) type CallFn<A> = Box<dyn FnOnce(&mut A, &mut AgentContext<'_, A>) + Send>;

/// A closure run on the agent from outside it ([`crate::AgentHandle::call`]).
pub(crate) struct Call<A: Agent>(pub(crate) CallFn<A>);

impl<A: Agent> Message for Call<A> {
    type Result = ();
}

impl<A: Agent> Handler<Call<A>> for AgentActor<A> {
    type Result = ();

    fn handle(&mut self, Call(f): Call<A>, ctx: &mut Context<Self>) {
        self.guarded(ctx, |act, ctx| {
            let AgentActor { agent, core, .. } = act;
            f(agent, &mut Self::cx(core, ctx));
        });
    }
}

impl<A: Agent> Handler<Deliver> for AgentActor<A> {
    type Result = ();

    fn handle(&mut self, Deliver(msg): Deliver, ctx: &mut Context<Self>) {
        if self.core.suspended {
            self.core.buffered.push_back(msg);
        } else {
            self.guarded(ctx, |act, ctx| act.dispatch(msg, ctx));
        }
        // After the handler's own sends were delivered (routing is one synchronous hop).
        self.core
            .platform
            .stats()
            .handled
            .fetch_add(1, std::sync::atomic::Ordering::SeqCst);
    }
}

impl<A: Agent> Handler<Control> for AgentActor<A> {
    type Result = ();

    fn handle(&mut self, c: Control, ctx: &mut Context<Self>) {
        match c {
            Control::Suspend => self.core.suspended = true,
            Control::Resume => {
                self.core.suspended = false;
                while let Some(m) = self.core.buffered.pop_front() {
                    self.guarded(ctx, |act, ctx| act.dispatch(m, ctx));
                    if self.core.suspended {
                        break;
                    }
                }
            }
            Control::Kill => self.finish(ctx, Transition::Destroy),
            Control::NodeLost(node, why) => self.node_lost(&node, &why, ctx),
            Control::Wake(tag) => self.guarded(ctx, |act, ctx| {
                let AgentActor { agent, core, .. } = act;
                agent.handle_timer(tag, &mut Self::cx(core, ctx));
            }),
        }
    }
}

/// The order a conversation id of [`crate::Platform::new_conversation_id`] was made in (its
/// counter), then the id itself.
fn opened(cid: &str) -> (u64, String) {
    let n = cid
        .strip_prefix('C')
        .and_then(|r| r.split('-').next())
        .and_then(|d| d.parse().ok())
        .unwrap_or(u64::MAX);
    (n, cid.to_string())
}
