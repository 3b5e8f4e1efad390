//! `report.html`: one self-contained page of a run folder (`ahc report RUN_DIR`; `ahc sim` and
//! `ahc run` write it too). Everything is inline (SVG charts, CSS; no script, no network): it
//! can be mailed from a vessel and opened anywhere.
//!
//! What it shows, from the folder's own files:
//! - `summary.json`: the headline figures, the controller segments and changes, the
//!   ride-through accounts, the rest of its scalars in one table;
//! - `trace.csv`: heave (true and measured), payout and load against time; the load's error;
//!   valve current; pressure; winch speed with its set-point, and the set-point's change from
//!   one tick to the next (each decimated to 2 000 bins by min/max, so a peak survives);
//! - `<metric>.hdr` (realtime runs): the timing percentile plot and a histogram per metric.

use crate::record::{RecordError, RunRecord};
use crate::svg::{Chart, Series, decimate};
use crate::{ReportError, hdr};
use serde_json::Value;
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// Bins per curve.
const BINS: usize = 2000;
/// Edges of the page's timing histograms, µs.
const HIST_EDGES_US: [f64; 10] = [
    0.0, 1.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0, 5000.0,
];

/// `trace.csv`'s columns, by name.
struct Trace {
    names: Vec<String>,
    cols: Vec<Vec<f64>>,
}

impl Trace {
    fn read(path: &Path) -> Result<Self, ReportError> {
        let text = std::fs::read_to_string(path).map_err(crate::io(path))?;
        let bad = |why: String| ReportError::Decode {
            path: path.to_path_buf(),
            why,
        };
        let mut lines = text.lines();
        let names: Vec<String> = lines
            .next()
            .ok_or_else(|| bad("empty".into()))?
            .split(',')
            .map(str::to_string)
            .collect();
        let mut cols = vec![Vec::new(); names.len()];
        for (i, line) in lines.enumerate() {
            for (c, v) in cols.iter_mut().zip(line.split(',')) {
                c.push(
                    v.parse()
                        .map_err(|e| bad(format!("row {}: {v}: {e}", i + 1)))?,
                );
            }
        }
        Ok(Self { names, cols })
    }

    /// (t, |Δ column|) from one row to the next, if the trace has the column: a tick that makes
    /// the actuator jump shows as a spike (issue 27), where the column's own chart hides it in
    /// its swing.
    fn steps(&self, name: &str) -> Option<Vec<(f64, f64)>> {
        let p = self.points(name, 1.0)?;
        Some(
            p.windows(2)
                .map(|w| (w[1].0, (w[1].1 - w[0].1).abs()))
                .collect(),
        )
    }

    /// (t, scale · column) of a column, if the trace has it.
    fn points(&self, name: &str, scale: f64) -> Option<Vec<(f64, f64)>> {
        let t = &self.cols[self.names.iter().position(|n| n == "t_s")?];
        let c = &self.cols[self.names.iter().position(|n| n == name)?];
        Some(t.iter().zip(c).map(|(&t, &v)| (t, scale * v)).collect())
    }
}

/// Writes `report.html` into the run folder `dir` and returns its path.
pub fn write_report(dir: &Path) -> Result<PathBuf, ReportError> {
    let html = report_html(dir)?;
    let path = dir.join("report.html");
    crate::write_atomic(&path, html.as_bytes())?;
    Ok(path)
}

/// The page of the run folder `dir`.
pub fn report_html(dir: &Path) -> Result<String, ReportError> {
    let summary = RunRecord::read(dir).map_err(|e| match e {
        RecordError::Io { path, source } => ReportError::Io { path, source },
        e @ (RecordError::Decode { .. } | RecordError::Version { .. }) => ReportError::Decode {
            path: dir.join("summary.json"),
            why: e.to_string(),
        },
    })?;
    let trace = Trace::read(&dir.join("trace.csv"))?;
    let mut markers = markers(&summary);
    markers.extend(mode_markers(&trace));
    let mut body = String::new();
    body += &headline(&summary);
    for chart in trace_charts(&trace, &summary, &markers) {
        let _ = writeln!(body, "<figure>{chart}</figure>");
    }
    body += &segments_table(&summary);
    body += &events_table(&summary);
    body += &ride_through_table(&summary);
    body += &timing_section(dir)?;
    body += &scalars_table(&summary);
    let title = format!("{} — {}", summary.scenario, summary.controller);
    Ok(format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n<style>{CSS}</style>\n</head>\n<body>\n<h1>{}</h1>\n<p class=\"folder\">{}</p>\n{body}</body>\n</html>\n",
        esc(&title),
        esc(&title),
        esc(&dir.display().to_string())
    ))
}

