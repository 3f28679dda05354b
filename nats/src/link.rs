//! The link: connection, the carrier the platform hands messages to, and the tasks that
//! publish, acknowledge, retry, receive and beat.

use std::collections::{HashSet, VecDeque};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use async_nats::{Client, HeaderMap, StatusCode};
use bytes::Bytes;
use dashmap::DashMap;
use futures_util::StreamExt;
use rade_acl::{AclMessage, AgentId};
use rade_runtime::{Platform, Transport};
use tokio::sync::mpsc::{unbounded_channel, UnboundedReceiver, UnboundedSender};

use crate::subjects::{owner, Subjects};
use crate::MAIN;

/// How to join.
#[derive(Debug, Clone)]
pub struct NatsOptions {
    /// The server, `nats://host:port`.
    pub url: String,
    /// This process's key: a platform's id, or [`MAIN`].
    pub process: String,
    /// User and password (the process's own; see [`crate::server::User`]).
    pub credentials: Option<(String, String)>,
    /// How long to wait for an acknowledgement before publishing again.
    pub ack_timeout: Duration,
    /// How long to keep trying before the sender gets a `failure`.
    pub give_up: Duration,
    /// How long [`NatsLink::join`] waits for the connection.
    pub connect_timeout: Duration,
    /// At most this many messages unacknowledged at once; the next wait, in routing
    /// order, until one is acknowledged. A receiver's backlog stays far below its
    /// subscription's capacity, so a burst (a DisCSP check's thousands of messages) is
    /// slowed down rather than dropped as a slow consumer and retried in a storm.
    pub window: usize,
}

impl NatsOptions {
    /// Process `process` on the server at `url`, with the default waits (ack 250 ms, give
    /// up after 30 s, connect within 10 s).
    pub fn new(url: &str, process: &str) -> Self {
        NatsOptions {
            url: url.to_string(),
            process: process.to_string(),
            credentials: None,
            ack_timeout: Duration::from_millis(250),
            give_up: Duration::from_secs(30),
            connect_timeout: Duration::from_secs(10),
            window: 1024,
        }
    }
    /// With these credentials.
    pub fn with_credentials(mut self, user: &str, password: &str) -> Self {
        self.credentials = Some((user.to_string(), password.to_string()));
        self
    }
}

/// Why a link could not be made.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum NatsError {
    /// The connection failed.
    #[error("cannot connect to {url} as {process}: {why}")]
    Connect {
        /// The server.
        url: String,
        /// This process.
        process: String,
        /// What the client said.
        why: String,
    },
    /// A subscription failed.
    #[error("cannot subscribe to {0}: {1}")]
    Subscribe(String, String),
    /// The I/O thread could not start.
    #[error("cannot start the NATS thread: {0}")]
    Thread(String),
    /// The platform has a transport already.
    #[error("the platform already has a transport")]
    Attached,
    /// The process key is not usable.
    #[error("process key {0:?} is empty or reserved")]
    BadKey(String),
}

/// What the link did, counted.
#[derive(Debug, Default)]
pub struct Counters {
    /// Messages published for the first time.
    pub sent: AtomicU64,
    /// Messages acknowledged by their receiver's process.
    pub acked: AtomicU64,
    /// Publications repeated for want of an acknowledgement.
    pub retried: AtomicU64,
    /// "No responders" answers (the receiver's process did not subscribe yet, or is gone).
    pub no_responders: AtomicU64,
    /// Messages whose sender got a `failure` instead (refused, lost, given up).
    pub returned: AtomicU64,
    /// Messages received and delivered.
    pub received: AtomicU64,
    /// Repeats received and dropped (a retry of a message already delivered).
    pub duplicates: AtomicU64,
    /// Messages refused because their `:sender` is not an agent of the publishing process.
    pub refused_senders: AtomicU64,
    /// Slow-consumer events reported by the client.
    pub slow_consumers: AtomicU64,
    /// Acknowledgements from a process the message did not go to (ignored).
    pub forged_acks: AtomicU64,
    /// Heartbeats heard.
    pub beats_heard: AtomicU64,
}

struct Out {
    id: u64,
    to: AgentId,
    process: String,
    subject: String,
    payload: Bytes,
    msg: AclMessage,
}

struct Pending {
    out: Arc<Out>,
    first: Instant,
    last: Instant,
    /// How often it was published again: each retry waits twice as long, up to 8 acks.
    tries: u32,
}

