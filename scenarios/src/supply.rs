//! `supply-delivery`: the thesis's section 6.3 mission end to end, in one process or one
//! process per platform (`--distributed`: OP2's lender reaches the borrowed platform by a
//! message, `(admit ...)`, wherever it runs). Figure
//! 6.8's load-fly-unload carrier pattern (`platforms/data/carrier/supply_delivery_6_3.json`,
//! or any carrier-benchmark instance) is allocated by agents among operator OP1's
//! platforms and one it borrows from a second operator, OP2, through OP2's interface agent
//! (`rade_agents::lending`); the first proposal (by the thesis's marginal-cost auctions)
//! takes longer than OP1 wants, so OP1 rejects it adding a deadline (30 minutes by
//! default: `Verdict::Deadline`), and the platforms allocate again under it, with
//! backjumping; OP1 approves and the mission executes in virtual time.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use rade_agents::delegation::{Judge, Verdict};
use rade_ontology::{AllocateRequest, AllocationResult};
use rade_platforms::carrier::Instance;

use crate::execute::Options;

/// The built-in instance: one carrier pattern, P1 (the only carrier pilot) and P2 near the
/// depot, P3 north, near the survivors, OP2's.
pub const INSTANCE: &str = include_str!("../../platforms/data/carrier/supply_delivery_6_3.json");

/// What OP1 said to each proposal: its makespan and the verdict.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Judged {
    pub makespan: i64,
    pub verdict: String,
}

/// What the run did.
#[derive(Debug)]
pub struct Delivered {
    pub result: AllocationResult,
    /// The platform borrowed from OP2, and OP2's answer.
    pub borrowed: Option<(String, String)>,
    pub proposals: Vec<Judged>,
    pub trace: Option<String>,
    /// With `--distributed`, every process of the run.
    pub processes: Vec<crate::distributed::ProcessInfo>,
}

/// Runs the mission of `inst` with `borrow` (a platform of `inst` that belongs to OP2 and
/// is borrowed before the allocation) and OP1's `deadline` added on rejecting the first
/// proposal if it ends later (`None`: OP1 approves the first).
pub fn deliver(
    inst: Instance,
    borrow: Option<String>,
    deadline: Option<i64>,
    options: &Options,
) -> anyhow::Result<Delivered> {
    if let Some(b) = &borrow {
        if !inst.platforms.iter().any(|p| &p.id == b) {
            anyhow::bail!("--borrow {b}: the instance has no platform {b}");
        }
    }
    let tst = inst.tst();
    let mut req = AllocateRequest::new(rade_tst::print(&tst));
    // The thesis's auctions: marginal cost, candidates in bid order.
    req.strategy = Some(rade_allocate::AuctionStrategy::MarginalCost);
    req.steer = false;
    req.improve = Duration::ZERO;
    req.execute = true;
    req.realtime = options.realtime;
    // `--profile`, `--prune`, `--publish`.
    req.prune = options
        .profile
        .settings(rade_allocate::Settings::default())
        .prune;
    (req.discsp, req.awcs) = options
        .profile
        .discsp(rade_ontology::DisCspMode::Final, false);
    // A fault that names nothing of the mission would be ignored silently.
    crate::execute::check_faults(
        &crate::execute::Mission::Carrier(inst.clone()),
        &options.faults,
    )
    .map_err(|e| anyhow::anyhow!(e))?;
    if options.threads > 1 {
        anyhow::bail!("--threads is not offered for supply-delivery yet: its platforms start all at once, and the DF would list them in the order the threads happen to register them");
    }
    // With --distributed every platform runs in its own process; OP1, OP2 (and the DF)
    // stay in this one. The borrowed platform is told by OP2's lender, by a message,
    // whom to admit.
    let team = options
        .distributed
        .clone()
        .map(|how| crate::distributed::DistributedTeam {
            how,
            source: crate::distributed::TeamSource::Carrier(inst.clone()),
            faults: options.fault_args.clone(),
            publish: options.profile.publish,
            owners: borrow
                .iter()
                .map(|b| (b.clone(), "OP2".to_string()))
                .collect(),
        });
    let trace = options.trace.is_some();
    let faults = options.faults.clone();
    let system = actix::System::new();
    system.block_on(async move {
        // Two allocations at most: the first, and the one under the deadline.
        let (p, timeouts) = crate::execute::mission_platform(&tst, req.time_limit * 2, options);
        let mut cluster = None;
        let run = async {
            rade_df::start(&p).map_err(|e| anyhow::anyhow!("starting the DF: {e}"))?;
            let model = Arc::new(rade_platforms::carrier::Model::owned(inst.clone()));
            let knowledge = Arc::new(rade_platforms::told::CarrierKnowledge::new(&inst));
            match &team {
                Some(d) => {
                    let c =
                        crate::distributed::Cluster::launch(&p, d, timeouts.result, "OP1").await?;
                    cluster = Some(c);
                }
                None => {
                    for (i, plat) in inst.platforms.iter().enumerate() {
                        let legacy = Box::new(rade_platforms::legacy::SimulatedUav::of_model(
                            model.clone(),
                            i,
                            &faults,
                        ));
                        let publish = options.profile.publish;
                        // The borrowed platform takes requests from its owner's station
                        // only, until it is lent.
                        if borrow.as_ref() == Some(&plat.id) {
                            rade_agents::team::spawn_owned_platform(
                                &p,
                                model.clone(),
                                knowledge.clone(),
                                i,
                                "OP2",
                                publish,
                                legacy,
                            )
                        } else {
                            rade_agents::team::spawn_platform(
                                &p,
                                model.clone(),
                                knowledge.clone(),
                                i,
                                rade_agents::interface::approve_all(),
                                publish,
                                legacy,
                            )
                        }
                        .map_err(|e| anyhow::anyhow!("starting {}: {e}", plat.id))?;
                    }
                }
            }
            let lender = match &borrow {
                None => None,
                Some(b) => Some(
                    rade_agents::team::spawn_lender(&p, "OP2", vec![b.clone()])
                        .map_err(|e| anyhow::anyhow!("starting OP2: {e}"))?,
                ),
            };
            let judged = Arc::new(Mutex::new(Vec::new()));
            let op = rade_agents::team::spawn_operator_with(
                &p,
                "OP1",
                knowledge,
                judge(deadline, judged.clone()),
            )
            .map_err(|e| anyhow::anyhow!("starting OP1: {e}"))?;
            crate::distributed::wait_for_registrations(&p, inst.platforms.len()).await?;
            let mut borrowed = None;
            if let (Some(b), Some(to)) = (&borrow, &lender) {
                // OP1 asks OP2, through OP2's interface, for the platform: for OP1's
                // station and every platform of OP1's (a platform in charge delegates).
                let mut who: Vec<&str> = vec!["OP1"];
                who.extend(
                    inst.platforms
                        .iter()
                        .map(|q| q.id.as_str())
                        .filter(|q| q != b),
                );
                let answer = p
                    .request(
                        rade_ontology::lending::lend_request(to, b, &who),
                        Duration::from_secs(5),
                    )
                    .await
                    .map_err(|e| anyhow::anyhow!("asking OP2 for {b}: {e}"))?;
                borrowed = Some((b.clone(), answer.performative.to_string()));
            }
            let wait = timeouts.result + Duration::from_secs(5);
            let result = crate::allocate::ask_operator(&p, &op, &req, wait).await?;
            let proposals = judged.lock().map(|v| v.clone()).unwrap_or_default();
            let mut processes = Vec::new();
            if let Some(c) = cluster.as_mut() {
                crate::distributed::settle(&p).await;
                let _ = c.counts(&p, Duration::from_secs(10)).await;
                processes = c.processes();
            }
            Ok(Delivered {
                result,
                borrowed,
                proposals,
                trace: trace.then(|| p.trace_json()),
                processes,
            })
        }
        .await;
        // Waited for, so that an agent started just before an early error still runs its
        // setup and takedown while the runtime does (not as it is torn down).
        let _ = p.shutdown_and_wait(Duration::from_secs(2)).await;
        run
    })
}

