//! `rade bench constraints`: the temporal core and the distributed check, each side by side
//! with its baseline in one run.
//!
//! * Temporal core: a network shaped like an allocated TST (chains of task time points with
//!   forward precedence edges between chains, and deadlines with slack) of n points and
//!   about 3n edges. One *operation* is what AllocateTST does at each step: add a
//!   constraint, read the earliest schedule (the consistency check), remove it again. rade's
//!   incremental core does it in place; the baselines recompute the earliest schedule from
//!   scratch with Bellman-Ford (every n) and Floyd-Warshall (n ≤ 400, as it is O(n³)).
//! * Distributed check: a temporal network spread over 4 node agents on one rade platform,
//!   checked with the bounds strategy (and AWCS on a small one), against the centralized
//!   temporal core on the same network.

use std::time::{Duration, Instant};

use rade_agents::discsp::check;
use rade_constraints::discsp::{Awcs, Bounds, Problem, Verdict};
use rade_constraints::model::{Cmp, Constraint, Linear, Var};
use rade_constraints::temporal::{bellman_ford, floyd_warshall, Edge, Point, Stn, ORIGIN};
use rade_runtime::{Platform, PlatformConfig};

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n.max(1)
    }
}

/// Edges of a TST-shaped network on points 1..=n (point 0 is the origin).
fn network(n: usize, rng: &mut Rng) -> Vec<Edge> {
    let mut edges = Vec::new();
    for i in 1..n {
        // Chains of 10: each point follows the previous one of its chain.
        if i % 10 != 0 {
            edges.push(Edge {
                from: Point(i as u32),
                to: Point(i as u32 + 1),
                gap: 1 + rng.below(9) as i64,
            });
        }
    }
    for _ in 0..n {
        let a = 1 + rng.below(n as u64 - 1) as u32;
        let b = 1 + rng.below(n as u64 - 1) as u32;
        if a < b {
            edges.push(Edge {
                from: Point(a),
                to: Point(b),
                gap: rng.below(5) as i64,
            });
        }
    }
    // Generous deadlines on a few points: t ≤ 100 n.
    for _ in 0..n / 10 {
        let a = 1 + rng.below(n as u64 - 1) as u32;
        edges.push(Edge {
            from: Point(a),
            to: ORIGIN,
            gap: -(100 * n as i64),
        });
    }
    edges
}

fn fmt_dur(d: Duration) -> String {
    let us = d.as_secs_f64() * 1e6;
    if us < 1000.0 {
        format!("{us:.1} µs")
    } else {
        format!("{:.2} ms", us / 1000.0)
    }
}

/// The temporal-core table rows.
pub fn temporal(sizes: &[usize], ops: usize) -> String {
    let mut out = String::from("| points | edges | build (incremental) | rade op (add + check + remove) | Bellman-Ford op | ratio BF / rade | Floyd-Warshall op | ratio FW / rade |\n|---|---|---|---|---|---|---|---|\n");
    for &n in sizes {
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15 ^ n as u64);
        let edges = network(n, &mut rng);
        let mut stn = Stn::new();
        for _ in 0..n {
            stn.add_point();
        }
        let t = Instant::now();
        for e in &edges {
            stn.add(e.from, e.to, e.gap)
                .expect("the benchmark network is consistent");
        }
        let build = t.elapsed();
        let probes: Vec<Edge> = (0..ops)
            .map(|_| {
                let a = 1 + rng.below(n as u64 - 1) as u32;
                let b = 1 + rng.below(n as u64 - 1) as u32;
                let (a, b) = if a < b {
                    (a, b)
                } else {
                    (b, a.max(b + 1).min(n as u32))
                };
                Edge {
                    from: Point(a),
                    to: Point(b),
                    gap: 1 + rng.below(20) as i64,
                }
            })
            .collect();
        let t = Instant::now();
        let mut sink = 0i64;
        for p in &probes {
            if let Ok(id) = stn.add(p.from, p.to, p.gap) {
                sink += stn.earliest(p.to);
                stn.remove(id);
            }
        }
        let rade = t.elapsed() / ops as u32;
        let bf_ops = if n >= 5000 {
            3
        } else if n >= 1000 {
            10
        } else {
            ops.min(100)
        };
        let mut all = edges.clone();
        let t = Instant::now();
        for p in probes.iter().take(bf_ops) {
            all.push(*p);
            sink += bellman_ford(n + 1, &all)
                .map(|s| s[p.to.0 as usize])
                .unwrap_or(0);
            all.pop();
        }
        let bf = t.elapsed() / bf_ops as u32;
        let fw = if n <= 400 {
            let k = 5.min(ops);
            let t = Instant::now();
            for p in probes.iter().take(k) {
                all.push(*p);
                sink += floyd_warshall(n + 1, &all)
                    .map(|s| s[p.to.0 as usize])
                    .unwrap_or(0);
                all.pop();
            }
            Some(t.elapsed() / k as u32)
        } else {
            None
        };
        std::hint::black_box(sink);
        let ratio = |d: Duration| d.as_secs_f64() / rade.as_secs_f64().max(1e-12);
        out.push_str(&format!(
            "| {n} | {} | {} | {} | {} | {:.0}x | {} | {} |\n",
            edges.len(),
            fmt_dur(build),
            fmt_dur(rade),
            fmt_dur(bf),
            ratio(bf),
            fw.map(fmt_dur).unwrap_or_else(|| "(skipped: O(n³))".into()),
            fw.map(|d| format!("{:.0}x", ratio(d)))
                .unwrap_or_else(|| "-".into()),
        ));
    }
    out
}

