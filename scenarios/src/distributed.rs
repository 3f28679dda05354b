//! `--distributed`: one `rade node` process per platform, joined over NATS, started and
//! stopped by the command that runs the mission (the main process, which keeps the DF and
//! the operator station).
//!
//! [`Cluster::start`] starts `nats-server` on a free loopback port (unless a URL is given),
//! with one user per process whose subject permissions name it, joins it as the main
//! process, starts every `rade node` (its credentials in its environment, its standard
//! input and output the control lines of `crate::node`), and waits until each has said
//! `ready` and beats. Nothing is left running: dropping the cluster (on success, on an
//! error, on a panic) stops every node and the server; the nodes also stop when their input
//! closes (the main process died) or when they stop hearing the main process; Ctrl-C reaches
//! them all, being one process group.

use std::io::{BufRead, Write};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{Receiver, TryRecvError};
use std::time::{Duration, Instant};

use rade_agents::team::MessageCounts;
use rade_nats::server::{NatsServer, User};
use rade_nats::{NatsLink, NatsOptions, MAIN};
use rade_runtime::Platform;
use serde::Serialize;

/// How to spread the team.
#[derive(Debug, Clone)]
pub struct Distributed {
    /// A NATS server to join instead of starting one (no credentials then: permissions
    /// are the server's business).
    pub nats: Option<String>,
    /// The nodes' lease.
    pub lease: Duration,
}

/// What the nodes read: a carrier instance or a scenario (each node keeps its own
/// platform's entry and the map).
#[derive(Debug, Clone)]
pub enum TeamSource {
    Carrier(rade_platforms::carrier::Instance),
    Scenario(rade_platforms::scenario::Scenario),
}

impl TeamSource {
    fn platforms(&self) -> Vec<String> {
        match self {
            TeamSource::Carrier(i) => i.platforms.iter().map(|q| q.id.clone()).collect(),
            TeamSource::Scenario(s) => s.platforms.iter().map(|q| q.id.clone()).collect(),
        }
    }
    fn file(&self) -> anyhow::Result<(&'static str, String)> {
        Ok(match self {
            TeamSource::Carrier(i) => ("--instance", serde_json::to_string(i)?),
            TeamSource::Scenario(s) => ("--scenario", serde_json::to_string(s)?),
        })
    }
}

/// A team spread over processes (`--distributed`): how, and what the nodes read.
#[derive(Debug, Clone)]
pub struct DistributedTeam {
    pub how: Distributed,
    /// What the nodes read (each keeps its own platform's entry).
    pub source: TeamSource,
    /// Faults, as the command line gave them.
    pub faults: Vec<String>,
    /// What every platform publishes in the DF (`rade node --publish`).
    pub publish: rade_agents::resource::Publish,
    /// Platforms an operator station owns and may lend (platform, station:
    /// `rade node --owned-by`).
    pub owners: Vec<(String, String)>,
}

/// Waits (at most 5 s) until the DF lists a registration of every platform's resource agent.
pub async fn wait_for_registrations(
    p: &rade_runtime::Platform,
    platforms: usize,
) -> anyhow::Result<()> {
    let df = rade_df::df_aid(p);
    let deadline = Instant::now() + Duration::from_secs(5);
    loop {
        let msg = rade_df::client::search(&df, &Default::default(), None);
        let answer = p
            .request(msg, Duration::from_secs(5))
            .await
            .map_err(|e| anyhow::anyhow!("the DF: {e}"))?;
        let n = rade_df::client::read_descriptions(answer.content.as_deref().unwrap_or(""))
            .map(|d| d.len())
            .unwrap_or(0);
        if n >= platforms {
            return Ok(());
        }
        if Instant::now() > deadline {
            anyhow::bail!("only {n} of {platforms} platforms registered with the DF within 5 s");
        }
        actix::clock::sleep(Duration::from_millis(2)).await;
    }
}