/// OP1's judgement: a proposal ending after `deadline` is rejected with the deadline
/// added (once); everything else approved. Each verdict is recorded in `judged`.
fn judge(deadline: Option<i64>, judged: Arc<Mutex<Vec<Judged>>>) -> Judge {
    let mut added = false;
    Box::new(move |proposal| {
        let verdict = match deadline {
            Some(d) if !added && proposal.makespan > d => {
                added = true;
                Verdict::Deadline {
                    deadline: d,
                    reason: format!(
                        "it ends at {} ({:.0} minutes): the mission must end within {} ({:.0} minutes)",
                        proposal.makespan,
                        proposal.makespan as f64 / 60.0,
                        d,
                        d as f64 / 60.0
                    ),
                }
            }
            _ => Verdict::Approve,
        };
        if let Ok(mut v) = judged.lock() {
            v.push(Judged {
                makespan: proposal.makespan,
                verdict: match &verdict {
                    Verdict::Approve => "approved".into(),
                    Verdict::Reject(r) => format!("rejected: {r}"),
                    Verdict::Deadline { deadline, reason } => {
                        format!("rejected, deadline {deadline} added: {reason}")
                    }
                },
            });
        }
        verdict
    })
}

/// Runs `inst` and prints the report (text, or JSON with `options.json`); the exit status
/// as `rade execute`'s.
pub fn run(
    inst: Instance,
    borrow: Option<String>,
    deadline: Option<i64>,
    options: &Options,
) -> anyhow::Result<u8> {
    let tst = inst.tst();
    let d = deliver(inst.clone(), borrow, deadline, options)?;
    if let (Some(file), Some(t)) = (&options.trace, &d.trace) {
        std::fs::write(file, t).map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))?;
    }
    let out = if options.json {
        let mut r = crate::execute::report(&d.result, &tst, Some(&inst));
        r["borrowed"] = serde_json::json!(d.borrowed.as_ref().map(|(b, a)| serde_json::json!({
            "platform": b, "from": "OP2", "answer": a,
        })));
        r["proposals"] = serde_json::json!(d
            .proposals
            .iter()
            .map(|j| serde_json::json!({ "makespan": j.makespan, "verdict": j.verdict }))
            .collect::<Vec<_>>());
        if !d.processes.is_empty() {
            r["processes"] = serde_json::json!(d.processes);
        }
        format!("{r}\n")
    } else {
        let mut out = String::new();
        if let Some((b, a)) = &d.borrowed {
            out.push_str(&format!("OP1 asks OP2 to lend {b}: {a}\n"));
        }
        for (k, j) in d.proposals.iter().enumerate() {
            out.push_str(&format!(
                "proposal {}: ends at {} ({:.1} minutes): {}\n",
                k + 1,
                j.makespan,
                j.makespan as f64 / 60.0,
                j.verdict
            ));
        }
        out.push_str(&crate::execute::text(&d.result));
        out.push_str(&crate::execute::gantt(&d.result, &tst));
        out
    };
    use std::io::Write;
    if let Err(e) = std::io::stdout().lock().write_all(out.as_bytes()) {
        if e.kind() != std::io::ErrorKind::BrokenPipe {
            anyhow::bail!("cannot write the report: {e}");
        }
    }
    Ok(match &d.result.mission {
        Some(m) if m.completed => 0,
        Some(_) => 4,
        None => 1,
    })
}
