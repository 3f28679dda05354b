//! The study's plots, as SVG and PNG (the `plotters` crate), mirroring the thesis's
//! Figures 7.2-7.5, 7.11-7.13, 7.16 and 7.19 on rade's results. Each chart is drawn twice
//! from one description ([`Chart`]); the legend has its own strip right of the plotting
//! area, so it never covers a curve. The PNG text is drawn with DejaVu Sans, embedded
//! (`scenarios/assets/`, its licence beside it), so a machine without fonts draws the same.

use std::path::Path;

use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;
use serde_json::Value;

use super::exec::Row;
use super::summary::{num, str_of, Results};

static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// One curve.
#[derive(Debug, Clone)]
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
}

/// One chart: what it shows and how its axes are scaled.
#[derive(Debug, Clone)]
pub struct Chart {
    /// The file name without extension.
    pub file: String,
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub log_x: bool,
    pub log_y: bool,
    pub series: Vec<Series>,
    /// Vertical marks (x, label): the tightest bound, as the thesis's black lines.
    pub marks: Vec<(f64, String)>,
    /// Names for integer x positions (a categorical axis), if any.
    pub x_names: Option<Vec<String>>,
}

const COLORS: [RGBColor; 12] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(0, 0, 128),
    RGBColor(255, 215, 0),
];

const W: u32 = 1100;
const H: u32 = 620;
const LEGEND: u32 = 280;

fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// Draws `chart` as `dir/<file>.svg` and `.png`; returns the file name of the PNG.
pub fn draw(dir: &Path, chart: &Chart) -> Result<String, String> {
    register_font();
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let svg = dir.join(format!("{}.svg", chart.file));
    let png = dir.join(format!("{}.png", chart.file));
    {
        let root = SVGBackend::new(&svg, (W, H)).into_drawing_area();
        render(&root, chart).map_err(|e| format!("{}: {e}", svg.display()))?;
        root.present()
            .map_err(|e| format!("{}: {e}", svg.display()))?;
    }
    {
        let root = BitMapBackend::new(&png, (W, H)).into_drawing_area();
        render(&root, chart).map_err(|e| format!("{}: {e}", png.display()))?;
        root.present()
            .map_err(|e| format!("{}: {e}", png.display()))?;
    }
    Ok(format!("{}.png", chart.file))
}

type DrawResult = Result<(), String>;

fn render<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, c: &Chart) -> DrawResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let pts = c.series.iter().flat_map(|s| s.points.iter());
    let usable = |v: f64, log: bool| v.is_finite() && (!log || v > 0.0);
    let xs: Vec<f64> = pts
        .clone()
        .map(|p| p.0)
        .chain(c.marks.iter().map(|m| m.0))
        .filter(|&v| usable(v, c.log_x))
        .collect();
    let ys: Vec<f64> = pts.map(|p| p.1).filter(|&v| usable(v, c.log_y)).collect();
    let range = |v: &[f64], log: bool| {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if !lo.is_finite() {
            return if log { (1.0, 10.0) } else { (0.0, 1.0) };
        }
        if log {
            (lo / 1.5, hi * 1.5)
        } else if (hi - lo).abs() < 1e-9 {
            (lo - 1.0, hi + 1.0)
        } else {
            let pad = (hi - lo) * 0.05;
            (lo - pad, hi + pad)
        }
    };
    // A log axis over less than a decade has no labelled ticks: draw it linear.
    let spread = |v: &[f64]| {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        lo.is_finite() && hi / lo >= 10.0
    };
    let (log_x, log_y) = (c.log_x && spread(&xs), c.log_y && spread(&ys));
    let (x0, x1) = range(&xs, log_x);
    let (y0, y1) = range(&ys, log_y);
    let (plot, legend) = root.split_horizontally(W - LEGEND);
    match (log_x, log_y) {
        (false, false) => body(&plot, c, x0..x1, y0..y1)?,
        (false, true) => body(&plot, c, x0..x1, (y0..y1).log_scale())?,
        (true, false) => body(&plot, c, (x0..x1).log_scale(), y0..y1)?,
        (true, true) => body(&plot, c, (x0..x1).log_scale(), (y0..y1).log_scale())?,
    }
    draw_legend(&legend, c)
}