const CSS: &str = "body{font-family:sans-serif;max-width:1000px;margin:2em auto;color:#222}\
table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:2px 8px;text-align:left}\
th{background:#f3f3f3}td.n{text-align:right;font-variant-numeric:tabular-nums}\
figure{margin:1em 0}svg{max-width:100%;height:auto}.folder{color:#777}.big{font-size:1.4em}";

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The controller changes and the first safe state and brake, as chart markers (t, label).
fn markers(s: &RunRecord) -> Vec<(f64, String)> {
    let tick_s = 1e-3;
    let Some(g) = s.recorded() else {
        return Vec::new();
    };
    // (Landings and lift-offs are marked from the trace, for `ahc sim`'s runs too.)
    let mut m: Vec<(f64, String)> = g
        .events
        .iter()
        .filter(|e| !["landed", "lifted off"].contains(&e.kind.as_str()))
        .map(|e| (e.t_s, format!("{} → {}", e.kind, e.to)))
        .collect();
    for (k, label) in [
        (g.controller_safe_state_tick, "safe state"),
        (g.plant_brake_tick, "brake"),
    ] {
        if let Some(k) = k {
            m.push((k as f64 * tick_s, label.into()));
        }
    }
    m
}

fn headline(s: &RunRecord) -> String {
    let pct = |v: Option<f64>| v.map_or("—".into(), |z| format!("{:.2} %", 100.0 * z));
    let mm = |v: Option<f64>| v.map_or("—".into(), |d| format!("{:.1} mm", 1e3 * d));
    let sc = s.scores.as_ref();
    let mut out = format!(
        "<p class=\"big\">ζ = {} &nbsp; Δmax = {} &nbsp; (against the measured heave: ζ = {}, Δmax = {})</p>\n",
        pct(sc.and_then(|c| c.zeta)),
        mm(sc.and_then(|c| c.delta_max_m)),
        pct(sc.and_then(|c| c.zeta_measured)),
        mm(sc.and_then(|c| c.delta_max_measured_m))
    );
    let how = match (&s.group, s.recorded()) {
        (_, Some(g)) => format!(", ahc run ({})", g.mode),
        (Some(g), None) => format!(
            ", ahc run, salvaged: {}",
            g.ended
                .as_deref()
                .unwrap_or("the monitor's record is missing")
        ),
        (None, None) => ", ahc sim".into(),
    };
    let _ = writeln!(
        out,
        "<p>{} s of <b>{}</b> under <b>{}</b>, scored from {} s{}.</p>",
        s.duration_s,
        esc(&s.scenario),
        esc(&s.controller),
        s.eval_start_s,
        esc(&how)
    );
    out
}

