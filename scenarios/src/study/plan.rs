//! What each experiment of the study runs: the instances, the settings and the `rade`
//! command line of every run, for the whole study and for `--quick`.
//!
//! The settings follow the thesis's chapter 7 where it names them: the marginal-cost
//! auction strategy with candidates tried in bid order; chronological backtracking for the
//! unbounded runs (section 7.3, where it is never used); chronological backtracking,
//! backjumping and Search Upwards/Downwards side by side for the bounded sweeps (7.4).

use std::path::{Path, PathBuf};
use std::time::Duration;

use rade_platforms::carrier::{canonical, Instance};
use serde_json::{json, Map, Value};

use super::exec::{Job, Row};

/// An instance of the study: its label, its file, its size.
#[derive(Debug, Clone)]
pub struct Inst {
    pub label: String,
    pub file: PathBuf,
    pub x: usize,
    pub y: usize,
}

/// What the study runs on and how long a run may take.
#[derive(Debug, Clone)]
pub struct Scope {
    pub quick: bool,
    /// The time limit of one search (rade's and the centralized solver's alike).
    pub time_limit: f64,
    /// The user's instances (`--instances`), or `None` for the generated Cx-Py.
    pub given: Option<Vec<Inst>>,
    /// Where generated instances are written.
    pub instances_dir: PathBuf,
}

/// Experiments in the order they run (the bounded sweep needs the tightest first). The
/// last two are the scalability and bounded sweeps in the thesis's profile (`rade study
/// --profile thesis`).
pub const EXPERIMENTS: [&str; 8] = [
    "scalability",
    "tightest",
    "bounded",
    "strategies",
    "central",
    "discsp",
    "thesis-scalability",
    "thesis-bounded",
];

/// The experiments `rade study` runs by default (every one but the thesis profile's), and
/// with `--profile thesis`.
pub const RADE_DEFAULT: &[&str] = EXPERIMENTS.split_at(6).0;
pub const THESIS_DEFAULT: [&str; 3] = ["tightest", "thesis-scalability", "thesis-bounded"];

/// `job` in the thesis's profile (`--profile thesis`, which fixes the strategy, the order
/// of candidates, the pruning, the publication and the DisCSP check), as `experiment`.
fn in_thesis_profile(mut job: Job, experiment: &'static str) -> Job {
    let mut args = Vec::with_capacity(job.args.len() + 2);
    let mut it = job.args.into_iter();
    while let Some(a) = it.next() {
        if a == "--strategy" || a == "--order" {
            it.next();
            continue;
        }
        args.push(a);
    }
    args.extend([s("--profile"), s("thesis")]);
    job.args = args;
    job.experiment = experiment;
    job.meta.insert("profile".into(), json!("thesis"));
    job
}

/// The auction strategies `rade allocate --strategy` offers.
pub const STRATEGIES: [&str; 5] = [
    "portfolio",
    "lookahead",
    "makespan",
    "earliest-finish",
    "marginal-cost",
];

/// The backtracking methods side by side in the bounded sweeps.
pub const BACKTRACKING: [&str; 3] = ["chronological", "backjumping", "search-up-down"];

/// Loads the instances of `--instances` (files, or folders of `.json` files); every file
/// must be a carrier-benchmark/1 instance.
pub fn load_given(paths: &[PathBuf]) -> Result<Vec<Inst>, String> {
    let mut files = Vec::new();
    for p in paths {
        if p.is_dir() {
            let mut inside: Vec<PathBuf> = std::fs::read_dir(p)
                .map_err(|e| format!("{}: cannot read the folder: {e}", p.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.extension().is_some_and(|x| x == "json"))
                .collect();
            inside.sort();
            if inside.is_empty() {
                return Err(format!("{}: no .json instance files", p.display()));
            }
            files.extend(inside);
        } else {
            files.push(p.clone());
        }
    }
    let mut out: Vec<Inst> = Vec::new();
    for f in files {
        let text = std::fs::read_to_string(&f)
            .map_err(|e| format!("{}: cannot read: {e}", f.display()))?;
        let inst = Instance::from_json(&text).map_err(|e| format!("{}: {e}", f.display()))?;
        let mut label = inst.name.clone();
        if label.is_empty() || out.iter().any(|i| i.label == label) {
            label = f
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
        }
        if out.iter().any(|i| i.label == label) {
            return Err(format!(
                "{}: a second instance named {label:?}",
                f.display()
            ));
        }
        out.push(Inst {
            label,
            file: std::fs::canonicalize(&f).unwrap_or(f),
            x: inst.patterns.len(),
            y: inst.platforms.len(),
        });
    }
    Ok(out)
}

/// The canonical instance Cx-Py, written under `dir` (once).
pub fn generated(dir: &Path, x: usize, y: usize) -> Result<Inst, String> {
    let label = format!("C{x}-P{y}");
    let file = dir.join(format!("{label}.json"));
    if !file.exists() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        std::fs::write(&file, canonical(x, y).to_json())
            .map_err(|e| format!("{}: {e}", file.display()))?;
    }
    Ok(Inst { label, file, x, y })
}