/// What the nodes' agents did, gathered from them: the messages they sent, and the
/// subtrees they offered (with when).
#[derive(Debug, Clone, Default)]
pub struct Tally {
    pub counts: MessageCounts,
    pub offers: Vec<(u64, crate::offers::Offer)>,
    /// What each node's agents sent, by platform.
    pub sent: Vec<(String, MessageCounts)>,
}

impl Tally {
    /// `mine` (the main process's offers) and the nodes', in the order they were made.
    pub fn merge_offers(
        &self,
        mine: Vec<(u64, crate::offers::Offer)>,
    ) -> Vec<crate::offers::Offer> {
        let mut all = mine;
        all.extend(self.offers.iter().cloned());
        all.sort_by_key(|(at, _)| *at);
        all.into_iter().map(|(_, o)| o).collect()
    }
}

/// Waits (at most 2 s) until the agent platform is quiescent (every delivered message
/// handled, [`rade_runtime::Platform::quiescent`]) twice in a row a millisecond apart with
/// nothing routed in between, so that the messages still travelling when the operator
/// answered (the last `inform`s of the Delegation Protocol down the tree, the hand-overs to
/// the execution agents) are counted in every run alike: the counts of a run do not depend
/// on how fast the machine was. (Before issue 24: ten polls without a routed message, which
/// a loaded machine could pass with messages still waiting.)
pub async fn settle(p: &rade_runtime::Platform) {
    use std::sync::atomic::Ordering;
    let deadline = std::time::Instant::now() + Duration::from_secs(2);
    let mut last = p.stats().routed.load(Ordering::SeqCst);
    let mut calm = 0;
    while calm < 2 && std::time::Instant::now() < deadline {
        actix::clock::sleep(Duration::from_millis(1)).await;
        let now = p.stats().routed.load(Ordering::SeqCst);
        if now == last && p.quiescent() {
            calm += 1;
        } else {
            calm = 0;
            last = now;
        }
    }
}

/// Starts every platform of `model` (each publishing its whole specification, its actions
/// run by `legacy(p)`, or as planned) and then the operator station `OP`, one platform after
/// the other once the one before has registered with the DF and the agent platform is
/// quiet: with the platforms' agents on several arbiters, the DF then lists the team in the
/// same order as on one, so that the allocation and its messages are the same.
pub async fn spawn_team_in_order<M: rade_tst::PlatformModel + 'static>(
    p: &Platform,
    model: std::sync::Arc<M>,
    knowledge: std::sync::Arc<dyn rade_tst::TeamKnowledge>,
    legacy: Option<&dyn Fn(usize) -> Box<dyn rade_agents::execution::LegacySystem>>,
    publish: rade_agents::resource::Publish,
) -> Result<rade_acl::AgentId, rade_runtime::AmsError> {
    for i in 0..model.platforms() {
        let legacy = match legacy {
            Some(f) => f(i),
            None => Box::new(rade_agents::execution::AsPlanned),
        };
        rade_agents::team::spawn_platform(
            p,
            model.clone(),
            knowledge.clone(),
            i,
            rade_agents::interface::approve_all(),
            publish,
            legacy,
        )?;
        if wait_for_registrations(p, i + 1).await.is_err() {
            tracing::warn!("platform {i} did not register in time");
        }
        settle(p).await;
    }
    rade_agents::team::spawn_operator(p, "OP", knowledge)
}

/// One process of the run, as the report names it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct ProcessInfo {
    pub platform: String,
    pub pid: u32,
    pub host: String,
    /// The messages this process's agents sent, by kind (when they were counted).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sent: Option<MessageCounts>,
}

/// How the nodes are started.
struct Launch {
    url: String,
    auth: bool,
    faults: Vec<String>,
    result: Duration,
    lease: Duration,
    /// `--instance` or `--scenario`.
    flag: &'static str,
    publish: rade_agents::resource::Publish,
    owners: Vec<(String, String)>,
}

