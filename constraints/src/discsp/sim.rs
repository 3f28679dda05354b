//! The deterministic driver: [`simulate`] runs every node of a problem with FIFO channels
//! (in a seeded random order of deliveries with [`simulate_with_schedule`]) and
//! [`collect`]s their results into a verdict.

use super::*;

/// Message counts between different nodes, by kind.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Counts {
    pub by_kind: BTreeMap<String, u64>,
    /// Termination detection's own messages (start and ack).
    pub detection: u64,
}

impl Counts {
    /// The strategy's own messages.
    pub fn algorithm(&self) -> u64 {
        self.by_kind.values().sum()
    }
}

/// The outcome of a distributed check.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Report {
    pub strategy: &'static str,
    pub verdict: Verdict,
    pub messages: Counts,
}

/// Why a simulation did not finish.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    #[error(transparent)]
    Problem(#[from] ProblemError),
    #[error("no verdict after {0} deliveries")]
    Budget(u64),
    #[error("termination was detected but nodes disagree: {0}")]
    Disagreement(String),
}

/// The FIFO channels of a simulation, by (sender, receiver).
type Channels<M> = BTreeMap<(NodeId, NodeId), VecDeque<Wrapped<M>>>;

/// Runs a strategy on a problem: FIFO channels between every pair of nodes, delivered in
/// an order drawn from `seed`, until termination is detected (or `budget` deliveries).
pub fn simulate<S: Strategy>(
    problem: &Problem,
    seed: u64,
    budget: u64,
) -> Result<Report, SimError> {
    run::<S>(problem, seed, budget, |id| S::node(problem, id))
}

/// [`simulate`] with every node built from its own [`Problem::part`], as the nodes of a
/// check spread over processes are: the same verdict and the same messages.
pub fn simulate_parts<S: Strategy>(
    problem: &Problem,
    seed: u64,
    budget: u64,
) -> Result<Report, SimError> {
    run::<S>(problem, seed, budget, |id| S::node(&problem.part(id), id))
}

fn run<S: Strategy>(
    problem: &Problem,
    seed: u64,
    budget: u64,
    node: impl Fn(NodeId) -> Result<S::Node, ProblemError>,
) -> Result<Report, SimError> {
    let n = problem.nodes();
    let mut nodes: Vec<Terminating<S::Node>> = Vec::with_capacity(n);
    for id in 0..n {
        nodes.push(Terminating::new(node(id)?, id, n));
    }
    let mut channels: Channels<<S::Node as DisCspNode>::Msg> = BTreeMap::new();
    let mut counts = Counts::default();
    let post = |from: NodeId,
                out: Vec<(NodeId, Wrapped<<S::Node as DisCspNode>::Msg>)>,
                channels: &mut BTreeMap<_, VecDeque<_>>,
                counts: &mut Counts| {
        for (to, m) in out {
            match &m {
                Wrapped::Basic(b) => {
                    *counts
                        .by_kind
                        .entry(<S::Node as DisCspNode>::kind(b).to_string())
                        .or_default() += 1
                }
                _ => counts.detection += 1,
            }
            channels.entry((from, to)).or_default().push_back(m);
        }
    };
    let out = nodes[0].start();
    post(0, out, &mut channels, &mut counts);
    let mut rng = seed | 1;
    let mut deliveries = 0u64;
    while !nodes[0].terminated {
        let ready: Vec<(NodeId, NodeId)> = channels
            .iter()
            .filter(|(_, q)| !q.is_empty())
            .map(|(k, _)| *k)
            .collect();
        if ready.is_empty() {
            // Nothing travels: every node that held messages back sends them.
            let held: Vec<NodeId> = (0..n).filter(|&i| nodes[i].pending()).collect();
            if held.is_empty() {
                break;
            }
            for i in held {
                let out = nodes[i].flush();
                post(i, out, &mut channels, &mut counts);
            }
            continue;
        }
        if deliveries >= budget {
            return Err(SimError::Budget(budget));
        }
        deliveries += 1;
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        let (from, to) = ready[(rng % ready.len() as u64) as usize];
        let Some(m) = channels.get_mut(&(from, to)).and_then(VecDeque::pop_front) else {
            continue;
        };
        let mut out = nodes[to].handle(from, m);
        // Flushed once nothing more waits for it, as the actor does.
        let waiting = channels.iter().any(|((_, r), q)| *r == to && !q.is_empty());
        if !waiting && nodes[to].pending() {
            out.extend(nodes[to].flush());
        }
        post(to, out, &mut channels, &mut counts);
    }
    let results: Vec<NodeResult> = nodes.iter().map(|t| t.inner.result()).collect();
    let verdict = collect(problem, &results).map_err(SimError::Disagreement)?;
    if let Verdict::Consistent(a) = &verdict {
        // Never report a non-solution as a solution.
        verify(problem, a).map_err(|e| {
            SimError::Disagreement(format!("the nodes settled on a non-solution: {e}"))
        })?;
    }
    Ok(Report {
        strategy: S::NAME,
        verdict,
        messages: counts,
    })
}

/// Runs strategy `S`, and, if it finds the problem consistent and every constraint is a
/// difference constraint, a second distributed phase with [`Bounds`] that turns the verdict
/// into the earliest schedule. The second phase's messages are counted under keys prefixed
/// `schedule:`. For `S = Bounds` the first phase already gives the earliest schedule.
pub fn simulate_with_schedule<S: Strategy>(
    problem: &Problem,
    seed: u64,
    budget: u64,
) -> Result<Report, SimError> {
    let mut first = simulate::<S>(problem, seed, budget)?;
    if S::NAME == Bounds::NAME || !matches!(first.verdict, Verdict::Consistent(_)) {
        return Ok(first);
    }
    match simulate::<Bounds>(problem, seed, budget) {
        Ok(second) => {
            for (k, v) in second.messages.by_kind {
                *first
                    .messages
                    .by_kind
                    .entry(format!("schedule:{k}"))
                    .or_default() += v;
            }
            first.messages.detection += second.messages.detection;
            if let Verdict::Consistent(_) = second.verdict {
                first.verdict = second.verdict;
            } else {
                return Err(SimError::Disagreement(format!(
                    "{} found a solution, bounds propagation none",
                    S::NAME
                )));
            }
            Ok(first)
        }
        // Not temporal: the first phase's solution is the schedule there is.
        Err(SimError::Problem(ProblemError::NotTemporal { .. })) => Ok(first),
        Err(e) => Err(e),
    }
}

/// Combines the nodes' results into a verdict.
pub fn collect(problem: &Problem, results: &[NodeResult]) -> Result<Verdict, String> {
    if results.contains(&NodeResult::NoSolution) {
        return Ok(Verdict::Inconsistent);
    }
    let mut values = vec![None; problem.vars.len()];
    for r in results {
        if let NodeResult::Values(vs) = r {
            for (x, v) in vs {
                values[x.0 as usize] = Some(*v);
            }
        }
    }
    values
        .into_iter()
        .enumerate()
        .map(|(i, v)| v.ok_or_else(|| format!("no value for {}", problem.vars[i].name)))
        .collect::<Result<Vec<_>, _>>()
        .map(Verdict::Consistent)
}