fn meta(pairs: &[(&str, Value)]) -> Map<String, Value> {
    pairs
        .iter()
        .map(|(k, v)| ((*k).to_string(), v.clone()))
        .collect()
}

fn s(x: impl ToString) -> String {
    x.to_string()
}

impl Scope {
    fn limit(&self) -> String {
        format!("{}", self.time_limit)
    }

    fn deadline(&self) -> Duration {
        Duration::from_secs_f64(self.time_limit * 2.0 + 30.0)
    }

    /// The small instances of the bounded sweeps, the tightest and the baselines: Cx-Py
    /// with x, y <= 4 (a subset with `--quick`), or the user's.
    pub fn small(&self) -> Result<Vec<Inst>, String> {
        if let Some(g) = &self.given {
            return Ok(g.clone());
        }
        let pairs: Vec<(usize, usize)> = if self.quick {
            vec![(1, 1), (1, 2), (1, 3), (1, 4), (2, 2), (2, 3)]
        } else {
            (1..=4).flat_map(|x| (1..=4).map(move |y| (x, y))).collect()
        };
        pairs
            .into_iter()
            .map(|(x, y)| generated(&self.instances_dir, x, y))
            .collect()
    }

    /// Section 7.3: Cx-Py for x = 1..100 and a sparse sweep to 1000, y = 2..4.
    pub fn scalability(&self) -> Result<Vec<Job>, String> {
        self.scalability_jobs(None)
    }