struct Node {
    platform: String,
    child: Child,
    stdin: Option<ChildStdin>,
    lines: Receiver<String>,
}

/// The running nodes and server; stopped when dropped.
pub struct Cluster {
    nodes: Vec<Node>,
    /// The platforms whose nodes are still to start, in the instance's order.
    pending: Vec<User>,
    launch: Option<Launch>,
    link: Option<NatsLink>,
    server: Option<NatsServer>,
    _instance: tempfile_lite::TempFile,
    operator: String,
}

impl std::fmt::Debug for Cluster {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Cluster")
            .field(
                "nodes",
                &self.nodes.iter().map(|n| &n.platform).collect::<Vec<_>>(),
            )
            .finish()
    }
}

/// This machine's name.
pub fn host() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| h.trim().to_string())
        .unwrap_or_else(|_| "localhost".into())
}

impl Cluster {
    /// Joins `p` (the main process's platform, hosting `operator`) and starts one node per
    /// platform of `instance`, each told `faults`, its protocol result deadline `result`.
    pub fn start(
        p: &Platform,
        source: &TeamSource,
        faults: &[String],
        result: Duration,
        how: &Distributed,
        operator: &str,
    ) -> anyhow::Result<Cluster> {
        let platforms = source.platforms();
        if let Some(bad) = platforms
            .iter()
            .find(|q| q.as_str() == MAIN || q.as_str() == "beat" || q.as_str() == "fence")
        {
            anyhow::bail!("--distributed: platform id {bad:?} is reserved");
        }
        let (flag, text) = source.file()?;
        let file = tempfile_lite::TempFile::new("team.json", text.as_bytes())?;
        remember(None, file.0.parent());
        let main_user = User::new(MAIN);
        let users: Vec<User> = platforms.iter().map(|q| User::new(q)).collect();
        let (server, url, auth) = match &how.nats {
            Some(url) => (None, url.clone(), false),
            None => {
                let mut all = users.clone();
                all.push(main_user.clone());
                let s = NatsServer::start("rade", &all)?;
                remember(s.pid(), Some(s.dir()));
                let url = s.url();
                (Some(s), url, true)
            }
        };
        let mut cluster = Cluster {
            nodes: Vec::new(),
            pending: Vec::new(),
            launch: None,
            link: None,
            server,
            _instance: file,
            operator: operator.to_string(),
        };
        let mut options = NatsOptions::new(&url, MAIN);
        if auth {
            options = options.with_credentials(&main_user.process, &main_user.password);
        }
        cluster.link = Some(NatsLink::join(p, options)?);
        cluster.pending = users;
        cluster.launch = Some(Launch {
            url,
            auth,
            faults: faults.to_vec(),
            result,
            lease: how.lease,
            flag,
            publish: rade_agents::resource::Publish::Specification,
            owners: Vec::new(),
        });
        Ok(cluster)
    }

    /// [`Cluster::start`] for `team`, then [`Cluster::ready`]: the nodes run and have
    /// registered.
    pub async fn launch(
        p: &Platform,
        team: &DistributedTeam,
        result: Duration,
        operator: &str,
    ) -> anyhow::Result<Cluster> {
        let mut c = Cluster::start(p, &team.source, &team.faults, result, &team.how, operator)?;
        if let Some(l) = c.launch.as_mut() {
            l.publish = team.publish;
            l.owners = team.owners.clone();
        }
        c.ready(p).await?;
        Ok(c)
    }