fn body<DB, X, Y>(area: &DrawingArea<DB, Shift>, c: &Chart, x: X, y: Y) -> DrawResult
where
    DB: DrawingBackend,
    DB::ErrorType: 'static,
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let mut chart = ChartBuilder::on(area)
        // A long title in a smaller font, so that it stays within the chart.
        .caption(
            &c.title,
            (
                "sans-serif",
                if c.title.chars().count() > 62 { 18 } else { 22 },
            ),
        )
        .margin(14)
        .x_label_area_size(48)
        .y_label_area_size(78)
        .build_cartesian_2d(x, y)
        .map_err(e)?;
    let names = c.x_names.clone();
    let x_fmt = move |v: &f64| match &names {
        Some(n) => {
            let i = v.round();
            if (v - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < n.len() {
                n[i as usize].clone()
            } else {
                String::new()
            }
        }
        None => short(*v),
    };
    let y_fmt = |v: &f64| short(*v);
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(c.x_label.as_str())
        .y_desc(c.y_label.as_str())
        .axis_desc_style(("sans-serif", 17))
        .label_style(("sans-serif", 14))
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .light_line_style(RGBColor(235, 235, 235));
    if let Some(n) = &c.x_names {
        mesh.x_labels(n.len().min(24));
    }
    mesh.draw().map_err(e)?;
    let usable = |p: &&(f64, f64)| {
        p.0.is_finite() && p.1.is_finite() && (!c.log_x || p.0 > 0.0) && (!c.log_y || p.1 > 0.0)
    };
    for (i, s) in c.series.iter().enumerate() {
        let color = COLORS[i % COLORS.len()];
        // On a categorical axis, each series a little to the side, so that equal values
        // of different series stay visible.
        let shift = if c.x_names.is_some() && c.series.len() > 1 {
            (i as f64 - (c.series.len() - 1) as f64 / 2.0) * 0.5 / c.series.len() as f64
        } else {
            0.0
        };
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .filter(usable)
            .map(|&(x, y)| (x + shift, y))
            .collect();
        // On a categorical axis the points are not a curve: markers only.
        if c.x_names.is_none() {
            chart
                .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))
                .map_err(e)?;
        }
        let r = if c.x_names.is_some() { 6 } else { 3 };
        match i / COLORS.len() % 2 {
            0 => chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, r, color.filled())))
                .map(|_| ())
                .map_err(e)?,
            _ => chart
                .draw_series(
                    pts.iter()
                        .map(|&p| TriangleMarker::new(p, 4, color.filled())),
                )
                .map(|_| ())
                .map_err(e)?,
        }
    }
    let (ylo, yhi) = {
        let r = chart.y_range();
        (r.start, r.end)
    };
    for (x, label) in &c.marks {
        chart
            .draw_series(LineSeries::new(
                vec![(*x, ylo), (*x, yhi)],
                BLACK.stroke_width(1),
            ))
            .map_err(e)?;
        chart
            .draw_series(std::iter::once(Text::new(
                label.clone(),
                (*x, yhi),
                ("sans-serif", 13).into_font().color(&BLACK),
            )))
            .map_err(e)?;
    }
    Ok(())
}

fn draw_legend<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, c: &Chart) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let top = 60;
    for (i, s) in c.series.iter().enumerate() {
        let color = COLORS[i % COLORS.len()];
        let y = top + 24 * i as i32;
        area.draw(&PathElement::new(
            vec![(8, y), (38, y)],
            color.stroke_width(2),
        ))
        .map_err(e)?;
        if i / COLORS.len() % 2 == 0 {
            area.draw(&Circle::new((23, y), 3, color.filled()))
                .map_err(e)?;
        } else {
            area.draw(&TriangleMarker::new((23, y), 4, color.filled()))
                .map_err(e)?;
        }
        let mut name = s.name.clone();
        if name.chars().count() > 30 {
            name = name.chars().take(29).collect::<String>() + "…";
        }
        area.draw(&Text::new(
            name,
            (46, y - 8),
            ("sans-serif", 15).into_font(),
        ))
        .map_err(e)?;
    }
    Ok(())
}