    /// The scalability runs, for the sizes `only` if given.
    fn scalability_jobs(&self, only: Option<&[usize]>) -> Result<Vec<Job>, String> {
        let mut runs: Vec<(Inst, &'static str)> = Vec::new();
        let modes_all = ["in-charge", "delegator", "alone"];
        if let Some(g) = &self.given {
            for i in g {
                for m in modes_all {
                    runs.push((i.clone(), m));
                }
            }
        } else {
            let xs: Vec<usize> = match only {
                Some(xs) => xs.to_vec(),
                None if self.quick => vec![1, 2, 4, 8, 16, 32],
                None => (1..=100).collect(),
            };
            for y in 2..=4 {
                for &x in &xs {
                    for m in modes_all {
                        runs.push((generated(&self.instances_dir, x, y)?, m));
                    }
                }
                if !self.quick && only.is_none() {
                    for x in [150, 200, 300, 500, 1000] {
                        let modes: &[&str] = if x <= 300 {
                            &["in-charge", "alone"]
                        } else {
                            &["alone"]
                        };
                        for &m in modes {
                            runs.push((generated(&self.instances_dir, x, y)?, m));
                        }
                    }
                }
            }
        }
        Ok(runs
            .into_iter()
            .map(|(i, mode)| {
                let mut args = vec![
                    s("allocate"),
                    s("--json"),
                    s("--instance"),
                    i.file.display().to_string(),
                    s("--strategy"),
                    s("marginal-cost"),
                    s("--backtracking"),
                    s("chronological"),
                    s("--improve"),
                    s("0"),
                    s("--time-limit"),
                    // Unbounded runs never backtrack; the limit only guards a hang.
                    format!("{}", self.time_limit.max(300.0)),
                ];
                match mode {
                    "delegator" => args.extend([s("--search"), s("delegator")]),
                    "alone" => args.push(s("--central")),
                    _ => {}
                }
                Job {
                    experiment: "scalability",
                    key: format!("{}/{mode}", i.label),
                    args,
                    instance: Some(i.file.clone()),
                    meta: meta(&[
                        ("instance", json!(i.label)),
                        ("x", json!(i.x)),
                        ("y", json!(i.y)),
                        ("nodes", json!(12 * i.x + 1)),
                        ("mode", json!(mode)),
                    ]),
                    deadline: Duration::from_secs(900),
                }
            })
            .collect())
    }

    /// Section 7.3 in the thesis's profile: the small end of the scalability sweep (the
    /// DisCSP check by AWCS after every step enumerates time points' values, so the large
    /// instances are out of its reach; the summary says so).
    pub fn thesis_scalability(&self) -> Result<Vec<Job>, String> {
        let xs: &[usize] = if self.quick {
            &[1, 2, 4]
        } else {
            &[1, 2, 3, 4, 5, 10, 20]
        };
        let keep = |j: &Job| {
            self.given.is_some()
                || j.meta
                    .get("x")
                    .and_then(Value::as_u64)
                    .is_some_and(|x| xs.contains(&(x as usize)))
        };
        let limit = format!("{}", self.time_limit);
        Ok(self
            .scalability_jobs(if self.given.is_some() { None } else { Some(xs) })?
            .into_iter()
            .filter(keep)
            .map(|mut j| {
                // The same limit as every bounded run: AWCS may not finish.
                if let Some(i) = j.args.iter().position(|a| a == "--time-limit") {
                    j.args[i + 1] = limit.clone();
                }
                j.deadline = self.deadline();
                in_thesis_profile(j, "thesis-scalability")
            })
            .collect())
    }

    /// Section 7.4 in the thesis's profile: the bounded sweep's runs, each backtracking
    /// method, with the thesis's algorithm.
    pub fn thesis_bounded(&self, tightest: &[Row]) -> Result<Vec<Job>, String> {
        Ok(self
            .bounded(tightest)?
            .into_iter()
            .map(|j| in_thesis_profile(j, "thesis-bounded"))
            .collect())
    }

    /// The tightest allocation of each small instance, proven (alone, as fast as rade
    /// finds it): the reference of the bounded sweeps' compactness and of every ratio.
    pub fn tightest(&self) -> Result<Vec<Job>, String> {
        Ok(self
            .small()?
            .into_iter()
            .map(|i| Job {
                experiment: "tightest",
                key: i.label.clone(),
                args: vec![
                    s("allocate"),
                    s("--json"),
                    s("--instance"),
                    i.file.display().to_string(),
                    s("--tightest"),
                    s("--central"),
                    s("--time-limit"),
                    self.limit(),
                ],
                instance: Some(i.file.clone()),
                meta: meta(&[
                    ("instance", json!(i.label)),
                    ("x", json!(i.x)),
                    ("y", json!(i.y)),
                    ("mode", json!("alone")),
                ]),
                deadline: self.deadline(),
            })
            .collect())
    }

    /// The compactness points of a sweep, in percent of the tightest (99 stands for one
    /// step below the tightest, where the search works hardest).
    pub fn compactness(&self) -> Vec<u32> {
        if self.quick {
            vec![80, 90, 99, 100, 110, 130, 200]
        } else {
            vec![
                50, 60, 70, 80, 85, 90, 92, 94, 96, 98, 99, 100, 101, 102, 104, 106, 108, 110, 115,
                120, 130, 140, 150, 175, 200,
            ]
        }
    }

    /// Section 7.4: every small instance under bounds from well below to well above its
    /// tightest, by agents, each backtracking method.
    pub fn bounded(&self, tightest: &[Row]) -> Result<Vec<Job>, String> {
        let limit = if self.quick {
            self.time_limit.min(5.0)
        } else {
            self.time_limit.min(20.0)
        };
        let mut jobs = Vec::new();
        for i in self.small()? {
            let Some(t) = tightest
                .iter()
                .find(|r| r.get("instance") == Some(&json!(i.label)))
                .and_then(|r| r.get("expected_execution_time"))
                .and_then(Value::as_i64)
            else {
                continue;
            };
            let mut bounds: Vec<i64> = self
                .compactness()
                .into_iter()
                .map(|c| {
                    if c == 99 {
                        t - 1
                    } else {
                        (t as f64 * f64::from(c) / 100.0).round() as i64
                    }
                })
                .collect();
            bounds.sort_unstable();
            bounds.dedup();
            for b in bounds {
                for bt in BACKTRACKING {
                    jobs.push(Job {
                        experiment: "bounded",
                        key: format!("{}/{b}/{bt}", i.label),
                        args: vec![
                            s("allocate"),
                            s("--json"),
                            s("--instance"),
                            i.file.display().to_string(),
                            s("--bound"),
                            s(b),
                            s("--strategy"),
                            s("marginal-cost"),
                            s("--order"),
                            s("bids"),
                            s("--backtracking"),
                            s(bt),
                            s("--time-limit"),
                            format!("{limit}"),
                        ],
                        instance: Some(i.file.clone()),
                        meta: meta(&[
                            ("instance", json!(i.label)),
                            ("x", json!(i.x)),
                            ("y", json!(i.y)),
                            ("bound", json!(b)),
                            ("tightest", json!(t)),
                            (
                                "compactness",
                                json!((b as f64 / t as f64 * 1000.0).round() / 10.0),
                            ),
                            ("backtracking", json!(bt)),
                            ("mode", json!("in-charge")),
                        ]),
                        deadline: Duration::from_secs_f64(limit * 2.0 + 30.0),
                    });
                }
            }
        }
        Ok(jobs)
    }

    /// Every auction strategy on every instance, unbounded, by agents.
    pub fn strategies(&self) -> Result<Vec<Job>, String> {
        let mut insts = self.small()?;
        if self.given.is_none() {
            let extra: &[usize] = if self.quick { &[10] } else { &[10, 20, 50] };
            for &x in extra {
                insts.push(generated(&self.instances_dir, x, 4)?);
            }
        }
        let mut jobs = Vec::new();
        for i in insts {
            for st in STRATEGIES {
                jobs.push(Job {
                    experiment: "strategies",
                    key: format!("{}/{st}", i.label),
                    args: vec![
                        s("allocate"),
                        s("--json"),
                        s("--instance"),
                        i.file.display().to_string(),
                        s("--strategy"),
                        s(st),
                        s("--improve"),
                        s("0"),
                        s("--time-limit"),
                        self.limit(),
                    ],
                    instance: Some(i.file.clone()),
                    meta: meta(&[
                        ("instance", json!(i.label)),
                        ("x", json!(i.x)),
                        ("y", json!(i.y)),
                        ("strategy", json!(st)),
                        ("mode", json!("in-charge")),
                    ]),
                    deadline: self.deadline(),
                });
            }
        }
        Ok(jobs)
    }

    /// Section 7.5: the centralized model solved by pumpkin-solver, beside rade's tightest
    /// search by agents (rade's alone is the tightest experiment), the same time limit.
    pub fn central(&self) -> Result<Vec<Job>, String> {
        let mut jobs = Vec::new();
        for i in self.small()? {
            let base = meta(&[
                ("instance", json!(i.label)),
                ("x", json!(i.x)),
                ("y", json!(i.y)),
            ]);
            let mut m = base.clone();
            m.insert("solver".into(), json!("pumpkin"));
            jobs.push(Job {
                experiment: "central",
                key: format!("{}/pumpkin", i.label),
                args: vec![
                    s("baseline"),
                    s("csp"),
                    s("--json"),
                    s("--instance"),
                    i.file.display().to_string(),
                    s("--time-limit"),
                    self.limit(),
                ],
                instance: Some(i.file.clone()),
                meta: m,
                deadline: self.deadline(),
            });
            let mut m = base;
            m.insert("solver".into(), json!("rade by agents"));
            jobs.push(Job {
                experiment: "central",
                key: format!("{}/agents", i.label),
                args: vec![
                    s("allocate"),
                    s("--json"),
                    s("--instance"),
                    i.file.display().to_string(),
                    s("--tightest"),
                    s("--time-limit"),
                    self.limit(),
                ],
                instance: Some(i.file.clone()),
                meta: m,
                deadline: self.deadline(),
            });
        }
        Ok(jobs)
    }

    /// Section 7.6: B1..B3 x P1..P4 as one variable per virtual agent, solved by AWCS at
    /// the tightest bound. Each case is written as an instance file, so that AWCS's
    /// solution is re-validated by the benchmark's rules like every other row.
    pub fn discsp(&self) -> Result<Vec<Job>, String> {
        // --quick: the cases that finish in seconds even in a debug build.
        let (cases, budget): (Vec<(usize, usize)>, u64) = if self.quick {
            (
                vec![(1, 1), (1, 2), (1, 3), (1, 4), (2, 1), (2, 2)],
                300_000,
            )
        } else {
            (
                (1..=3).flat_map(|b| (1..=4).map(move |p| (b, p))).collect(),
                2_000_000,
            )
        };
        let mut jobs = Vec::new();
        for (b, p) in cases {
            let file = self.instances_dir.join(format!("B{b}-P{p}.json"));
            if !file.exists() {
                std::fs::create_dir_all(&self.instances_dir)
                    .map_err(|e| format!("{}: {e}", self.instances_dir.display()))?;
                std::fs::write(&file, crate::baseline::discsp::case(b, p).to_json())
                    .map_err(|e| format!("{}: {e}", file.display()))?;
            }
            jobs.push(Job {
                experiment: "discsp",
                key: format!("B{b}-P{p}"),
                args: vec![
                    s("baseline"),
                    s("discsp"),
                    s("--json"),
                    s("--boxes"),
                    s(b),
                    s("--platforms"),
                    s(p),
                    s("--bound"),
                    s("tightest"),
                    s("--budget"),
                    s(budget),
                ],
                instance: Some(file),
                meta: meta(&[
                    ("instance", json!(format!("B{b}-P{p}"))),
                    ("boxes", json!(b)),
                    ("y", json!(p)),
                    ("budget", json!(budget)),
                ]),
                deadline: Duration::from_secs(if self.quick { 120 } else { 600 }),
            });
        }
        Ok(jobs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_thesis_profiles_runs_are_the_same_runs_with_the_profile() {
        let dir = std::env::temp_dir().join(format!("rade-plan-{}", std::process::id()));
        let scope = Scope {
            quick: true,
            time_limit: 5.0,
            given: None,
            instances_dir: dir.clone(),
        };
        let tight = |label: &str, t: i64| {
            let mut r = Row::new();
            r.insert("instance".into(), json!(label));
            r.insert("expected_execution_time".into(), json!(t));
            r
        };
        let rows = vec![tight("C1-P2", 146), tight("C2-P3", 181)];
        let rade = scope.bounded(&rows).expect("jobs");
        let thesis = scope.thesis_bounded(&rows).expect("jobs");
        assert_eq!(rade.len(), thesis.len());
        for (a, b) in rade.iter().zip(&thesis) {
            assert_eq!(
                (a.key.as_str(), b.experiment),
                (b.key.as_str(), "thesis-bounded")
            );
            // The profile fixes the strategy and the order: they are not passed.
            assert!(
                b.args.ends_with(&[s("--profile"), s("thesis")]),
                "{:?}",
                b.args
            );
            assert!(!b.args.iter().any(|x| x == "--strategy" || x == "--order"));
            let kept: Vec<&String> = a
                .args
                .iter()
                .filter(|x| {
                    !["--strategy", "--order", "marginal-cost", "bids"].contains(&x.as_str())
                })
                .collect();
            assert_eq!(kept, b.args[..b.args.len() - 2].iter().collect::<Vec<_>>());
            assert_eq!(b.meta.get("profile"), Some(&json!("thesis")));
        }
        let scal = scope.thesis_scalability().expect("jobs");
        assert!(!scal.is_empty());
        assert!(scal.iter().all(|j| j.experiment == "thesis-scalability"
            && j.meta
                .get("x")
                .and_then(Value::as_u64)
                .is_some_and(|x| x <= 4)));
        let _ = std::fs::remove_dir_all(dir);
    }
}
