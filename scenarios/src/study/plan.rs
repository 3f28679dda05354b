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

/// Experiments in the order they run (the bounded sweep needs the tightest first).
pub const EXPERIMENTS: [&str; 6] = [
    "scalability",
    "tightest",
    "bounded",
    "strategies",
    "central",
    "discsp",
];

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
        let mut runs: Vec<(Inst, &'static str)> = Vec::new();
        let modes_all = ["in-charge", "delegator", "alone"];
        if let Some(g) = &self.given {
            for i in g {
                for m in modes_all {
                    runs.push((i.clone(), m));
                }
            }
        } else {
            let xs: Vec<usize> = if self.quick {
                vec![1, 2, 4, 8, 16, 32]
            } else {
                (1..=100).collect()
            };
            for y in 2..=4 {
                for &x in &xs {
                    for m in modes_all {
                        runs.push((generated(&self.instances_dir, x, y)?, m));
                    }
                }
                if !self.quick {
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
    /// the tightest bound.
    pub fn discsp(&self) -> Vec<Job> {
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
                instance: None,
                meta: meta(&[
                    ("instance", json!(format!("B{b}-P{p}"))),
                    ("boxes", json!(b)),
                    ("y", json!(p)),
                    ("budget", json!(budget)),
                ]),
                deadline: Duration::from_secs(if self.quick { 120 } else { 600 }),
            });
        }
        jobs
    }
}