    /// Starts the nodes one after the other, in the instance's order, each once the one
    /// before has said `ready`, is heard, has registered with the DF and everything is
    /// quiet: the DF then lists the team in the same order as in one process, so that the
    /// allocation and its messages are the same (at most 30 s a node). Async, so that the
    /// main process's agents (the DF the nodes register with) go on meanwhile.
    pub async fn ready(&mut self, p: &Platform) -> anyhow::Result<()> {
        let users = std::mem::take(&mut self.pending);
        for (i, u) in users.iter().enumerate() {
            self.spawn(u)?;
            let until = Instant::now() + Duration::from_secs(30);
            let n = self.nodes.last_mut().expect("just spawned");
            loop {
                match n.lines.try_recv() {
                    Ok(l) if l.starts_with("ready") => break,
                    Ok(_) => continue,
                    Err(TryRecvError::Empty) if Instant::now() < until => {
                        actix::clock::sleep(Duration::from_millis(2)).await;
                    }
                    Err(_) => {
                        let status = n.child.try_wait().ok().flatten();
                        anyhow::bail!(
                            "rade node {} did not get ready within 30 s{}",
                            n.platform,
                            status
                                .map(|s| format!(" (it exited: {s})"))
                                .unwrap_or_default()
                        );
                    }
                }
            }
            while let Some(link) = &self.link {
                if link.peers().contains(&u.process) {
                    break;
                }
                if Instant::now() >= until {
                    anyhow::bail!("rade node {} was not heard within 30 s", u.process);
                }
                actix::clock::sleep(Duration::from_millis(2)).await;
            }
            wait_for_registrations(p, i + 1).await?;
            let _ = self.counts(p, Duration::from_secs(5)).await;
        }
        Ok(())
    }

    fn spawn(&mut self, u: &User) -> anyhow::Result<()> {
        let Some(l) = &self.launch else {
            anyhow::bail!("the cluster was not started");
        };
        let exe = rade_binary()?;
        {
            let mut cmd = Command::new(&exe);
            cmd.arg("node")
                .args(["--platform", &u.process, "--nats", &l.url, l.flag])
                .arg(&self._instance.0)
                .args(["--result-ms", &l.result.as_millis().to_string()])
                .args(["--lease-ms", &l.lease.as_millis().to_string()])
                .args(["--publish", crate::profile::publish_name(l.publish)])
                .args(["--memory-limit", "0"]);
            for f in &l.faults {
                cmd.args(["--fault", f]);
            }
            if let Some((_, owner)) = l.owners.iter().find(|(q, _)| *q == u.process) {
                cmd.args(["--owned-by", owner]);
            }
            if l.auth {
                cmd.env(crate::node::USER_VAR, &u.process)
                    .env(crate::node::PASSWORD_VAR, &u.password);
            }
            let mut child = cmd
                .stdin(Stdio::piped())
                .stdout(Stdio::piped())
                .stderr(Stdio::inherit())
                .spawn()
                .map_err(|e| anyhow::anyhow!("cannot start rade node for {}: {e}", u.process))?;
            let stdout = child.stdout.take();
            let (tx, rx) = std::sync::mpsc::channel();
            let pid = child.id();
            remember(Some(pid), None);
            if let Some(out) = stdout {
                std::thread::spawn(move || {
                    for line in std::io::BufReader::new(out).lines() {
                        let Ok(line) = line else { return };
                        fault_signal(pid, &line);
                        if tx.send(line).is_err() {
                            return;
                        }
                    }
                });
            }
            self.nodes.push(Node {
                platform: u.process.clone(),
                stdin: child.stdin.take(),
                child,
                lines: rx,
            });
        }
        Ok(())
    }

    /// Every process of the run: the main one (named after its operator station) and one
    /// per platform.
    pub fn processes(&self) -> Vec<ProcessInfo> {
        self.processes_counted(None, None)
    }

    /// [`Cluster::processes`] with what each sent: `main` the main process's counts,
    /// `tally` the nodes' ([`Cluster::counts`]).
    pub fn processes_counted(
        &self,
        main: Option<MessageCounts>,
        tally: Option<&Tally>,
    ) -> Vec<ProcessInfo> {
        let h = host();
        let mut v = vec![ProcessInfo {
            platform: self.operator.clone(),
            pid: std::process::id(),
            host: h.clone(),
            sent: main,
        }];
        v.extend(self.nodes.iter().map(|n| ProcessInfo {
            platform: n.platform.clone(),
            pid: n.child.id(),
            host: h.clone(),
            sent: tally.and_then(|t| {
                t.sent
                    .iter()
                    .find(|(p, _)| *p == n.platform)
                    .map(|(_, c)| *c)
            }),
        }));
        v
    }