/// A temporal problem over 4 nodes: `n` points, chains and cross links, a deadline.
fn distributed_problem(n: usize, horizon: i64, seed: u64) -> Problem {
    let mut rng = Rng(seed);
    let mut p = Problem::default();
    let v: Vec<Var> = (0..n)
        .map(|i| p.var(format!("t{i}"), i * 4 / n, 0, horizon))
        .collect();
    for i in 0..n - 1 {
        if (i + 1) % (n / 4).max(1) != 0 {
            p.constrain(Constraint::difference(
                v[i],
                v[i + 1],
                -(1 + rng.below(4) as i64),
            ));
        }
    }
    for _ in 0..n / 2 {
        let a = rng.below(n as u64) as usize;
        let b = rng.below(n as u64) as usize;
        if a < b {
            p.constrain(Constraint::difference(v[a], v[b], -(rng.below(3) as i64)));
        }
    }
    p.constrain(Constraint::cmp(
        Linear::var(v[n - 1]),
        Cmp::Le,
        Linear::constant(horizon),
    ));
    p
}

fn centralized(p: &Problem) -> (Option<Vec<i64>>, Duration) {
    let t = Instant::now();
    let mut s = Stn::new();
    let pts: Vec<Point> = p.vars.iter().map(|_| s.add_point()).collect();
    let mut ok = true;
    for (i, d) in p.vars.iter().enumerate() {
        ok &= s.add_upper(ORIGIN, pts[i], d.hi).is_ok();
    }
    for c in &p.constraints {
        ok &= matches!(s.add_constraint(c, |v| pts[v.0 as usize]), Ok(Some(_)));
    }
    let sched = ok.then(|| pts.iter().map(|p| s.earliest(*p)).collect());
    (sched, t.elapsed())
}

/// The distributed-check rows.
pub async fn distributed(rounds: usize) -> anyhow::Result<String> {
    let platform = Platform::start(PlatformConfig::named("bench"));
    let mut out = String::from("| network | strategy | verdict | messages (algorithm + detection) | 4 node agents | centralized temporal core | ratio |\n|---|---|---|---|---|---|---|\n");
    let cases: [(usize, i64, bool); 3] =
        [(200, 2000, false), (1000, 10_000, false), (16, 40, true)];
    for (k, (n, horizon, with_awcs)) in cases.into_iter().enumerate() {
        let p = distributed_problem(n, horizon, 7 + k as u64);
        let (want, _) = centralized(&p);
        let mut central = Vec::new();
        for _ in 0..rounds {
            central.push(centralized(&p).1);
        }
        central.sort();
        let central = central[central.len() / 2];
        let mut strategies: Vec<&str> = vec!["bounds"];
        if with_awcs {
            strategies.push("awcs");
        }
        for s in strategies {
            let mut times = Vec::new();
            let mut last = None;
            for r in 0..rounds {
                let prefix = format!("{s}{k}r{r}n");
                let t = Instant::now();
                let rep = match s {
                    "bounds" => {
                        check::<Bounds>(&platform, p.clone(), &prefix, Duration::from_secs(60))
                            .await
                    }
                    _ => {
                        check::<Awcs>(&platform, p.clone(), &prefix, Duration::from_secs(60)).await
                    }
                }
                .map_err(|e| anyhow::anyhow!("{e}"))?;
                times.push(t.elapsed());
                last = Some(rep);
            }
            times.sort();
            let t = times[times.len() / 2];
            let rep = last.ok_or_else(|| anyhow::anyhow!("no rounds"))?;
            let agrees = match (&rep.verdict, &want) {
                (Verdict::Consistent(a), Some(w)) => s != "bounds" || a == w,
                (Verdict::Inconsistent, None) => true,
                _ => false,
            };
            anyhow::ensure!(
                agrees,
                "{s} disagrees with the centralized check on network {k}"
            );
            out.push_str(&format!(
                "| {n} points, {} constraints | {s} | {} | {} + {} | {} | {} | {:.0}x |\n",
                p.constraints.len(),
                if matches!(rep.verdict, Verdict::Consistent(_)) {
                    "consistent"
                } else {
                    "inconsistent"
                },
                rep.messages.algorithm(),
                rep.messages.detection,
                fmt_dur(t),
                fmt_dur(central),
                t.as_secs_f64() / central.as_secs_f64().max(1e-12),
            ));
        }
    }
    platform.shutdown();
    Ok(out)
}