struct Shared {
    platform: Platform,
    process: String,
    subjects: Subjects,
    instance: String,
    inbox: String,
    peers: DashMap<String, ()>,
    pending: DashMap<u64, Pending>,
    next_id: AtomicU64,
    seen: Mutex<(HashSet<String>, VecDeque<String>)>,
    counters: Counters,
    fenced: AtomicBool,
    tx: UnboundedSender<Arc<Out>>,
    options: NatsOptions,
    /// One permit per message that may be unacknowledged ([`NatsOptions::window`]).
    window: Arc<tokio::sync::Semaphore>,
}

/// How many message ids a process remembers to drop repeats.
const SEEN: usize = 1 << 16;

impl Shared {
    fn owner_of(&self, local: &str) -> String {
        let peers: Vec<String> = self.peers.iter().map(|e| e.key().clone()).collect();
        owner(
            local,
            peers
                .iter()
                .map(String::as_str)
                .chain(std::iter::once(self.process.as_str())),
        )
    }

    /// A pending message is settled (acknowledged, refused or given back): the next may go.
    fn settled(&self) {
        self.window.add_permits(1);
    }

    fn give_back(&self, out: &Out, why: &str) {
        self.counters.returned.fetch_add(1, Ordering::Relaxed);
        self.platform.returned(&out.msg, &out.to.name, why);
    }

    /// Remembers `id`; false if it was seen already.
    fn first_time(&self, id: &str) -> bool {
        let Ok(mut s) = self.seen.lock() else {
            return true;
        };
        if s.0.contains(id) {
            return false;
        }
        s.0.insert(id.to_string());
        s.1.push_back(id.to_string());
        if s.1.len() > SEEN {
            if let Some(old) = s.1.pop_front() {
                s.0.remove(&old);
            }
        }
        true
    }
}

struct Carrier(Arc<Shared>);

impl Transport for Carrier {
    fn carry(&self, receiver: &AgentId, msg: AclMessage) -> Result<(), String> {
        let s = &self.0;
        if s.fenced.load(Ordering::Relaxed) {
            return Err("this process was found lost and is fenced".into());
        }
        let local = receiver.local_name();
        let process = s.owner_of(local);
        if process == s.process {
            return Err("agent not found".into());
        }
        if process == MAIN && !s.peers.contains_key(MAIN) {
            return Err(format!(
                "agent not found: no process hosts {}",
                receiver.name
            ));
        }
        let id = s.next_id.fetch_add(1, Ordering::Relaxed);
        let out = Out {
            id,
            subject: s.subjects.message(&process, local, &s.process),
            to: receiver.clone(),
            process,
            payload: Bytes::from(msg.to_fipa_string()),
            msg,
        };
        s.tx.send(Arc::new(out))
            .map_err(|_| "the NATS link is closed".to_string())
    }

    fn node_of(&self, name: &str) -> Option<Arc<str>> {
        let local = name.split_once('@').map_or(name, |(l, _)| l);
        let p = self.0.owner_of(local);
        (p != self.0.process && self.0.peers.contains_key(&p)).then(|| p.into())
    }
}

/// A platform's link to the others over NATS. Dropping it closes the connection.
pub struct NatsLink {
    shared: Arc<Shared>,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl std::fmt::Debug for NatsLink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NatsLink")
            .field("process", &self.shared.process)
            .finish()
    }
}

impl NatsLink {
    /// Connects `platform`'s process as `options.process`, subscribes, and attaches the
    /// transport. Returns once the subscriptions are in place (or the connection failed).
    pub fn join(platform: &Platform, options: NatsOptions) -> Result<NatsLink, NatsError> {
        let key = options.process.clone();
        if key.is_empty() || key == "beat" || key == "fence" {
            return Err(NatsError::BadKey(key));
        }
        if platform.has_transport() {
            return Err(NatsError::Attached);
        }
        let (tx, rx) = unbounded_channel();
        let shared = Arc::new(Shared {
            platform: platform.clone(),
            subjects: Subjects::new(platform.name()),
            instance: platform.instance().simple().to_string(),
            inbox: crate::subjects::inbox(&key, &uuid::Uuid::new_v4().simple().to_string()),
            peers: DashMap::new(),
            pending: DashMap::new(),
            next_id: AtomicU64::new(0),
            seen: Mutex::new((HashSet::new(), VecDeque::new())),
            counters: Counters::default(),
            fenced: AtomicBool::new(false),
            process: key,
            tx,
            window: Arc::new(tokio::sync::Semaphore::new(options.window.max(1))),
            options,
        });
        let (ready_tx, ready_rx) = std::sync::mpsc::channel::<Result<(), NatsError>>();
        let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
        let s = shared.clone();
        let thread = std::thread::Builder::new()
            .name(format!("rade-nats-{}", shared.process))
            .spawn(move || {
                let rt = match tokio::runtime::Builder::new_multi_thread()
                    .worker_threads(1)
                    .enable_all()
                    .build()
                {
                    Ok(rt) => rt,
                    Err(e) => {
                        let _ = ready_tx.send(Err(NatsError::Thread(e.to_string())));
                        return;
                    }
                };
                rt.block_on(async move {
                    match start(s, rx).await {
                        Ok(()) => {
                            let _ = ready_tx.send(Ok(()));
                            let _ = stop_rx.await;
                        }
                        Err(e) => {
                            let _ = ready_tx.send(Err(e));
                        }
                    }
                });
                rt.shutdown_timeout(Duration::from_millis(200));
            })
            .map_err(|e| NatsError::Thread(e.to_string()))?;
        let wait = shared.options.connect_timeout + Duration::from_secs(2);
        let ready = ready_rx.recv_timeout(wait).unwrap_or_else(|_| {
            Err(NatsError::Connect {
                url: shared.options.url.clone(),
                process: shared.process.clone(),
                why: format!("no connection within {wait:?}"),
            })
        });
        let mut link = NatsLink {
            shared: shared.clone(),
            stop: Some(stop_tx),
            thread: Some(thread),
        };
        if let Err(e) = ready {
            link.close();
            return Err(e);
        }
        platform
            .attach(Arc::new(Carrier(shared)))
            .map_err(|_| NatsError::Attached)?;
        Ok(link)
    }