    /// The pid of `platform`'s node.
    pub fn pid_of(&self, platform: &str) -> Option<u32> {
        self.nodes
            .iter()
            .find(|n| n.platform == platform)
            .map(|n| n.child.id())
    }

    /// The messages the nodes' agents sent, once every process is quiescent with nothing
    /// unacknowledged and nothing routed between two polls (at most `deadline`; then what
    /// was counted last). `main` is the main process's platform.
    pub async fn counts(&mut self, main: &Platform, deadline: Duration) -> Tally {
        let until = Instant::now() + deadline;
        let mut last: Option<(u64, Tally)> = None;
        loop {
            let mut total = Tally::default();
            let mut routed = main
                .stats()
                .routed
                .load(std::sync::atomic::Ordering::SeqCst);
            let mut calm =
                main.quiescent() && self.link.as_ref().is_none_or(|l| l.unacknowledged() == 0);
            for n in &mut self.nodes {
                let Some(stdin) = n.stdin.as_mut() else {
                    continue;
                };
                if writeln!(stdin, "counts")
                    .and_then(|_| stdin.flush())
                    .is_err()
                {
                    continue;
                }
                let asked = Instant::now();
                let answer = loop {
                    match n.lines.try_recv() {
                        Ok(l) => {
                            if let Some(j) = l.strip_prefix("counts ") {
                                break serde_json::from_str::<serde_json::Value>(j).ok();
                            }
                        }
                        Err(TryRecvError::Empty) if asked.elapsed() < Duration::from_secs(2) => {
                            actix::clock::sleep(Duration::from_millis(1)).await;
                        }
                        Err(_) => break None,
                    }
                };
                let Some(v) = answer else { continue };
                if let Ok(c) = serde_json::from_value::<MessageCounts>(v["counts"].clone()) {
                    total.counts += c;
                    total.sent.push((n.platform.clone(), c));
                }
                if let Ok(o) =
                    serde_json::from_value::<Vec<(u64, crate::offers::Offer)>>(v["offers"].clone())
                {
                    total.offers.extend(o);
                }
                routed += v["routed"].as_u64().unwrap_or(0);
                calm &= v["quiescent"].as_bool() == Some(true)
                    && v["unacknowledged"].as_u64() == Some(0);
            }
            if calm && last.as_ref().is_some_and(|(r, _)| *r == routed) {
                return total;
            }
            if Instant::now() >= until {
                return last.map_or(total, |(_, c)| c);
            }
            last = Some((routed, total));
            actix::clock::sleep(Duration::from_millis(5)).await;
        }
    }

    /// Kills `platform`'s node at once (SIGKILL).
    pub fn kill(&mut self, platform: &str) -> bool {
        match self.nodes.iter_mut().find(|n| n.platform == platform) {
            Some(n) => n.child.kill().is_ok(),
            None => false,
        }
    }

    /// Stops every node (asked first, killed after 3 s), then the link and the server.
    pub fn stop(&mut self) {
        let pids: Vec<u32> = self
            .nodes
            .iter()
            .map(|n| n.child.id())
            .chain(self.server.as_ref().and_then(NatsServer::pid))
            .collect();
        let dirs: Vec<std::path::PathBuf> = self
            .server
            .as_ref()
            .map(|s| s.dir().to_path_buf())
            .into_iter()
            .chain(self._instance.0.parent().map(std::path::Path::to_path_buf))
            .collect();
        for n in &mut self.nodes {
            if let Some(mut s) = n.stdin.take() {
                let _ = writeln!(s, "stop");
            }
        }
        let until = Instant::now() + Duration::from_secs(3);
        for n in &mut self.nodes {
            while Instant::now() < until {
                if let Ok(Some(_)) = n.child.try_wait() {
                    break;
                }
                std::thread::sleep(Duration::from_millis(10));
            }
            let _ = n.child.kill();
            let _ = n.child.wait();
        }
        self.nodes.clear();
        self.link = None;
        if let Some(mut s) = self.server.take() {
            s.stop();
        }
        forget(&pids, &dirs);
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        self.stop();
    }
}