/// A tick label: 1.2k, 35M, 0.25.
fn short(v: f64) -> String {
    let a = v.abs();
    if a >= 1e9 {
        format!("{:.3}G", v / 1e9)
    } else if a >= 1e6 {
        format!("{}M", trim(v / 1e6))
    } else if a >= 1e4 {
        format!("{}k", trim(v / 1e3))
    } else if a >= 100.0 || a == 0.0 {
        format!("{v:.0}")
    } else if a >= 1.0 {
        trim(v)
    } else {
        // Three significant digits at most, so that close ticks stay apart (0.025, 0.03).
        let d = (2 - a.log10().floor() as i32).max(2) as usize;
        let s = format!("{v:.d$}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

fn trim(v: f64) -> String {
    let s = format!("{v:.2}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

fn series_by<F, G>(rows: &[&Row], name: F, point: G) -> Vec<Series>
where
    F: Fn(&Row) -> Option<String>,
    G: Fn(&Row) -> Option<(f64, f64)>,
{
    let mut out: Vec<Series> = Vec::new();
    for r in rows {
        let (Some(n), Some(p)) = (name(r), point(r)) else {
            continue;
        };
        match out.iter_mut().find(|s| s.name == n) {
            Some(s) => s.points.push(p),
            None => out.push(Series {
                name: n,
                points: vec![p],
            }),
        }
    }
    for s in &mut out {
        s.points
            .sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap_or(std::cmp::Ordering::Equal));
    }
    out
}

fn ok(r: &Row) -> bool {
    str_of(r, "status") == "ok"
}

fn mode_name(m: &str) -> &str {
    match m {
        "in-charge" => "in charge",
        "delegator" => "one delegator",
        "alone" => "alone",
        other => other,
    }
}

/// Every plot of the results; returns (title, PNG file name) for the summary.
pub fn draw_all(dir: &Path, results: &Results) -> Result<Vec<(String, String)>, String> {
    let mut charts = Vec::new();
    if let Some(rows) = results.get("scalability") {
        let rows: Vec<&Row> = rows.iter().filter(|r| ok(r)).collect();
        let agents: Vec<&Row> = rows
            .iter()
            .copied()
            .filter(|r| str_of(r, "mode") != "alone")
            .collect();
        charts.push(Chart {
            file: "fig7_2_messages".into(),
            title: "Messages between platforms, unbounded (cf. Figure 7.2)".into(),
            x_label: "carrier patterns x (Cx)".into(),
            y_label: "auction + delegation + constraint messages".into(),
            log_x: true,
            log_y: true,
            series: series_by(
                &agents,
                |r| {
                    Some(format!(
                        "P{} {}",
                        num(r, "y")?,
                        mode_name(str_of(r, "mode"))
                    ))
                },
                |r| Some((num(r, "x")?, num(r, "messages_total")?)),
            ),
            marks: vec![],
            x_names: None,
        });
        let tightest = results.tightest_by_instance();
        charts.push(Chart {
            file: "fig7_3_ratio".into(),
            title: "Expected execution time / tightest, unbounded (cf. Figure 7.3)".into(),
            x_label: "carrier patterns x (Cx)".into(),
            y_label: "ratio to the proven tightest".into(),
            log_x: false,
            log_y: false,
            series: series_by(
                &rows
                    .iter()
                    .copied()
                    .filter(|r| str_of(r, "mode") == "in-charge")
                    .collect::<Vec<_>>(),
                |r| Some(format!("P{}", num(r, "y")?)),
                |r| {
                    let t = tightest.get(str_of(r, "instance"))?;
                    Some((num(r, "x")?, num(r, "expected_execution_time")? / *t as f64))
                },
            ),
            marks: vec![],
            x_names: None,
        });
        charts.push(Chart {
            file: "scalability_time".into(),
            title: "Wall time of an unbounded allocation".into(),
            x_label: "carrier patterns x (Cx)".into(),
            y_label: "seconds (the whole process)".into(),
            log_x: true,
            log_y: true,
            series: series_by(
                &rows,
                |r| {
                    Some(format!(
                        "P{} {}",
                        num(r, "y")?,
                        mode_name(str_of(r, "mode"))
                    ))
                },
                |r| Some((num(r, "x")?, num(r, "wall_seconds")?)),
            ),
            marks: vec![],
            x_names: None,
        });
        charts.push(Chart {
            file: "scalability_memory".into(),
            title: "Peak memory of an unbounded allocation".into(),
            x_label: "carrier patterns x (Cx)".into(),
            y_label: "peak resident memory, MB".into(),
            log_x: true,
            log_y: true,
            series: series_by(
                &rows,
                |r| {
                    Some(format!(
                        "P{} {}",
                        num(r, "y")?,
                        mode_name(str_of(r, "mode"))
                    ))
                },
                |r| Some((num(r, "x")?, num(r, "peak_rss_kb")? / 1024.0)),
            ),
            marks: vec![],
            x_names: None,
        });
    }
    if let Some(rows) = results.get("bounded") {
        let rows: Vec<&Row> = rows.iter().collect();
        let done = |r: &&Row| str_of(r, "status") == "ok";
        // Figure 7.4: one platform, the time against the bound.
        let p1: Vec<&Row> = rows
            .iter()
            .copied()
            .filter(|r| num(r, "y") == Some(1.0) && str_of(r, "backtracking") == "chronological")
            .filter(done)
            .collect();
        if !p1.is_empty() {
            charts.push(Chart {
                file: "fig7_4_time_p1".into(),
                title: "Cx-P1: allocation time against the bound (cf. Figure 7.4)".into(),
                x_label: "bound on the expected execution time".into(),
                y_label: "search seconds (chronological)".into(),
                log_x: false,
                log_y: true,
                series: series_by(
                    &p1,
                    |r| Some(str_of(r, "instance").to_string()),
                    |r| Some((num(r, "bound")?, num(r, "search_seconds")?.max(1e-4))),
                ),
                marks: p1
                    .iter()
                    .filter_map(|r| num(r, "tightest").map(|t| t as i64))
                    .collect::<std::collections::BTreeSet<_>>()
                    .into_iter()
                    .map(|t| (t as f64, String::new()))
                    .collect(),
                x_names: None,
            });
        }
        let mut instances: Vec<String> = rows
            .iter()
            .filter(|r| num(r, "y").is_some_and(|y| y >= 2.0))
            .map(|r| str_of(r, "instance").to_string())
            .collect();
        instances.dedup();
        let mut seen = std::collections::BTreeSet::new();
        instances.retain(|i| seen.insert(i.clone()));
        for inst in &instances {
            let mine: Vec<&Row> = rows
                .iter()
                .copied()
                .filter(|r| str_of(r, "instance") == inst)
                .filter(done)
                .collect();
            let t = mine.iter().find_map(|r| num(r, "tightest"));
            for (what, col, label) in [
                ("messages", "messages_total", "messages between platforms"),
                (
                    "local_csp",
                    "local_csp_invocations",
                    "local CSP invocations",
                ),
            ] {
                charts.push(Chart {
                    file: format!("bounded_{inst}_{what}"),
                    title: format!("{inst}: {label} vs the bound (cf. Figures 7.5-7.10)"),
                    x_label: "bound on the expected execution time".into(),
                    y_label: format!("{label} (0 drawn as 1)"),
                    log_x: false,
                    log_y: true,
                    series: series_by(
                        &mine,
                        |r| Some(str_of(r, "backtracking").to_string()),
                        |r| Some((num(r, "bound")?, num(r, col)?.max(1.0))),
                    ),
                    marks: t.map(|t| (t, "tightest".to_string())).into_iter().collect(),
                    x_names: None,
                });
            }
        }
        for (fig, col, label) in [
            (
                "fig7_11_messages",
                "messages_total",
                "messages between platforms",
            ),
            ("fig7_12_tries", "tries", "allocation tries"),
            (
                "fig7_13_local_csp",
                "local_csp_invocations",
                "local CSP invocations",
            ),
        ] {
            let bj: Vec<&Row> = rows
                .iter()
                .copied()
                .filter(|r| str_of(r, "backtracking") == "backjumping")
                .filter(|r| num(r, "y").is_some_and(|y| y >= 2.0))
                .filter(done)
                .collect();
            charts.push(Chart {
                file: fig.into(),
                title: format!(
                    "{}{} vs compactness, backjumping (cf. Figures 7.11-7.13)",
                    label[..1].to_uppercase(),
                    &label[1..]
                ),
                x_label: "compactness: bound / tightest, %".into(),
                y_label: format!("{label} (0 drawn as 1)"),
                log_x: false,
                log_y: true,
                series: series_by(
                    &bj,
                    |r| Some(str_of(r, "instance").to_string()),
                    |r| Some((num(r, "compactness")?, num(r, col)?.max(1.0))),
                ),
                marks: vec![(100.0, "tightest".into())],
                x_names: None,
            });
        }
    }
    if let Some(rows) = results.get("central") {
        let tightest_rows = results.get("tightest").cloned().unwrap_or_default();
        let mut names: Vec<String> = Vec::new();
        for r in rows.iter().chain(tightest_rows.iter()) {
            let n = str_of(r, "instance").to_string();
            if !names.contains(&n) {
                names.push(n);
            }
        }
        let index = |r: &Row| names.iter().position(|n| n == str_of(r, "instance"));
        let proof = |r: &Row| -> Option<f64> {
            let proven = r.get("tightest_proven") == Some(&Value::Bool(true))
                || r.get("infeasible_proven") == Some(&Value::Bool(true));
            proven.then(|| num(r, "search_seconds").or(num(r, "wall_seconds")))?
        };
        let mut series = series_by(
            &rows.iter().collect::<Vec<_>>(),
            |r| Some(format!("{} (proof)", str_of(r, "solver"))),
            |r| Some((index(r)? as f64, proof(r)?.max(1e-3))),
        );
        series.extend(series_by(
            &tightest_rows.iter().collect::<Vec<_>>(),
            |_| Some("rade alone (proof)".to_string()),
            |r| Some((index(r)? as f64, proof(r)?.max(1e-3))),
        ));
        charts.push(Chart {
            file: "fig7_16_central".into(),
            title: "Time to prove the tightest (cf. Figure 7.16)".into(),
            x_label: "instance (a missing point: not proven within the limit)".into(),
            y_label: "seconds".into(),
            log_x: false,
            log_y: true,
            series,
            marks: vec![],
            x_names: Some(names.clone()),
        });
        let tightest = results.tightest_by_instance();
        for x in 1..=4 {
            let of_x =
                |r: &&Row| num(r, "x") == Some(x as f64) && num(r, "y").is_some_and(|y| y >= 2.0);
            let mine: Vec<(&Row, &str)> = rows
                .iter()
                .filter(|r| str_of(r, "solver") == "pumpkin")
                .filter(of_x)
                .map(|r| (r, "pumpkin"))
                .chain(tightest_rows.iter().filter(of_x).map(|r| (r, "rade alone")))
                .collect();
            let mut series = Vec::new();
            for (r, who) in mine {
                let (Some(Value::Array(imps)), Some(t)) =
                    (r.get("improvements"), tightest.get(str_of(r, "instance")))
                else {
                    continue;
                };
                series.push(Series {
                    name: format!("{} {who}", str_of(r, "instance")),
                    points: imps
                        .iter()
                        .filter_map(|i| {
                            Some((
                                i.get("seconds")?.as_f64()?.max(1e-4),
                                *t as f64 / i.get("expected_execution_time")?.as_f64()? * 100.0,
                            ))
                        })
                        .collect(),
                });
            }
            if !series.is_empty() {
                charts.push(Chart {
                    file: format!("fig7_19_central_C{x}"),
                    title: format!("C{x}: each improving allocation found (cf. Figure 7.19)"),
                    x_label: "seconds".into(),
                    y_label: "tightest / expected execution time, %".into(),
                    log_x: true,
                    log_y: false,
                    series,
                    marks: vec![],
                    x_names: None,
                });
            }
        }
    }
    if let Some(rows) = results.get("strategies") {
        let tightest = results.tightest_by_instance();
        let mut names: Vec<String> = Vec::new();
        for r in rows {
            let n = str_of(r, "instance").to_string();
            if tightest.contains_key(&n) && !names.contains(&n) {
                names.push(n);
            }
        }
        let index = |r: &Row| names.iter().position(|n| n == str_of(r, "instance"));
        charts.push(Chart {
            file: "strategies_quality".into(),
            title: "Auction strategies: expected execution time / tightest".into(),
            x_label: "instance".into(),
            y_label: "ratio to the proven tightest".into(),
            log_x: false,
            log_y: false,
            series: series_by(
                &rows.iter().filter(|r| ok(r)).collect::<Vec<_>>(),
                |r| Some(str_of(r, "strategy").to_string()),
                |r| {
                    let t = tightest.get(str_of(r, "instance"))?;
                    Some((
                        index(r)? as f64,
                        num(r, "expected_execution_time")? / *t as f64,
                    ))
                },
            ),
            marks: vec![],
            x_names: Some(names),
        });
    }
    let mut out = Vec::new();
    for c in charts
        .into_iter()
        .filter(|c| c.series.iter().any(|s| !s.points.is_empty()))
    {
        let file = draw(dir, &c)?;
        out.push((c.title.clone(), file));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_chart_is_written_as_svg_and_png_with_its_labels() {
        let dir = std::env::temp_dir().join(format!("rade-plot-{}", std::process::id()));
        let chart = Chart {
            file: "t".into(),
            title: "A title".into(),
            x_label: "x axis".into(),
            y_label: "y axis".into(),
            log_x: false,
            log_y: true,
            series: vec![Series {
                name: "one".into(),
                points: vec![(1.0, 10.0), (2.0, 1000.0), (3.0, 0.0)],
            }],
            marks: vec![(2.0, "tightest".into())],
            x_names: None,
        };
        draw(&dir, &chart).expect("drawn");
        let svg = std::fs::read_to_string(dir.join("t.svg")).expect("svg");
        for text in ["A title", "x axis", "y axis", "one", "tightest"] {
            assert!(svg.contains(text), "{text} missing");
        }
        let png = std::fs::read(dir.join("t.png")).expect("png");
        assert_eq!(&png[1..4], b"PNG");
        let _ = std::fs::remove_dir_all(dir);
    }
}
