//! `rade study`: the thesis's chapter 7 as one command (issue 15).
//!
//! Experiments (`plan.rs` says what each runs): `scalability` (section 7.3, unbounded,
//! by agents in charge, by one delegator and alone), `tightest` (the proven tightest of
//! each small instance, the reference of every ratio), `bounded` (section 7.4, sweeps of
//! the bound with each backtracking method), `strategies` (every auction strategy),
//! `central` (section 7.5, the centralized model solved by pumpkin-solver beside rade's
//! tightest search) and `discsp` (section 7.6, one variable per virtual agent, AWCS).
//!
//! Every run is this binary started as a child (`exec.rs`); its row is appended to
//! `OUT/<experiment>.jsonl` as soon as it ends, so an interrupted study started again with
//! the same settings skips what is done (`OUT/study.json` records the settings; other
//! settings need `--fresh` or another `--out`). At the end, and with `--report-only` without
//! running anything, each experiment is written as CSV and JSON, the plots as SVG and PNG
//! (`plots.rs`) and a Markdown summary beside the thesis's reported results
//! (`summary.rs`).

/// A line on stderr that may find it closed (`rade study 2>&1 | head`): the study goes on
/// and writes its results; `eprintln!` would panic there.
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

pub mod exec;
pub mod plan;
pub mod plots;
pub mod summary;
pub mod thesis;

use std::collections::{BTreeSet, HashSet};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use indicatif::{ProgressBar, ProgressStyle};
use serde_json::{json, Value};

use exec::{Job, Row};
use plan::{Scope, EXPERIMENTS, RADE_DEFAULT, THESIS_DEFAULT};

/// `rade study`'s arguments.
#[derive(clap::Args, Debug)]
pub struct StudyArgs {
    /// Experiments to run (default: all): scalability, tightest, bounded, strategies,
    /// central, discsp. `bounded` runs `tightest` first when it is not done.
    #[arg(value_parser = EXPERIMENTS)]
    pub experiments: Vec<String>,
    /// A representative subset in a few minutes.
    #[arg(long)]
    pub quick: bool,
    /// The results folder.
    #[arg(long, default_value = "results")]
    pub out: PathBuf,
    /// Carrier-benchmark instance files or folders to study instead of the generated Cx-Py.
    #[arg(long)]
    pub instances: Vec<PathBuf>,
    /// The time limit of one search, rade's and the centralized solver's alike (default 60
    /// seconds, 10 with --quick).
    #[arg(long)]
    pub time_limit: Option<f64>,
    /// Forget the results under --out and start afresh.
    #[arg(long)]
    pub fresh: bool,
    /// Run nothing: write the CSV, JSON, plots and summary from the results under --out.
    #[arg(long)]
    pub report_only: bool,
    /// rade: the experiments above with rade's algorithm; thesis: the tightest, and the
    /// scalability and bounded sweeps again in the thesis's profile (`rade allocate
    /// --profile thesis`), into the same --out, so that the summary puts both side by side.
    #[arg(long, default_value = "rade", value_parser = ["rade", "thesis"])]
    pub profile: String,
}

/// Runs the study; the exit status is 0 when every run's allocation re-validated, 1 when
/// some did not, 2 when the study could not run.
pub fn run(args: StudyArgs) -> ExitCode {
    match study(args) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::FAILURE,
        Err(e) => {
            say!("rade study: {e}");
            ExitCode::from(2)
        }
    }
}