/// The `rade` binary that runs `rade node`: this program if it is `rade`, else the `rade`
/// beside it (the mission binaries are built and installed together with it), or
/// `RADE_BIN`.
fn rade_binary() -> anyhow::Result<std::path::PathBuf> {
    if let Ok(b) = std::env::var("RADE_BIN") {
        return Ok(b.into());
    }
    let me = std::env::current_exe()?;
    if me.file_stem().is_some_and(|n| n == "rade") {
        return Ok(me);
    }
    let beside = me.with_file_name(format!("rade{}", std::env::consts::EXE_SUFFIX));
    if beside.exists() {
        Ok(beside)
    } else {
        anyhow::bail!(
            "--distributed starts `rade node` for each platform, and there is no rade beside {} (set RADE_BIN)",
            me.display()
        )
    }
}

/// A node reached the virtual time of its `kill:` or `pause:` fault: SIGKILL, or SIGSTOP
/// then SIGCONT after the pause (by the system's `kill`, which rade's `forbid(unsafe)`
/// leaves the way to signal a process).
fn fault_signal(pid: u32, line: &str) {
    let signal = |s: &str| {
        let r = Command::new("kill").args([s, &pid.to_string()]).status();
        if let Err(e) = r {
            tracing::error!("kill {s} {pid}: {e}");
        }
    };
    if line == "fault kill" {
        tracing::info!("fault: SIGKILL to process {pid}");
        signal("-KILL");
    } else if let Some(secs) = line.strip_prefix("fault pause ") {
        let secs: f64 = secs.parse().unwrap_or(1.0);
        tracing::info!("fault: SIGSTOP to process {pid} for {secs} s");
        signal("-STOP");
        std::thread::sleep(Duration::from_secs_f64(secs.clamp(0.0, 3600.0)));
        signal("-CONT");
    }
}

/// What a signal must not leave behind: the processes and folders of the runs under way.
static LEFTOVERS: std::sync::Mutex<(Vec<u32>, Vec<std::path::PathBuf>)> =
    std::sync::Mutex::new((Vec::new(), Vec::new()));

/// Remembers `pid` (and `dir`) for [`guard_signals`] until [`forget`].
fn remember(pid: Option<u32>, dir: Option<&std::path::Path>) {
    guard_signals();
    if let Ok(mut l) = LEFTOVERS.lock() {
        l.0.extend(pid);
        l.1.extend(dir.map(std::path::Path::to_path_buf));
    }
}

/// Forgets what a cluster that stopped in order left nothing of.
fn forget(pids: &[u32], dirs: &[std::path::PathBuf]) {
    if let Ok(mut l) = LEFTOVERS.lock() {
        l.0.retain(|p| !pids.contains(p));
        l.1.retain(|d| !dirs.contains(d));
    }
}