    /// The counters.
    pub fn counters(&self) -> &Counters {
        &self.shared.counters
    }

    /// The processes heard so far (their heartbeats), sorted.
    pub fn peers(&self) -> Vec<String> {
        let mut v: Vec<String> = self.shared.peers.iter().map(|e| e.key().clone()).collect();
        v.sort();
        v
    }

    /// Waits until every process of `keys` has been heard, for at most `deadline`; the ones
    /// still unheard otherwise.
    pub fn wait_for_peers(&self, keys: &[&str], deadline: Duration) -> Result<(), Vec<String>> {
        let until = Instant::now() + deadline;
        loop {
            let missing: Vec<String> = keys
                .iter()
                .filter(|k| !self.shared.peers.contains_key(**k))
                .map(|k| k.to_string())
                .collect();
            if missing.is_empty() {
                return Ok(());
            }
            if Instant::now() >= until {
                return Err(missing);
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// Whether the others found this process lost and told it so (its agents were stopped).
    pub fn fenced(&self) -> bool {
        self.shared.fenced.load(Ordering::Relaxed)
    }

    /// Messages sent and not acknowledged yet.
    pub fn unacknowledged(&self) -> usize {
        self.shared.pending.len()
    }

    /// Closes the connection and ends the I/O thread.
    pub fn close(&mut self) {
        if let Some(s) = self.stop.take() {
            let _ = s.send(());
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for NatsLink {
    fn drop(&mut self) {
        self.close();
    }
}

async fn start(s: Arc<Shared>, rx: UnboundedReceiver<Arc<Out>>) -> Result<(), NatsError> {
    let o = &s.options;
    let mut opts = match &o.credentials {
        Some((u, p)) => async_nats::ConnectOptions::with_user_and_password(u.clone(), p.clone()),
        None => async_nats::ConnectOptions::new(),
    };
    let events = s.clone();
    opts = opts
        .name(format!("rade {}", s.process))
        .connection_timeout(o.connect_timeout)
        .subscription_capacity(1 << 16)
        .max_reconnects(None)
        .reconnect_delay_callback(|n| Duration::from_millis((50 * n as u64).min(500)))
        .event_callback(move |ev| {
            let s = events.clone();
            async move {
                match ev {
                    async_nats::Event::Disconnected => {
                        tracing::warn!(process = %s.process, "NATS connection lost");
                        s.platform.liveness().set_blind(true);
                    }
                    async_nats::Event::Connected => {
                        tracing::info!(process = %s.process, "NATS connected");
                        s.platform.liveness().set_blind(false);
                    }
                    async_nats::Event::SlowConsumer(_) => {
                        s.counters.slow_consumers.fetch_add(1, Ordering::Relaxed);
                    }
                    other => tracing::info!(process = %s.process, "NATS: {other}"),
                }
            }
        });
    let client = opts
        .connect(o.url.as_str())
        .await
        .map_err(|e| NatsError::Connect {
            url: o.url.clone(),
            process: s.process.clone(),
            why: e.to_string(),
        })?;
    let sub = |subject: String| {
        let c = client.clone();
        async move {
            c.subscribe(subject.clone())
                .await
                .map_err(|e| NatsError::Subscribe(subject, e.to_string()))
        }
    };
    let inbound = sub(s.subjects.inbox_of(&s.process)).await?;
    let acks = sub(crate::subjects::acks_of(&s.process)).await?;
    let beats = sub(s.subjects.beats()).await?;
    let fence = sub(s.subjects.fence(&s.process)).await?;
    client.flush().await.map_err(|e| NatsError::Connect {
        url: o.url.clone(),
        process: s.process.clone(),
        why: e.to_string(),
    })?;
    tokio::spawn(publish(s.clone(), client.clone(), rx));
    tokio::spawn(acknowledged(s.clone(), acks));
    tokio::spawn(retry(s.clone(), client.clone()));
    tokio::spawn(receive(s.clone(), client.clone(), inbound));
    tokio::spawn(beat(s.clone(), client.clone()));
    tokio::spawn(hear(s.clone(), client.clone(), beats));
    tokio::spawn(fenced(s.clone(), fence));
    Ok(())
}

async fn send_out(s: &Shared, client: &Client, out: &Out) {
    let mut h = HeaderMap::new();
    h.insert("Rade-Id", format!("{}-{}", s.instance, out.id).as_str());
    if let Err(e) = client
        .publish_with_reply_and_headers(
            out.subject.clone(),
            crate::subjects::ack(&s.inbox, out.id, &out.process),
            h,
            out.payload.clone(),
        )
        .await
    {
        tracing::debug!("publish to {} failed (will retry): {e}", out.subject);
    }
}

/// In the order the platform routed them: one task, so two messages between the same two
/// agents keep their order.
async fn publish(s: Arc<Shared>, client: Client, mut rx: UnboundedReceiver<Arc<Out>>) {
    while let Some(out) = rx.recv().await {
        match s.window.clone().acquire_owned().await {
            // Given back by `settled`.
            Ok(permit) => permit.forget(),
            Err(_) => return,
        }
        let now = Instant::now();
        s.pending.insert(
            out.id,
            Pending {
                out: out.clone(),
                first: now,
                last: now,
                tries: 0,
            },
        );
        s.counters.sent.fetch_add(1, Ordering::Relaxed);
        send_out(&s, &client, &out).await;
    }
}

async fn acknowledged(s: Arc<Shared>, mut acks: async_nats::Subscriber) {
    while let Some(m) = acks.next().await {
        let Some((id, from)) = crate::subjects::parse_ack(&m.subject) else {
            continue;
        };
        if !m.subject.starts_with(&s.inbox) {
            continue;
        }
        if m.status == Some(StatusCode::NO_RESPONDERS) {
            // Nobody subscribed (yet): the retry publishes it again.
            s.counters.no_responders.fetch_add(1, Ordering::Relaxed);
            continue;
        }
        // Only the process the message went to acknowledges it (the subject's last token
        // is the publisher's key: the server's permissions see to it).
        if s.pending.get(&id).is_some_and(|p| p.out.process != from) {
            s.counters.forged_acks.fetch_add(1, Ordering::Relaxed);
            tracing::warn!(from = %from, "an acknowledgement from a process the message did not go to; ignored");
            continue;
        }
        let Some((_, p)) = s.pending.remove(&id) else {
            continue;
        };
        s.settled();
        let text = String::from_utf8_lossy(&m.payload);
        if text == "ok" {
            s.counters.acked.fetch_add(1, Ordering::Relaxed);
        } else {
            s.give_back(&p.out, text.trim_start_matches("err: "));
        }
    }
}

async fn retry(s: Arc<Shared>, client: Client) {
    let o = s.options.clone();
    let mut tick = tokio::time::interval((o.ack_timeout / 2).max(Duration::from_millis(5)));
    loop {
        tick.tick().await;
        let now = Instant::now();
        let due: Vec<u64> = s
            .pending
            .iter()
            .filter(|p| {
                now.saturating_duration_since(p.last) >= o.ack_timeout * (1 << p.tries.min(3))
            })
            .map(|p| *p.key())
            .collect();
        for id in due {
            let Some(mut p) = s.pending.get_mut(&id) else {
                continue;
            };
            let lost = s.platform.liveness().is_lost(&p.out.process);
            let expired = now.saturating_duration_since(p.first) >= o.give_up;
            if lost || expired {
                drop(p);
                if let Some((_, p)) = s.pending.remove(&id) {
                    s.settled();
                    let why = if lost {
                        "agent unreachable: its node was found lost (no heartbeat within its lease)"
                            .to_string()
                    } else {
                        format!(
                            "no acknowledgement from process {} within {:.0} s",
                            p.out.process,
                            o.give_up.as_secs_f64()
                        )
                    };
                    s.give_back(&p.out, &why);
                }
                continue;
            }
            p.last = now;
            p.tries += 1;
            let out = p.out.clone();
            drop(p);
            s.counters.retried.fetch_add(1, Ordering::Relaxed);
            send_out(&s, &client, &out).await;
        }
    }
}

async fn receive(s: Arc<Shared>, client: Client, mut inbound: async_nats::Subscriber) {
    while let Some(m) = inbound.next().await {
        let answer = take(&s, &m);
        if let Some(reply) = m.reply {
            let _ = client.publish(reply, Bytes::from(answer)).await;
        }
    }
}

/// Checks and delivers one carried message; the acknowledgement to send.
fn take(s: &Shared, m: &async_nats::Message) -> String {
    let Some((local, from)) = s.subjects.parse_message(&m.subject) else {
        return "err: not a message subject".into();
    };
    let id = m
        .headers
        .as_ref()
        .and_then(|h| h.get("Rade-Id"))
        .map(|v| v.as_str().to_string());
    if let Some(id) = &id {
        if s.seen.lock().is_ok_and(|seen| seen.0.contains(id)) {
            s.counters.duplicates.fetch_add(1, Ordering::Relaxed);
            return "ok".into();
        }
    }
    let text = match std::str::from_utf8(&m.payload) {
        Ok(t) => t,
        Err(e) => return format!("err: the message is not UTF-8: {e}"),
    };
    let msg = match AclMessage::parse(text) {
        Ok(msg) => msg,
        Err(e) => return format!("err: unreadable message: {e}"),
    };
    // The subject's last token is the publisher's own key (the server's permissions see to
    // it): a message is as good as a heartbeat for learning that process.
    if from != s.process && !s.peers.contains_key(&from) {
        s.peers.insert(from.clone(), ());
        s.platform.liveness().beat(&from, Instant::now());
    }
    let sender = msg.sender.as_ref().map(|a| a.local_name().to_string());
    let claimed = sender.as_deref().map(|l| s.owner_of(l));
    if claimed.as_deref() != Some(from.as_str()) || sender.as_deref() == Some("ams") {
        s.counters.refused_senders.fetch_add(1, Ordering::Relaxed);
        tracing::warn!(
            from = %from,
            sender = ?sender,
            "refused a message whose sender is not an agent of the process that published it"
        );
        return format!(
            "refused: the sender {} is not an agent of process {from}",
            sender.as_deref().unwrap_or("(none)")
        );
    }
    if msg.receivers.len() != 1 || msg.receivers[0].local_name() != local {
        return "err: the receivers do not match the subject".into();
    }
    match s.platform.deliver_inbound(msg) {
        Ok(()) => {
            if let Some(id) = &id {
                s.first_time(id);
            }
            s.counters.received.fetch_add(1, Ordering::Relaxed);
            "ok".into()
        }
        Err(e) => format!("err: {e}"),
    }
}

async fn beat(s: Arc<Shared>, client: Client) {
    let period = s.platform.liveness().config().beat;
    let mut tick = tokio::time::interval(period);
    let subject = s.subjects.beat(&s.process);
    loop {
        tick.tick().await;
        if s.fenced.load(Ordering::Relaxed) {
            continue;
        }
        // A process whose every node was silenced (a lost platform) stops beating.
        let l = s.platform.liveness();
        if !l.beating().is_empty() || !l.hosts_any() {
            let _ = client.publish(subject.clone(), Bytes::new()).await;
        }
    }
}

async fn hear(s: Arc<Shared>, client: Client, mut beats: async_nats::Subscriber) {
    while let Some(m) = beats.next().await {
        let Some(key) = m
            .subject
            .rsplit('.')
            .next()
            .and_then(crate::subjects::untoken)
        else {
            continue;
        };
        if key == s.process {
            continue;
        }
        s.counters.beats_heard.fetch_add(1, Ordering::Relaxed);
        s.peers.insert(key.clone(), ());
        if !s.platform.liveness().beat(&key, Instant::now()) && s.process == MAIN {
            // Found lost before: it must not go on with work repaired around. (The main
            // process, which hears every beat, tells it; a platform may not fence another.)
            let _ = client.publish(s.subjects.fence(&key), Bytes::new()).await;
        }
    }
}

async fn fenced(s: Arc<Shared>, mut fence: async_nats::Subscriber) {
    if fence.next().await.is_some() {
        tracing::error!(process = %s.process, "found lost by the others: stopping this process's agents");
        s.fenced.store(true, Ordering::Relaxed);
        let l = s.platform.liveness();
        for n in l.beating() {
            l.silence(&n);
        }
        s.platform.shutdown();
    }
}