fn study(args: StudyArgs) -> Result<bool, String> {
    let out = args.out.clone();
    let time_limit = args
        .time_limit
        .unwrap_or(if args.quick { 10.0 } else { 60.0 });
    if !(time_limit.is_finite() && time_limit > 0.0 && time_limit <= 86_400.0) {
        return Err(format!(
            "--time-limit {time_limit}: expected seconds in (0, 86400]"
        ));
    }
    let given = if args.instances.is_empty() {
        None
    } else {
        Some(plan::load_given(&args.instances)?)
    };
    if args.fresh && out.exists() {
        for e in EXPERIMENTS {
            let _ = std::fs::remove_file(out.join(format!("{e}.jsonl")));
        }
        let _ = std::fs::remove_file(out.join("repeat.jsonl"));
        let _ = std::fs::remove_file(out.join("study.json"));
    }
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let mut settings = json!({
        "quick": args.quick,
        "time_limit": time_limit,
        "instances": given.as_ref().map(|g| g.iter().map(|i| i.file.display().to_string()).collect::<Vec<_>>()),
    });
    let manifest = out.join("study.json");
    match std::fs::read_to_string(&manifest) {
        Ok(text) => {
            let old: Value = serde_json::from_str(&text)
                .map_err(|e| format!("{}: not the study's settings: {e}", manifest.display()))?;
            if args.report_only {
                // The summary describes the results as they were made, not this command's
                // defaults.
                settings = old;
            } else if old != settings {
                return Err(format!(
                    "{} holds results made with other settings ({old}); now {settings}: \
                     add --fresh to start again, or choose another --out",
                    out.display()
                ));
            }
        }
        // Only a missing manifest is written: an unreadable one is not silently replaced,
        // and a report of results no manifest describes is refused.
        Err(e) if e.kind() == std::io::ErrorKind::NotFound && !args.report_only => {
            std::fs::write(&manifest, format!("{settings:#}\n"))
                .map_err(|e| format!("{}: {e}", manifest.display()))?
        }
        Err(e) => return Err(format!("{}: {e}", manifest.display())),
    }
    let scope = Scope {
        quick: args.quick,
        time_limit,
        given,
        instances_dir: out.join("instances"),
    };
    let mut wanted: BTreeSet<&str> = if args.experiments.is_empty() {
        if args.profile == "thesis" {
            THESIS_DEFAULT.iter().copied().collect()
        } else {
            RADE_DEFAULT.iter().copied().collect()
        }
    } else {
        args.experiments.iter().map(String::as_str).collect()
    };
    if wanted.contains("bounded") || wanted.contains("thesis-bounded") {
        wanted.insert("tightest");
    }
    if !args.report_only {
        let binary = exec::rade_binary();
        let mut sample: Vec<Job> = Vec::new();
        for e in EXPERIMENTS.iter().filter(|e| wanted.contains(*e)) {
            let jobs = match *e {
                "scalability" => scope.scalability()?,
                "tightest" => scope.tightest()?,
                "bounded" => scope.bounded(&read_rows(&out, "tightest"))?,
                "strategies" => scope.strategies()?,
                "central" => scope.central()?,
                "thesis-scalability" => scope.thesis_scalability()?,
                "thesis-bounded" => scope.thesis_bounded(&read_rows(&out, "tightest"))?,
                _ => scope.discsp()?,
            };
            run_jobs(&binary, &out, e, &jobs)?;
            // Some runs of each allocating experiment are run again for the determinism
            // check: spread over the experiment, so small and large instances alike.
            if matches!(
                *e,
                "scalability" | "bounded" | "strategies" | "thesis-scalability" | "thesis-bounded"
            ) {
                // Of the bounded sweeps, the hardest points: at and just below the tightest.
                let pool: Vec<&Job> = jobs
                    .iter()
                    .filter(|j| {
                        !e.ends_with("bounded")
                            || j.meta
                                .get("compactness")
                                .and_then(Value::as_f64)
                                .is_some_and(|c| (99.0..=100.0).contains(&c))
                    })
                    .collect();
                let step = (pool.len() / 4).max(1);
                sample.extend(
                    pool.iter()
                        .skip(step / 2)
                        .step_by(step)
                        .take(4)
                        .map(|j| (*j).clone()),
                );
            }
        }
        repeat(&binary, &out, &sample)?;
    }
    let mut all_valid = true;
    let mut results = summary::Results::default();
    let repeats = read_rows(&out, "repeat");
    all_valid &= repeats.iter().all(|r| r.get("same") == Some(&json!(true)));
    results.insert("repeat", repeats);
    let mut instances = std::collections::HashMap::new();
    for e in EXPERIMENTS {
        let rows = read_rows(&out, e);
        if rows.is_empty() {
            continue;
        }
        if args.report_only {
            // Rows read back are not trusted: every line must be one, and each is
            // re-validated as it was made.
            let file = out.join(format!("{e}.jsonl"));
            let text = std::fs::read_to_string(&file).unwrap_or_default();
            for (i, line) in text
                .lines()
                .enumerate()
                .filter(|(_, l)| !l.trim().is_empty())
            {
                if !matches!(serde_json::from_str::<Value>(line), Ok(Value::Object(_))) {
                    return Err(format!("{}: line {}: not a row", file.display(), i + 1));
                }
            }
            for (i, r) in rows.iter().enumerate() {
                exec::revalidate(r, &mut instances).map_err(|why| {
                    format!(
                        "{}: row {} ({}): {why}",
                        out.join(format!("{e}.jsonl")).display(),
                        i + 1,
                        r.get("key").and_then(Value::as_str).unwrap_or("no key")
                    )
                })?;
            }
        }
        all_valid &= rows.iter().all(|r| r.get("valid") != Some(&json!(false)));
        write_tables(&out, e, &rows)?;
        results.insert(e, rows);
    }
    let contradictions = results.contradictions();
    for c in &contradictions {
        say!("rade study: {c}");
    }
    all_valid &= contradictions.is_empty();
    let plots = plots::draw_all(&out.join("plots"), &results)?;
    let text = summary::markdown(&results, &plots, &settings);
    let path = out.join("summary.md");
    std::fs::write(&path, text).map_err(|e| format!("{}: {e}", path.display()))?;
    say!(
        "rade study: {} and {} plots under {}",
        path.display(),
        plots.len(),
        out.join("plots").display()
    );
    if !all_valid {
        say!("rade study: the results fail their checks (see the summary)");
    }
    Ok(all_valid)
}