/// On SIGINT, SIGTERM or SIGHUP sent to this process alone (not to its process group, as a
/// terminal's Ctrl-C is), the nodes and the NATS server it started would outlive it, with
/// their folders: a thread waits for those signals, kills what is remembered, removes the
/// folders and exits with 128 + the signal.
fn guard_signals() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
        let mut signals = match signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]) {
            Ok(s) => s,
            Err(e) => {
                tracing::warn!("cannot watch for signals (the nodes may outlive a kill): {e}");
                return;
            }
        };
        let r = std::thread::Builder::new()
            .name("rade-signals".into())
            .spawn(move || {
                if let Some(sig) = signals.forever().next() {
                    let (pids, dirs) = LEFTOVERS
                        .lock()
                        .map(|l| (l.0.clone(), l.1.clone()))
                        .unwrap_or_default();
                    for pid in pids {
                        let _ = Command::new("kill")
                            .args(["-KILL", &pid.to_string()])
                            .stderr(Stdio::null())
                            .status();
                    }
                    for d in dirs {
                        let _ = std::fs::remove_dir_all(d);
                    }
                    eprintln!("rade: stopped by signal {sig}; its nodes and NATS server with it");
                    std::process::exit(128 + sig);
                }
            });
        if let Err(e) = r {
            tracing::warn!("cannot watch for signals: {e}");
        }
    });
}

/// A file removed when dropped (the instance the nodes read).
mod tempfile_lite {
    /// Its path.
    #[derive(Debug)]
    pub struct TempFile(pub std::path::PathBuf);
    impl TempFile {
        pub fn new(name: &str, bytes: &[u8]) -> std::io::Result<TempFile> {
            let dir = std::env::temp_dir().join(format!("rade-{}", uuid::Uuid::new_v4().simple()));
            std::fs::create_dir_all(&dir)?;
            let path = dir.join(name);
            std::fs::write(&path, bytes)?;
            Ok(TempFile(path))
        }
    }
    impl Drop for TempFile {
        fn drop(&mut self) {
            if let Some(d) = self.0.parent() {
                let _ = std::fs::remove_dir_all(d);
            }
        }
    }
}

/// How a run is spread: over processes, and over threads of one process.
#[derive(Debug, Clone)]
pub struct Spread {
    pub distributed: Option<Distributed>,
    /// Arbiters for the platforms' agents in one process (1: all on one).
    pub threads: usize,
}

impl Default for Spread {
    fn default() -> Self {
        Spread {
            distributed: None,
            threads: 1,
        }
    }
}

/// The flags that spread a run over processes.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct SpreadFlags {
    /// Run each platform's agents in a process of its own (`rade node`), joined over NATS;
    /// the DF and the operator station stay in this process. Starts nats-server on a free
    /// loopback port unless --nats is given, and stops everything it started.
    #[arg(long)]
    pub distributed: bool,
    /// With --distributed: the NATS server to join (nats://host:port) instead of starting one.
    #[arg(long, requires = "distributed")]
    pub nats: Option<String>,
    /// How long a platform may go unheard before it is lost, in seconds (default 1).
    #[arg(long)]
    pub lease: Option<f64>,
    /// In one process: run the platforms' agents on this many arbiters (threads), each
    /// platform's agents together on one (default 1: all on one thread).
    #[arg(long, conflicts_with = "distributed")]
    pub threads: Option<usize>,
}

impl SpreadFlags {
    /// The spread asked for (`None`: one process); the error says which flag is wrong.
    pub fn parse(self) -> Result<Spread, String> {
        let threads = match self.threads {
            None => 1,
            Some(n) if (1..=1024).contains(&n) => n,
            Some(n) => return Err(format!("--threads must be from 1 to 1024, not {n}")),
        };
        let lease = match self.lease {
            None => Duration::from_secs(1),
            Some(s) if s.is_finite() && (0.01..=3600.0).contains(&s) => Duration::from_secs_f64(s),
            Some(s) => {
                return Err(format!(
                    "--lease must be from 0.01 to 3600 seconds, not {s}"
                ))
            }
        };
        if self.lease.is_some() && !self.distributed {
            return Err(
                "--lease is for --distributed runs (in one process nothing is lost but by a fault)"
                    .into(),
            );
        }
        Ok(Spread {
            distributed: self.distributed.then_some(Distributed {
                nats: self.nats,
                lease,
            }),
            threads,
        })
    }
}