/// The trace's charts: positions, the load's error, valve current, pressure, winch speed, the
/// set-point's per-tick change.
fn trace_charts(t: &Trace, s: &RunRecord, markers: &[(f64, String)]) -> Vec<String> {
    let measured_apart = match (t.points("heave_m", 1.0), t.points("heave_measured_m", 1.0)) {
        (Some(a), Some(b)) => a.iter().zip(&b).any(|(x, y)| (x.1 - y.1).abs() > 1e-9),
        _ => false,
    };
    let measured_load = measured_apart
        .then(|| -> Option<Vec<(f64, f64)>> {
            let (h, p) = (
                t.points("heave_measured_m", 1e3)?,
                t.points("payout_m", 1e3)?,
            );
            Some(h.iter().zip(&p).map(|(a, b)| (a.0, a.1 - b.1)).collect())
        })
        .flatten();
    let truth = s.truth_known;
    let charts: Vec<(&str, &str, Vec<Option<Series>>)> = vec![
        (
            "heave, payout and load against time",
            "position (m), up",
            vec![
                series(
                    if truth {
                        "ship heave (true)"
                    } else {
                        "heave (measured; no truth)"
                    },
                    "black",
                    false,
                    t.points("heave_m", 1.0),
                ),
                series(
                    "heave the controller got",
                    "#7f7f7f",
                    true,
                    measured_apart
                        .then(|| t.points("heave_measured_m", 1.0))
                        .flatten(),
                ),
                series(
                    "compensation (payout)",
                    "#1f6fd1",
                    false,
                    t.points("payout_m", 1.0),
                ),
                series("load position", "#d62728", true, t.points("load_m", 1.0)),
            ],
        ),
        (
            "load error (the load's position in the earth frame)",
            "mm",
            vec![
                series(
                    "against the true heave",
                    "#d62728",
                    false,
                    t.points("load_m", 1e3),
                ),
                series("against the measured heave", "#7f7f7f", true, measured_load),
            ],
        ),
        (
            "servo-valve current",
            "A",
            vec![series(
                "valve current",
                "#2ca02c",
                false,
                t.points("valve_a", 1.0),
            )],
        ),
        (
            "control-cylinder pressure difference (not the 18 MPa network)",
            "MPa",
            vec![series(
                "Δp across the piston",
                "#9467bd",
                false,
                t.points("pressure_pa", 1e-6),
            )],
        ),
        (
            "winch speed",
            "rad/s, hauling in",
            vec![
                series(
                    "winch speed",
                    "#1f6fd1",
                    false,
                    t.points("winch_speed_rad_s", 1.0),
                ),
                series(
                    "set-point",
                    "#ff7f0e",
                    true,
                    t.points("winch_speed_ref_rad_s", 1.0),
                ),
            ],
        ),
        (
            "winch-speed set-point: change from one tick to the next",
            "rad/s",
            vec![series(
                "|Δ set-point| per tick",
                "#ff7f0e",
                false,
                t.steps("winch_speed_ref_rad_s"),
            )],
        ),
    ];
    let mut charts = charts;
    charts.extend(operated_charts(t));
    render_charts(charts, markers)
}

/// A series of the chart, if the trace has its column.
fn series(
    label: &'static str,
    color: &'static str,
    dashed: bool,
    pts: Option<Vec<(f64, f64)>>,
) -> Option<Series<'static>> {
    pts.map(|p| Series {
        label,
        color,
        dashed,
        points: decimate(&p, BINS),
    })
}

/// An operated run's (issue 30): the load's depth against the operator's trajectory, and the
/// rope's tension with the constant-tension law's set-point (0 while the load hangs: the mode).
fn operated_charts(t: &Trace) -> Vec<(&'static str, &'static str, Vec<Option<Series<'static>>>)> {
    let Some(set) = t.points("load_set_m", -1.0) else {
        return Vec::new();
    };
    vec![
        (
            "the load's depth: its earth-frame height and the operator's trajectory",
            "m from the start, up",
            vec![
                series("operator's trajectory", "#7f7f7f", true, Some(set)),
                series("load", "#d62728", false, t.points("load_m", 1.0)),
            ],
        ),
        (
            "rope tension at the sheave, and the constant-tension set-point (0: hanging)",
            "kN",
            vec![
                series("tension", "#8c564b", false, t.points("tension_n", 1e-3)),
                series(
                    "constant-tension set-point",
                    "#ff7f0e",
                    true,
                    t.points("tension_set_n", 1e-3),
                ),
            ],
        ),
    ]
}

/// The landings and lift-offs of an operated run, as chart markers: where the trace's
/// constant-tension set-point leaves 0 and returns to it.
fn mode_markers(t: &Trace) -> Vec<(f64, String)> {
    let Some(set) = t.points("tension_set_n", 1.0) else {
        return Vec::new();
    };
    set.windows(2)
        .filter_map(|w| match (w[0].1 > 0.0, w[1].1 > 0.0) {
            (false, true) => Some((w[1].0, "landed".to_string())),
            (true, false) => Some((w[1].0, "lifted off".to_string())),
            _ => None,
        })
        .collect()
}

