//! `rade bench load` (issue 24): how loading a scenario and checking a report of it grow
//! with its size. Each size is a synthetic victim search: `platforms` UAVs spread over a
//! 10 km square, every one able to scan and fly, and a TST of `leaves` scans of ten
//! sections under one `concurrent` node. The load is [`Scenario::load`] from the file's
//! text (JSON, the TST's parse, the numbers, the ids and the durations check); the check is
//! [`crate::report_check::check_scenario_executed`] on a completed report in which leaf `i`
//! is done by platform `i % platforms`, each platform's scans one after the other from
//! where the last one ended, so the report is valid and every rule runs on every record.

use std::fmt::Write;
use std::time::Instant;

use rade_platforms::scenario::{Loaded, Scenario};
use rade_tst::{Node, PlatformModel};

/// The places scans go to.
const SECTIONS: usize = 10;

/// The scenario file of one size.
pub fn scenario_text(leaves: usize, platforms: usize) -> String {
    let places: serde_json::Map<String, serde_json::Value> = (0..SECTIONS)
        .map(|k| {
            let at = [(k % 5) as f64 * 2000.0, (k / 5) as f64 * 5000.0];
            (
                format!("Section{k}"),
                serde_json::json!({ "at": at, "size": 40000 }),
            )
        })
        .collect();
    let uavs: Vec<serde_json::Value> = (0..platforms)
        .map(|p| {
            serde_json::json!({
                "id": format!("U{p}"),
                "start": [(p * 37 % 10_000) as f64, (p * 91 % 10_000) as f64],
                "attributes": { "max_speed": 10 + p % 5, "coverage": 40 },
                "capabilities": ["coordinate", "scan", "flyto"],
            })
        })
        .collect();
    let mut tst = String::from("root(TS0, TE0) = with ");
    let vars: Vec<String> = (0..leaves).map(|i| format!("S{i}, E{i}")).collect();
    tst.push_str(&vars.join(", "));
    tst.push_str(" concurrent\n");
    let scans: Vec<String> = (0..leaves)
        .map(|i| {
            format!(
                "  s{i}(S{i}, E{i}) = scan(S{i}, E{i}, V{i}, Section{})",
                i % SECTIONS
            )
        })
        .collect();
    tst.push_str(&scans.join(";\n"));
    let order: Vec<String> = (0..leaves)
        .map(|i| format!("TS0 <= S{i} and E{i} <= TE0"))
        .collect();
    tst.push_str("\nwhere ");
    tst.push_str(&order.join(" and "));
    serde_json::json!({
        "format": "rade-scenario/1",
        "name": format!("load-{leaves}-{platforms}"),
        "places": places,
        "platforms": uavs,
        "capabilities": {
            "scan": { "params": ["TS", "TE", "Speed", "Area"],
                      "duration": "travel(Area) + size(Area) / (coverage * max_speed)",
                      "ends_at": "Area" },
            "flyto": { "params": ["TS", "TE", "Speed", "Dest"],
                       "duration": "travel(Dest)", "ends_at": "Dest" },
        },
        "tst": tst,
    })
    .to_string()
}

/// A valid completed report of `loaded` (see the module doc).
pub fn report(loaded: &Loaded) -> serde_json::Value {
    let leaves: Vec<&Node> = loaded
        .tst
        .walk()
        .into_iter()
        .filter(|n| n.is_leaf())
        .collect();
    let platforms = loaded.platforms();
    let mut free = vec![0i64; platforms];
    let mut last: Vec<Option<&Node>> = vec![None; platforms];
    let mut executed = Vec::with_capacity(leaves.len());
    for (i, n) in leaves.iter().enumerate() {
        let p = i % platforms;
        let d = match last[p] {
            Some(prev) => loaded.duration_after(p, prev, n),
            None => Some(loaded.duration(p, &[], n)),
        }
        .expect("every scan ends at a named place");
        let (start, end) = (free[p], free[p] + d);
        free[p] = end;
        last[p] = Some(n);
        executed.push(serde_json::json!({
            "node": n.name, "action": "scan", "platform": loaded.name(p), "repair": 0,
            "status": "done", "actual_start": start, "actual_end": end,
        }));
    }
    serde_json::json!({
        "mission": "completed",
        "actual_makespan": free.iter().max(),
        "executed": executed,
        "repairs": [],
    })
}

/// One size measured: the file's length, the load's and the check's seconds.
#[derive(Debug, Clone, Copy)]
pub struct Row {
    pub leaves: usize,
    pub platforms: usize,
    pub bytes: usize,
    pub load: f64,
    pub check: f64,
}

/// Measures one size; `Err` if the scenario does not load or its report is refused (a
/// benchmark of a failing path would measure nothing).
pub fn measure(leaves: usize, platforms: usize) -> Result<Row, String> {
    let text = scenario_text(leaves, platforms);
    let t = Instant::now();
    let loaded = Scenario::load(&text).map_err(|e| e.to_string())?;
    let load = t.elapsed().as_secs_f64();
    let report = report(&loaded);
    let t = Instant::now();
    let errors = crate::report_check::check_scenario_executed(&loaded, &report, None, &[])?;
    let check = t.elapsed().as_secs_f64();
    if let Some(e) = errors.first() {
        return Err(format!("the synthetic report is refused: {e}"));
    }
    Ok(Row {
        leaves,
        platforms,
        bytes: text.len(),
        load,
        check,
    })
}

/// Writes each size's scenario and report to `dir` as `load-L-P.json` and
/// `load-L-P.report.json` (for timing another build's `rade report check` on the same
/// files).
pub fn write(sizes: &[(usize, usize)], dir: &std::path::Path) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    for &(l, p) in sizes {
        let text = scenario_text(l, p);
        let loaded = Scenario::load(&text).map_err(|e| e.to_string())?;
        let name = format!("load-{l}-{p}");
        for (file, body) in [
            (format!("{name}.json"), text),
            (format!("{name}.report.json"), report(&loaded).to_string()),
        ] {
            let path = dir.join(file);
            std::fs::write(&path, body).map_err(|e| format!("{}: {e}", path.display()))?;
        }
    }
    Ok(())
}

/// The table of `sizes` (leaves, platforms), Markdown.
pub fn table(sizes: &[(usize, usize)]) -> Result<String, String> {
    let mut out = String::from(
        "| leaves | platforms | file (kB) | load (s) | check (s) |\n|---:|---:|---:|---:|---:|\n",
    );
    for &(l, p) in sizes {
        let r = measure(l, p)?;
        let _ = writeln!(
            out,
            "| {} | {} | {} | {:.3} | {:.3} |",
            r.leaves,
            r.platforms,
            r.bytes / 1000,
            r.load,
            r.check
        );
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_small_size_loads_and_its_report_passes() {
        let r = super::measure(30, 4).expect("measures");
        assert_eq!((r.leaves, r.platforms), (30, 4));
    }
}
