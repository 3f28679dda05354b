//! Test oracles shared by the allocation tests.

use rade_platforms::carrier::{recompute, Instance};

/// The least makespan over every assignment of platforms to jobs (`None` if no assignment
/// is capable), by enumeration and the independent recomputation.
#[allow(dead_code)]
pub fn brute_force(inst: &Instance) -> Option<i64> {
    let n = inst.jobs().len();
    let p = inst.platforms.len();
    let mut best: Option<i64> = None;
    let mut a = vec![0usize; n];
    loop {
        if let Ok((mk, _)) = recompute(inst, &a) {
            best = Some(best.map_or(mk, |b| b.min(mk)));
        }
        let mut i = 0;
        loop {
            if i == n {
                return best;
            }
            a[i] += 1;
            if a[i] < p {
                break;
            }
            a[i] = 0;
            i += 1;
        }
    }
}

// The helpers below are for the tests that run the agents; each test crate compiles this
// module and uses part of it.

/// Every platform can coordinate, so composite nodes go wherever the search sends them.
#[allow(dead_code)]
pub fn all_coordinate(mut inst: Instance) -> Instance {
    for p in &mut inst.platforms {
        if !p.capabilities.iter().any(|c| c == "coordinate") {
            p.capabilities.push("coordinate".into());
        }
    }
    inst
}

/// A sniffing agent platform named `name` with the DF and `instance`'s team (each platform
/// with the owner's policy `approval(p)`), once the resource agents have registered; the
/// operator's delegation agent.
#[allow(dead_code)]
pub async fn team(
    name: &str,
    instance: &Instance,
    approval: impl Fn(usize) -> rade_agents::interface::Approval,
) -> (rade_runtime::Platform, rade_acl::AgentId) {
    let p = rade_runtime::Platform::start(rade_runtime::PlatformConfig::named(name).sniffing());
    rade_df::start(&p).expect("df");
    let op = rade_agents::team::spawn_team(
        &p,
        std::sync::Arc::new(rade_platforms::carrier::Model::owned(instance.clone())),
        std::sync::Arc::new(rade_platforms::told::CarrierKnowledge::new(instance)),
        approval,
        "OP",
    )
    .expect("the agents start");
    // The resource agents register their capabilities with the DF first.
    registered(&p, instance.platforms.len()).await;
    (p, op)
}

/// Asks the delegation agent `op` on `p` for `req` and reads the result it informs of;
/// panics, showing the answer, if the answer is not an `inform`.
#[allow(dead_code)]
pub async fn ask(
    p: &rade_runtime::Platform,
    op: &rade_acl::AgentId,
    req: &rade_ontology::AllocateRequest,
    wait: std::time::Duration,
) -> (rade_ontology::AllocationResult, rade_acl::AclMessage) {
    let answer = p
        .request(rade_ontology::resource::request(op, req.to_act()), wait)
        .await
        .expect("an answer");
    assert_eq!(
        answer.performative,
        rade_acl::Performative::Inform,
        "{}",
        answer.to_fipa_string()
    );
    let result = rade_ontology::AllocationResult::read(answer.content.as_deref().unwrap_or(""))
        .expect("a result");
    (result, answer)
}

/// The platform index of every leaf, in depth-first order, as the benchmark's
/// recomputation takes it.
#[allow(dead_code)]
pub fn assignment_of(instance: &Instance, nodes: &[rade_allocate::Entry]) -> Vec<usize> {
    instance
        .tst()
        .walk()
        .into_iter()
        .filter(|n| n.is_leaf())
        .map(|leaf| {
            let e = nodes.iter().find(|e| e.node == leaf.name).expect("leaf");
            instance
                .platforms
                .iter()
                .position(|p| p.id == e.platform)
                .expect("platform")
        })
        .collect()
}

/// Every conversation of the platform's trace passes the conformance monitor; the trace.
#[allow(dead_code)]
pub fn conforms(p: &rade_runtime::Platform) -> Vec<rade_acl::AclMessage> {
    let trace: Vec<rade_acl::AclMessage> = p.trace().into_iter().map(|e| e.msg).collect();
    for r in rade_acl::protocol::monitor::check_trace(&trace) {
        assert!(r.is_ok(), "{r}");
    }
    trace
}

/// Waits until the DF of `p` lists at least `n` registrations (every platform's resource
/// agent registers its capabilities when it starts): the event itself, not a sleep that a
/// loaded machine outlasts. Panics after 10 s, saying how many there were.
#[allow(dead_code)]
pub async fn registered(p: &rade_runtime::Platform, n: usize) {
    let df = rade_df::df_aid(p);
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(10);
    loop {
        let msg = rade_df::client::search(&df, &Default::default(), None);
        let answer = p
            .request(msg, std::time::Duration::from_secs(10))
            .await
            .expect("the DF answers");
        let found = rade_df::client::read_descriptions(answer.content.as_deref().unwrap_or(""))
            .map(|d| d.len())
            .unwrap_or(0);
        if found >= n {
            return;
        }
        assert!(
            std::time::Instant::now() < deadline,
            "only {found} of {n} registrations with the DF within 10 s"
        );
        actix::clock::sleep(std::time::Duration::from_millis(2)).await;
    }
}
