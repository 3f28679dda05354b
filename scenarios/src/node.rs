//! `rade node`: one platform's agents in a process of their own, joined to the others over
//! NATS (`rade-nats`). The process holds that platform's specification and the shared map
//! only: the other platforms' entries of the file are dropped before any agent starts.
//!
//! What the launcher (`crate::distributed`) and the node say to each other goes over the
//! node's standard input and output, one line each: the node prints `ready <pid>` once its
//! agents run; `counts` asks for the messages its agents sent (`counts {json}`); `stop`, or
//! the end of its input (the launcher is gone), stops it. A node found lost by the others
//! (fenced) prints `fenced` and exits 5; one that loses the main process exits 6.

use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Duration;

use rade_agents::team::{spawn_platform, MessageCounter};
use rade_nats::{NatsLink, NatsOptions, MAIN};
use rade_runtime::{Platform, PlatformConfig};

/// Where a node's platform comes from.
#[derive(Debug, Clone)]
pub struct NodeArgs {
    /// The platform's id.
    pub platform: String,
    /// The NATS server.
    pub nats: String,
    /// The carrier instance file, or the scenario file.
    pub file: std::path::PathBuf,
    /// Whether `file` is a scenario (rade-scenario/1) rather than a carrier instance.
    pub scenario: bool,
    /// Faults (`lose:P@T`, `slow:A:F`) as `rade execute` takes them.
    pub faults: Vec<String>,
    /// The protocol result deadline of the run (the launcher's, in ms).
    pub result_ms: u64,
    /// The lease, in ms.
    pub lease_ms: u64,
    /// What the platform publishes in the DF.
    pub publish: rade_agents::resource::Publish,
    /// The station that owns the platform and may lend it (`--owned-by`).
    pub owned_by: Option<String>,
}

/// The one platform a node holds.
enum Team {
    Carrier(rade_platforms::carrier::Instance),
    Scenario(Arc<rade_platforms::scenario::Loaded>),
}

/// The environment variables that carry the node's NATS credentials (not its arguments,
/// which every user of the machine can read).
pub const USER_VAR: &str = "RADE_NATS_USER";
/// See [`USER_VAR`].
pub const PASSWORD_VAR: &str = "RADE_NATS_PASSWORD";