/// Each (title, y label, its series that the trace has) drawn against time, the markers on each.
fn render_charts(
    charts: Vec<(&str, &str, Vec<Option<Series>>)>,
    markers: &[(f64, String)],
) -> Vec<String> {
    charts
        .into_iter()
        .map(|(title, y_label, series)| {
            Chart {
                title,
                x_label: "time (s)",
                y_label,
                series: series.into_iter().flatten().collect(),
                log_x: false,
                log_y: false,
                widen_earlier: false,
                markers: markers.to_vec(),
            }
            .render()
        })
        .collect()
}

/// A table of `rows` under `headers` (cells already escaped; numbers right-aligned).
fn table(caption: &str, headers: &[&str], rows: &[Vec<String>]) -> String {
    let mut out = format!("<h2>{}</h2>\n<table>\n<tr>", esc(caption));
    for h in headers {
        let _ = write!(out, "<th>{}</th>", esc(h));
    }
    out += "</tr>\n";
    for r in rows {
        out += "<tr>";
        for c in r {
            let class = if c.parse::<f64>().is_ok() {
                " class=\"n\""
            } else {
                ""
            };
            let _ = write!(out, "<td{class}>{c}</td>");
        }
        out += "</tr>\n";
    }
    out + "</table>\n"
}

fn num(v: Option<f64>, scale: f64, decimals: usize) -> String {
    v.map_or("—".into(), |x| format!("{:.*}", decimals, scale * x))
}

fn segments_table(s: &RunRecord) -> String {
    let Some(g) = s.recorded() else {
        return String::new();
    };
    let rows: Vec<Vec<String>> = g
        .segments
        .iter()
        .map(|g| {
            vec![
                esc(&g.controller),
                num(Some(g.from_s), 1.0, 3),
                num(Some(g.to_s), 1.0, 3),
                num(g.zeta, 100.0, 2),
                num(g.delta_max_m, 1e3, 1),
            ]
        })
        .collect();
    table(
        "controller segments",
        &["controller", "from (s)", "to (s)", "ζ (%)", "Δmax (mm)"],
        &rows,
    )
}

fn events_table(s: &RunRecord) -> String {
    let Some(ev) = s.recorded().map(|g| &g.events).filter(|e| !e.is_empty()) else {
        return String::new();
    };
    let rows: Vec<Vec<String>> = ev
        .iter()
        .map(|e| {
            vec![
                num(Some(e.t_s), 1.0, 3),
                esc(&e.kind),
                esc(&e.from),
                esc(&e.to),
                esc(&e.requester),
                format!("{:.2e}", e.valve_bump_a),
            ]
        })
        .collect();
    table(
        "controller changes",
        &["t (s)", "kind", "from", "to", "requester", "valve bump (A)"],
        &rows,
    )
}

fn ride_through_table(s: &RunRecord) -> String {
    let Some(r) = s.recorded().map(|g| &g.ride_through) else {
        return String::new();
    };
    let b = &r.bridged_ticks;
    let mut rows = vec![
        vec![
            "ticks bridged by rt-controller".into(),
            b.rt_controller.to_string(),
        ],
        vec![
            "ticks bridged by plant-process".into(),
            b.plant_process.to_string(),
        ],
    ];
    for (cause, n) in &r.controller_safe_state_episodes_by_cause {
        rows.push(vec![
            format!("controller safe-state episodes: {}", esc(cause)),
            n.to_string(),
        ]);
    }
    let brake = &r.plant_brake_episodes_by_cause;
    for (cause, n) in [
        ("no_command", brake.no_command),
        ("requested", brake.requested),
    ] {
        rows.push(vec![format!("brake episodes: {cause}"), n.to_string()]);
    }
    for b in &r.stall_lengths {
        let to = b.to_ticks.map_or("…".into(), |t| (t - 1).to_string());
        rows.push(vec![
            format!("gaps of {}-{to} ticks", b.from_ticks),
            b.count.to_string(),
        ]);
    }
    table("ride-through and safety", &["what", "count"], &rows)
}