/// The rows of an experiment already under `out` (a line cut short by an interruption is
/// skipped).
pub fn read_rows(out: &Path, experiment: &str) -> Vec<Row> {
    let Ok(text) = std::fs::read_to_string(out.join(format!("{experiment}.jsonl"))) else {
        return Vec::new();
    };
    text.lines()
        .filter_map(|l| serde_json::from_str::<Value>(l).ok())
        .filter_map(|v| match v {
            Value::Object(m) => Some(m),
            _ => None,
        })
        .collect()
}

/// Rewrites a results file without its lines that are not rows (the last line of a run
/// that was interrupted while writing it), saying how many, so that appended rows start on
/// a line of their own and `--report-only` can refuse any line that is not a row.
fn drop_broken_lines(path: &Path) -> Result<(), String> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return Ok(());
    };
    let row = |l: &str| matches!(serde_json::from_str::<Value>(l), Ok(Value::Object(_)));
    let kept: Vec<&str> = text.lines().filter(|l| row(l)).collect();
    let dropped = text.lines().filter(|l| !l.trim().is_empty()).count() - kept.len();
    if dropped > 0 {
        say!(
            "rade study: {}: dropped {dropped} line(s) that are not rows (an interrupted run)",
            path.display()
        );
        let body: String = kept.iter().map(|l| format!("{l}\n")).collect();
        std::fs::write(path, body).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    Ok(())
}