/// Runs the node until it is stopped; the exit status.
pub fn run(args: NodeArgs) -> anyhow::Result<u8> {
    let text = std::fs::read_to_string(&args.file)
        .map_err(|e| anyhow::anyhow!("{}: {e}", args.file.display()))?;
    let faults: Vec<rade_platforms::legacy::Fault> = args
        .faults
        .iter()
        .map(|f| {
            f.parse()
                .map_err(|e: rade_platforms::legacy::FaultError| anyhow::anyhow!("{e}"))
        })
        .collect::<Result<_, _>>()?;
    let no_such = |ids: Vec<&str>| {
        anyhow::anyhow!(
            "{}: no platform {} (its platforms: {})",
            args.file.display(),
            args.platform,
            ids.join(", ")
        )
    };
    // Only this platform's specification stays in the process.
    let team: Team = if args.scenario {
        let mut loaded = rade_platforms::scenario::Scenario::load(&text)
            .map_err(|e| anyhow::anyhow!("{}: {e}", args.file.display()))?;
        let ids: Vec<&str> = loaded
            .scenario
            .platforms
            .iter()
            .map(|p| p.id.as_str())
            .collect();
        if !ids.contains(&args.platform.as_str()) {
            return Err(no_such(ids));
        }
        loaded.scenario.platforms.retain(|p| p.id == args.platform);
        Team::Scenario(Arc::new(loaded))
    } else {
        let mut inst = rade_platforms::carrier::Instance::from_json(&text)
            .map_err(|e| anyhow::anyhow!("{}: {e}", args.file.display()))?;
        let ids: Vec<&str> = inst.platforms.iter().map(|p| p.id.as_str()).collect();
        if !ids.contains(&args.platform.as_str()) {
            return Err(no_such(ids));
        }
        inst.platforms.retain(|p| p.id == args.platform);
        Team::Carrier(inst)
    };
    let credentials = match (std::env::var(USER_VAR), std::env::var(PASSWORD_VAR)) {
        (Ok(u), Ok(p)) => Some((u, p)),
        _ => None,
    };
    let (lines_tx, mut lines) = tokio::sync::mpsc::unbounded_channel::<String>();
    std::thread::Builder::new()
        .name("rade-node-stdin".into())
        .spawn(move || {
            let mut line = String::new();
            loop {
                line.clear();
                match std::io::stdin().read_line(&mut line) {
                    Ok(0) | Err(_) => {
                        let _ = lines_tx.send("stop".into());
                        return;
                    }
                    Ok(_) => {
                        if lines_tx.send(line.trim().to_string()).is_err() {
                            return;
                        }
                    }
                }
            }
        })?;
    let system = actix::System::new();
    system.block_on(async move {
        let timeouts = rade_acl::protocol::Timeouts {
            result: Duration::from_millis(args.result_ms),
            ..Default::default()
        };
        let p = Platform::start(
            PlatformConfig::named("rade")
                .with_timeouts(timeouts)
                .with_lease(Duration::from_millis(args.lease_ms)),
        );
        let mut options = NatsOptions::new(&args.nats, &args.platform);
        if let Some((u, pw)) = &credentials {
            options = options.with_credentials(u, pw);
        }
        let link = NatsLink::join(&p, options)?;
        link.wait_for_peers(&[MAIN], Duration::from_secs(10))
            .map_err(|_| anyhow::anyhow!("the main process was not heard within 10 s"))?;
        let counter = MessageCounter::attach(&p);
        let offers = crate::offers::watch(&p);
        let approve = rade_agents::interface::approve_all;
        let publish = args.publish;
        match &team {
            Team::Carrier(inst) => {
                let model = Arc::new(rade_platforms::carrier::Model::owned(inst.clone()));
                let knowledge = Arc::new(rade_platforms::told::CarrierKnowledge::new(inst));
                let legacy = Box::new(rade_platforms::legacy::SimulatedUav::of_model(
                    model.clone(),
                    0,
                    &faults,
                ));
                match &args.owned_by {
                    Some(owner) => rade_agents::team::spawn_owned_platform(
                        &p, model, knowledge, 0, owner, publish, legacy,
                    ),
                    None => spawn_platform(&p, model, knowledge, 0, approve(), publish, legacy),
                }
            }
            Team::Scenario(loaded) => {
                let knowledge = Arc::new(rade_platforms::told::ScenarioKnowledge::new(loaded));
                let legacy = Box::new(rade_platforms::legacy::SimulatedUav::of_scenario(
                    loaded.clone(),
                    0,
                    &faults,
                ));
                match &args.owned_by {
                    Some(owner) => rade_agents::team::spawn_owned_platform(
                        &p,
                        loaded.clone(),
                        knowledge,
                        0,
                        owner,
                        publish,
                        legacy,
                    ),
                    None => {
                        spawn_platform(&p, loaded.clone(), knowledge, 0, approve(), publish, legacy)
                    }
                }
            }
        }
        .map_err(|e| anyhow::anyhow!("starting the agents: {e}"))?;
        say(&format!("ready {}", std::process::id()));
        // A kill: or pause: fault of this platform: once its execution reaches the time
        // (it silences the node), the launcher is asked to signal this process.
        use rade_platforms::legacy::{Fault, Loss};
        let mut signal = faults.iter().find_map(|f| match f {
            Fault::Lose { platform, how, .. }
                if *platform == args.platform && *how != Loss::Silent =>
            {
                Some(*how)
            }
            _ => None,
        });
        // A pause shorter than the lease: the platform's execution went silent at T (as
        // with `lose:`), so its beats stay off for a lease and a half at least, or it
        // would beat on, never found lost, while its mission waits for it forever.
        let lease = Duration::from_millis(args.lease_ms);
        let mut resume_at: Option<std::time::Instant> = None;
        let code = loop {
            if let Some(how) = signal {
                if !p.liveness().beating().contains(&args.platform) {
                    signal = None;
                    match how {
                        Loss::Pause { seconds } => {
                            let pause = Duration::from_secs_f64(seconds.clamp(0.0, 3600.0));
                            if pause >= lease * 3 / 2 {
                                // Beats go on until the process itself is stopped.
                                p.liveness().resume(&args.platform);
                            } else {
                                resume_at = Some(std::time::Instant::now() + lease * 3 / 2);
                            }
                            say(&format!("fault pause {seconds}"));
                        }
                        _ => say("fault kill"),
                    }
                }
            }
            if resume_at.is_some_and(|t| std::time::Instant::now() >= t) {
                resume_at = None;
                p.liveness().resume(&args.platform);
            }
            let line = actix::clock::timeout(Duration::from_millis(100), lines.recv()).await;
            if link.fenced() {
                say("fenced");
                break 5;
            }
            if p.liveness().is_lost(MAIN) {
                say("main lost");
                break 6;
            }
            match line {
                Ok(Some(l)) if l == "counts" => {
                    let counts = counter.lock().map(|c| c.counts).unwrap_or_default();
                    let offers = offers.lock().map(|o| o.timed()).unwrap_or_default();
                    let v = serde_json::json!({
                        "counts": counts,
                        "offers": offers,
                        "quiescent": p.quiescent(),
                        "unacknowledged": link.unacknowledged(),
                        "routed": p.stats().routed.load(Ordering::SeqCst),
                    });
                    say(&format!("counts {v}"));
                }
                Ok(Some(l)) if l == "stop" => break 0,
                Ok(None) => break 0,
                Ok(Some(other)) => tracing::warn!("rade node: unknown command {other:?}"),
                Err(_) => {}
            }
        };
        let _ = p.shutdown_and_wait(Duration::from_secs(2)).await;
        drop(link);
        say("stopped");
        Ok(code)
    })
}

fn say(line: &str) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{line}");
    let _ = out.flush();
}