/// The percentile plot of the timing metrics and their histograms (realtime runs: the `.hdr`
/// files; none in a simulation).
fn timing_section(dir: &Path) -> Result<String, ReportError> {
    let mut hists = Vec::new();
    for m in hdr::TIMING_METRICS {
        let p = dir.join(format!("{m}.hdr"));
        if p.exists() {
            hists.push((m, hdr::read_hdr(&p)?));
        }
    }
    if hists.is_empty() {
        return Ok(String::new());
    }
    let colors = [
        "#1f6fd1", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#7f7f7f",
    ];
    let chart = Chart {
        title: "timing by percentile (x: 1/(1-percentile): 100 = p99, 1000 = p99.9)",
        x_label: "1 / (1 - percentile)",
        y_label: "µs (log)",
        series: hists
            .iter()
            .enumerate()
            .map(|(i, (m, h))| Series {
                label: m,
                color: colors[i % colors.len()],
                dashed: i >= 3,
                points: hdr::percentile_points(h),
            })
            .collect(),
        log_x: true,
        log_y: true,
        widen_earlier: false,
        markers: vec![],
    }
    .render();
    let mut headers = vec!["metric".to_string()];
    for w in HIST_EDGES_US.windows(2) {
        headers.push(format!("{}-{} µs", w[0], w[1]));
    }
    headers.push(format!("≥ {} µs", HIST_EDGES_US[HIST_EDGES_US.len() - 1]));
    let rows: Vec<Vec<String>> = hists
        .iter()
        .map(|(m, h)| {
            let mut r = vec![m.to_string()];
            for (i, lo) in HIST_EDGES_US.iter().enumerate() {
                let lo_ns = (lo * 1000.0) as u64;
                let hi_ns = HIST_EDGES_US
                    .get(i + 1)
                    .map_or(u64::MAX, |hi| (hi * 1000.0) as u64 - 1);
                r.push(h.count_between(lo_ns, hi_ns).to_string());
            }
            r
        })
        .collect();
    let header_refs: Vec<&str> = headers.iter().map(String::as_str).collect();
    Ok(format!(
        "<h2>timing</h2>\n<figure>{chart}</figure>\n{}",
        table("timing histograms (counts)", &header_refs, &rows)
    ))
}

/// Every scalar of `summary.json` (nested ones by their path), for what the sections above do
/// not show.
fn scalars_table(s: &RunRecord) -> String {
    let mut rows = Vec::new();
    let v = serde_json::to_value(s).unwrap_or_default();
    flatten("", &v, &mut rows);
    table("summary.json", &["key", "value"], &rows)
}

fn flatten(prefix: &str, v: &Value, out: &mut Vec<Vec<String>>) {
    match v {
        Value::Object(m) => {
            for (k, v) in m {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                // The lists have their own sections (or are too long for a table).
                if !matches!(
                    k.as_str(),
                    "windows" | "events" | "segments" | "ride_through"
                ) {
                    flatten(&key, v, out);
                }
            }
        }
        Value::Array(a) if a.len() > 8 => {
            out.push(vec![esc(prefix), format!("({} entries)", a.len())]);
        }
        other => out.push(vec![esc(prefix), esc(&other.to_string())]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scalars_are_flattened_by_path_and_lists_left_to_their_sections() {
        let v: Value = serde_json::json!({"a": 1, "b": {"c": "x<y", "windows": [1, 2]}, "d": [1, 2, 3, 4, 5, 6, 7, 8, 9]});
        let mut rows = Vec::new();
        flatten("", &v, &mut rows);
        let keys: Vec<&str> = rows.iter().map(|r| r[0].as_str()).collect();
        assert_eq!(keys, ["a", "b.c", "d"]);
        assert_eq!(rows[1][1], "&quot;x&lt;y&quot;");
        assert_eq!(rows[2][1], "(9 entries)");
    }
}