/// Runs the jobs of one experiment not done yet, appending each row as it ends.
fn run_jobs(binary: &Path, out: &Path, experiment: &str, jobs: &[Job]) -> Result<(), String> {
    let done: HashSet<String> = read_rows(out, experiment)
        .iter()
        .filter(|r| {
            !r.get("status")
                .and_then(Value::as_str)
                .is_some_and(|s| s.starts_with("error"))
        })
        .filter_map(|r| r.get("key").and_then(Value::as_str).map(str::to_string))
        .collect();
    let todo: Vec<&Job> = jobs.iter().filter(|j| !done.contains(&j.key)).collect();
    let path = out.join(format!("{experiment}.jsonl"));
    drop_broken_lines(&path)?;
    say!(
        "rade study: {experiment}: {} runs, {} done before, {} to run",
        jobs.len(),
        jobs.len() - todo.len(),
        todo.len()
    );
    if todo.is_empty() {
        return Ok(());
    }
    let mut file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&path)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    let bar = ProgressBar::new(todo.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("{prefix:>12} [{bar:30}] {pos}/{len} {elapsed}<{eta} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.set_prefix(experiment.to_string());
    for job in todo {
        bar.set_message(job.key.clone());
        let row = exec::run(binary, job);
        if row.get("valid") == Some(&json!(false)) {
            bar.println(format!(
                "{experiment} {}: the allocation does not re-validate: {}",
                job.key,
                row.get("invalid").cloned().unwrap_or_default()
            ));
        }
        writeln!(file, "{}", Value::Object(row)).map_err(|e| format!("{}: {e}", path.display()))?;
        file.flush()
            .map_err(|e| format!("{}: {e}", path.display()))?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    Ok(())
}

/// The fields a repeated run must reproduce exactly: the allocation itself (every node's
/// platform and times, as the row keeps them) and the counts.
const REPRODUCED: [&str; 13] = [
    "allocated",
    "schedule",
    "expected_execution_time",
    "messages_total",
    "messages_auction",
    "messages_delegation",
    "messages_constraint",
    "messages_lookup",
    "messages_local",
    "local_csp_invocations",
    "awcs_invocations",
    "tries",
    "auctions",
];

/// Runs each sampled job again and records, in `repeat.jsonl`, whether its counts are the
/// same as the first time.
fn repeat(binary: &Path, out: &Path, sample: &[Job]) -> Result<(), String> {
    let done: HashSet<String> = read_rows(out, "repeat")
        .iter()
        .filter_map(|r| r.get("key").and_then(Value::as_str).map(str::to_string))
        .collect();
    let path = out.join("repeat.jsonl");
    let mut file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&path)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    let todo: Vec<&Job> = sample
        .iter()
        .filter(|j| !done.contains(&format!("{}/{}", j.experiment, j.key)))
        .collect();
    say!("rade study: repeat: {} runs again", todo.len());
    // Each experiment's first rows, read once.
    let mut firsts: std::collections::HashMap<&str, Vec<Row>> = std::collections::HashMap::new();
    for job in todo {
        let first = firsts
            .entry(job.experiment)
            .or_insert_with(|| read_rows(out, job.experiment))
            .iter()
            .find(|r| r.get("key").and_then(Value::as_str) == Some(job.key.as_str()))
            .cloned();
        let Some(first) = first else { continue };
        if first.get("status").and_then(Value::as_str) != Some("ok") {
            continue; // a run stopped by its time limit is not expected to repeat
        }
        let again = exec::run(binary, job);
        let differences: Vec<String> = REPRODUCED
            .iter()
            .filter(|k| first.get(**k) != again.get(**k))
            .map(|k| {
                format!(
                    "{k}: {} then {}",
                    first.get(*k).cloned().unwrap_or_default(),
                    again.get(*k).cloned().unwrap_or_default()
                )
            })
            .collect();
        if !differences.is_empty() {
            say!(
                "rade study: {} {} run again differs: {}",
                job.experiment,
                job.key,
                differences.join("; ")
            );
        }
        let row = json!({
            "key": format!("{}/{}", job.experiment, job.key),
            "experiment": job.experiment,
            "same": differences.is_empty(),
            "differences": differences.join("; "),
        });
        writeln!(file, "{row}").map_err(|e| format!("{}: {e}", path.display()))?;
    }
    Ok(())
}

/// Columns first in every table, in this order; the rest follow alphabetically.
const FIRST: [&str; 12] = [
    "key",
    "instance",
    "x",
    "y",
    "mode",
    "solver",
    "strategy",
    "backtracking",
    "bound",
    "compactness",
    "status",
    "expected_execution_time",
];

/// Writes `<experiment>.csv` and `<experiment>.json`.
fn write_tables(out: &Path, experiment: &str, rows: &[Row]) -> Result<(), String> {
    let mut columns: Vec<String> = FIRST
        .iter()
        .filter(|c| rows.iter().any(|r| r.contains_key(**c)))
        .map(|c| c.to_string())
        .collect();
    let rest: BTreeSet<&String> = rows
        .iter()
        .flat_map(|r| r.keys())
        .filter(|k| !FIRST.contains(&k.as_str()))
        .collect();
    columns.extend(rest.into_iter().cloned());
    let mut csv = columns.join(",") + "\n";
    for r in rows {
        let cells: Vec<String> = columns
            .iter()
            .map(|c| match r.get(c) {
                None | Some(Value::Null) => String::new(),
                Some(Value::String(s)) => csv_cell(s),
                Some(v) => csv_cell(&v.to_string()),
            })
            .collect();
        csv += &cells.join(",");
        csv += "\n";
    }
    let p = out.join(format!("{experiment}.csv"));
    std::fs::write(&p, csv).map_err(|e| format!("{}: {e}", p.display()))?;
    let p = out.join(format!("{experiment}.json"));
    let v = Value::Array(rows.iter().cloned().map(Value::Object).collect());
    std::fs::write(&p, format!("{v:#}\n")).map_err(|e| format!("{}: {e}", p.display()))?;
    Ok(())
}

fn csv_cell(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}
