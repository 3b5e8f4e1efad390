//! Writing a run folder: `trace.csv` (1 kHz, header row, SI), `summary.json`, `plot.svg`.
//! Files are written to a temporary name and renamed, so a folder never holds a half-written file.

pub mod hdr;
pub mod heatmap;
pub mod page;
pub mod svg;

/// The plot of a run in the style of the paper's Fig. 8: the true heave (and the heave the
/// controller got, where it differs), compensation (payout) and load position against time.
pub fn fig8_svg(title: &str, plot: &Plot, eval_start_s: f64, markers: &[(f64, String)]) -> String {
    use svg::{Chart, Series, decimate};
    let mut m: Vec<(f64, String)> = markers.to_vec();
    if eval_start_s > 0.0 {
        m.push((eval_start_s, "evaluation starts".into()));
    }
    let mut series = vec![Series {
        label: "ship heave (true)",
        color: "black",
        dashed: false,
        points: decimate(&plot.heave, 2000),
    }];
    if let Some(measured) = &plot.measured {
        series.push(Series {
            label: "heave the controller got",
            color: "#7f7f7f",
            dashed: true,
            points: decimate(measured, 2000),
        });
    }
    series.extend([
        Series {
            label: "compensation (payout)",
            color: "#1f6fd1",
            dashed: false,
            points: decimate(&plot.payout, 2000),
        },
        Series {
            label: "load position",
            color: "#d62728",
            dashed: true,
            points: decimate(&plot.load, 2000),
        },
    ]);
    Chart {
        title,
        x_label: "time (s)",
        y_label: "position (m), up",
        series,
        log_x: false,
        log_y: false,
        widen_earlier: true,
        markers: m,
    }
    .render()
}

use ahc_record::{Plot, Summary, TraceRow};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A file of the run folder that is not what its name says (a `.hdr`, `trace.csv`,
    /// `summary.json`).
    #[error("{path}: {why}")]
    Decode { path: PathBuf, why: String },
}

pub(crate) fn io(path: &Path) -> impl FnOnce(std::io::Error) -> ReportError + '_ {
    move |source| ReportError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Writes `bytes` to `path` through a temporary file and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ReportError> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, bytes).map_err(io(&tmp))?;
    std::fs::rename(&tmp, path).map_err(io(path))
}

/// Room kept for `summary.json` and `status.json` from a run's start, bytes: a summary of an
/// hour's run is well under it (its windows and episodes lists are bounded).
pub const SUMMARY_RESERVE: usize = 1 << 20;
pub const STATUS_RESERVE: usize = 64 << 10;

/// Reserves `bytes` for `path`: a placeholder that is valid JSON (`{"complete": false, "state":
/// "reserved"}` padded with spaces, real bytes, not a sparse file), so that a disk that fills up
/// during the run still has the room to say how it ended ([`write_reserved`]; issue 25: a run
/// folder on a full tmpfs ended with no `summary.json`).
pub fn reserve(path: &Path, bytes: usize) -> Result<(), ReportError> {
    let mut text = br#"{"complete": false, "state": "reserved"}"#.to_vec();
    text.resize(bytes.max(text.len() + 1), b' ');
    if let Some(last) = text.last_mut() {
        *last = b'\n';
    }
    std::fs::write(path, &text).map_err(io(path))
}

/// [`write_atomic`], or, if that fails (a full disk), `bytes` written over the room [`reserve`]d
/// for `path`, the file then cut to their length. An error only if neither works.
pub fn write_reserved(path: &Path, bytes: &[u8]) -> Result<(), ReportError> {
    let Err(first) = write_atomic(path, bytes) else {
        return Ok(());
    };
    let _ = std::fs::remove_file(path.with_extension("tmp"));
    let room = std::fs::metadata(path).map_or(0, |m| m.len());
    if bytes.len() as u64 > room {
        return Err(first);
    }
    use std::io::Write;
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .open(path)
        .map_err(io(path))?;
    f.write_all(bytes)
        .and_then(|()| f.set_len(bytes.len() as u64))
        .and_then(|()| f.sync_data())
        .map_err(io(path))
}

/// Streams trace rows to `trace.csv` (buffered; renamed into place by [`TraceWriter::finish`]).
///
/// The record is not safety: a write that fails (a full disk, a folder gone) cuts the file back
/// to its last whole row, keeps it, and stops writing; the rows after it are counted as lost and
/// the caller carries on (the monitor keeps the group running and says so). The file never ends
/// in a cut row.
pub struct TraceWriter {
    file: std::fs::File,
    tmp: PathBuf,
    path: PathBuf,
    /// Whole rows not yet written out.
    buf: Vec<u8>,
    /// Bytes of whole rows in the file.
    written: u64,
    /// The first write error; from then on rows are only counted.
    failed: Option<String>,
    pub rows_lost: u64,
    /// One row, formatted here first.
    line: String,
}

/// Rows are written out when this much is buffered (and at every flush).
const TRACE_BUFFER: usize = 1 << 20;

impl TraceWriter {
    /// Rows go to `trace.csv.tmp` until [`TraceWriter::finish`] renames it `trace.csv`.
    pub fn create(dir: &Path) -> Result<Self, ReportError> {
        let path = dir.join("trace.csv");
        let tmp = dir.join("trace.csv.tmp");
        let file = std::fs::File::create(&tmp).map_err(io(&tmp))?;
        let mut w = Self {
            file,
            tmp,
            path,
            buf: Vec::with_capacity(TRACE_BUFFER + 4096),
            written: 0,
            failed: None,
            rows_lost: 0,
            line: String::with_capacity(512),
        };
        w.buf.extend_from_slice(TraceRow::CSV_HEADER.as_bytes());
        w.buf.push(b'\n');
        Ok(w)
    }

    /// One row. Full precision (the shortest form that reads back to the same f64; `{:?}` switches
    /// to an exponent for tiny and huge values), so traces can be compared bit for bit.
    pub fn row(&mut self, r: &TraceRow) {
        use std::fmt::Write as _;
        if self.failed.is_some() {
            self.rows_lost += 1;
            return;
        }
        self.line.clear();
        let _ = writeln!(
            self.line,
            "{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?}",
            r.t_s,
            r.heave_m,
            r.load_m,
            r.piston_m,
            r.winch_speed_rad_s,
            r.pressure_pa,
            r.tension_n,
            r.valve_a,
            r.payout_m,
            r.winch_speed_ref_rad_s,
            r.piston_ref_m,
            r.hydraulic_power_w,
            r.heave_measured_m
        );
        self.buf.extend_from_slice(self.line.as_bytes());
        if self.buf.len() >= TRACE_BUFFER {
            self.flush();
        }
    }

    /// Writes the buffered rows out. On an error the file is cut back to its whole rows and
    /// writing stops ([`TraceWriter::failure`] says why).
    pub fn flush(&mut self) {
        use std::io::Write as _;
        if self.failed.is_some() || self.buf.is_empty() {
            return;
        }
        match self.file.write_all(&self.buf) {
            Ok(()) => {
                self.written += self.buf.len() as u64;
                self.buf.clear();
            }
            Err(e) => {
                let rows = self.buf.iter().filter(|&&b| b == b'\n').count() as u64;
                self.rows_lost += rows;
                self.buf.clear();
                let _ = self.file.set_len(self.written);
                self.failed = Some(format!("{}: {e}", self.tmp.display()));
            }
        }
    }

    /// Why the trace stopped being written, if it did.
    pub fn failure(&self) -> Option<&str> {
        self.failed.as_deref()
    }

    /// Writes what is left and renames the file into place (also after a failure: the whole rows
    /// written are kept).
    pub fn finish(mut self) -> Result<PathBuf, ReportError> {
        self.flush();
        std::fs::rename(&self.tmp, &self.path).map_err(io(&self.path))?;
        Ok(self.path)
    }
}

/// What the launcher and the bench read back of a `summary.json`, typed (a key that is missing,
/// as in a summary salvaged from a killed monitor, is `None` or its default).
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default)]
pub struct SummaryView {
    pub zeta: Option<f64>,
    pub delta_max_m: Option<f64>,
    pub zeta_measured: Option<f64>,
    pub delta_max_measured_m: Option<f64>,
    pub duration_s: f64,
    pub eval_start_s: f64,
    pub truth_known: Option<bool>,
    /// Largest |valve current|, A.
    pub valve_peak_a: Option<f64>,
    pub winch: Option<WinchJson>,
    pub timing: Option<TimingView>,
    pub group: Option<GroupView>,
}

/// `summary.json` → `timing` (realtime runs).
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default)]
pub struct TimingView {
    pub wake_lateness: LatencyView,
    pub overruns: Option<u64>,
    pub wakeups_over_500us: Option<u64>,
    /// Which real-time settings took effect, as the monitor wrote them.
    pub rt_flags: serde_json::Value,
}

/// Percentiles of one latency, µs.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default)]
pub struct LatencyView {
    pub p50_us: Option<f64>,
    pub p99_us: Option<f64>,
    pub p99_9_us: Option<f64>,
    pub max_us: Option<f64>,
}

/// `summary.json` → `group` (what the launcher says at the end of a run).
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default)]
pub struct GroupView {
    /// Why a salvaged run ended early.
    pub ended: Option<String>,
    pub rows_in_trace: Option<u64>,
    pub complete: Option<bool>,
    pub rows_recorded: Option<u64>,
    pub ticks_planned: Option<u64>,
    pub controller_safe_state_tick: Option<u64>,
    pub plant_brake_tick: Option<u64>,
}

/// `summary.json`: the figures of one run. Keys are stable; consumers may rely on them.
#[derive(Debug, Clone, Serialize)]
pub struct SummaryJson {
    pub scenario: String,
    pub controller: String,
    pub duration_s: f64,
    pub eval_start_s: f64,
    pub ticks: u64,
    /// Whether the ship's true heave is known (simulation, a modelled unit, a recording); with a
    /// live unit on a vessel it is not, and `zeta` and `delta_max_m` are null.
    pub truth_known: bool,
    /// Compensation rate 1 - RMS(load)/RMS(heave) over the evaluation window (fraction), against
    /// the *true* heave (the load's height in the earth frame).
    pub zeta: Option<f64>,
    /// Maximum |load position| over the evaluation window, m (eq. 22), against the true heave.
    pub delta_max_m: Option<f64>,
    /// The same ratio against the heave the controller got (what a vessel can compute).
    pub zeta_measured: f64,
    pub delta_max_measured_m: f64,
    /// The heave estimate and the predicted heave against the truth (a modelled unit only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub heave_estimate: Option<EstimateJson>,
    /// Ticks in the controller's safe state (valve neutral, brake).
    pub safe_state_ticks: u64,
    pub rms_load_m: f64,
    pub rms_heave_m: f64,
    /// Largest |heave| over the evaluation window, m.
    pub heave_peak_m: f64,
    /// Eq. 21 taken literally; see `zeta_eq21_note`.
    pub zeta_eq21_literal: f64,
    pub zeta_eq21_note: &'static str,
    pub rise_time_s: Option<f64>,
    pub peak_time_s: Option<f64>,
    /// Fraction of the step (0.01 = 1 %).
    pub overshoot: Option<f64>,
    pub settling_time_s: Option<f64>,
    pub energy_motor_j: f64,
    pub energy_recovered_j: f64,
    pub energy_dissipated_j: f64,
    /// energy_motor_j - energy_recovered_j: what the network supplied net, J.
    pub net_energy_j: f64,
    /// energy_recovered_j / energy_motor_j. Above 1 when the run lowers the load (its potential
    /// energy is recovered too), as in a step of payout.
    pub recovered_fraction: f64,
    pub valve_peak_a: f64,
    pub valve_saturated_fraction: f64,
    /// Wall-clock time of the simulation and simulated seconds per wall second (this machine).
    pub wall_time_s: f64,
    pub realtime_factor: f64,
    /// What the winch did over the whole run, start-up included.
    pub winch: WinchJson,
    /// The process group's timing and safety record (`ahc run` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub timing: Option<serde_json::Value>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub group: Option<serde_json::Value>,
}

/// `winch` of `summary.json`: the whole run against the winch's limits (issue 25).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct WinchJson {
    /// Largest |drum speed|, rad/s; the rated top speed n_max, rad/s; ticks above it.
    pub speed_peak_rad_s: f64,
    pub n_max_rad_s: f64,
    pub ticks_over_n_max: u64,
    /// Least and largest rope tension, N; ticks below the slack limit `t_min`, N.
    pub tension_min_n: f64,
    pub tension_max_n: f64,
    pub t_min_n: f64,
    pub slack_ticks: u64,
    /// Safe-state episodes by cause over the whole run (the winch envelope's trips among them:
    /// `overspeed`, `slack_rope`, `overload`, `piston_at_stop`).
    pub safe_episodes: std::collections::BTreeMap<String, u32>,
    /// Ticks the winch's bounds cut the command (speed governor, tension floor).
    pub winch_cuts: u64,
    /// The compensation window: ticks the reference was held at its edge, and its alarms.
    pub window_ticks: u64,
    pub window_alarms: u64,
    /// The winch-speed set-point's largest change from one row to the next, and its median
    /// change (to a factor 1.16), rad/s: a spiky actuator at a glance (issue 27). (0 when
    /// read from a record written before them.)
    #[serde(default)]
    pub set_point_step_max_rad_s: f64,
    #[serde(default)]
    pub set_point_step_median_rad_s: f64,
}

impl WinchJson {
    pub fn new(s: &Summary) -> Self {
        let w = &s.winch;
        Self {
            speed_peak_rad_s: w.speed_peak_rad_s,
            n_max_rad_s: w.n_max_rad_s,
            ticks_over_n_max: w.ticks_over_n_max,
            tension_min_n: w.tension_min_n,
            tension_max_n: w.tension_max_n,
            t_min_n: w.t_min_n,
            slack_ticks: w.slack_ticks,
            safe_episodes: s
                .safe_episodes
                .iter()
                .map(|(k, v)| ((*k).into(), *v))
                .collect(),
            winch_cuts: s.winch_cuts,
            window_ticks: s.window_ticks,
            window_alarms: s.window_alarms,
            set_point_step_max_rad_s: w.set_point_steps.max,
            set_point_step_median_rad_s: w.set_point_steps.median(),
        }
    }
}

/// `heave_estimate` of `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct EstimateJson {
    pub estimator: String,
    /// RMS error of the estimate against the truth, m; its largest error, m.
    pub rms_error_m: f64,
    pub max_error_m: f64,
    /// The lag that best aligns the estimate with the truth, s (positive: late).
    pub lag_s: f64,
    /// The heave predicted `predict_s` ahead against the truth at that time.
    pub predict_s: f64,
    pub predicted_rms_error_m: Option<f64>,
    pub predicted_lag_s: Option<f64>,
}

impl EstimateJson {
    pub fn new(
        estimator: &str,
        e: &ahc_metrics::EstimateStats,
        predict_s: f64,
        p: Option<&ahc_metrics::EstimateStats>,
    ) -> Self {
        Self {
            estimator: estimator.into(),
            rms_error_m: e.rms_error_m,
            max_error_m: e.max_error_m,
            lag_s: e.lag_s,
            predict_s,
            predicted_rms_error_m: p.map(|p| p.rms_error_m),
            predicted_lag_s: p.map(|p| p.lag_s),
        }
    }
}

impl SummaryJson {
    pub fn new(
        scenario: &str,
        controller: &str,
        duration_s: f64,
        eval_start_s: f64,
        s: &Summary,
        wall_time_s: f64,
    ) -> Self {
        let c = &s.compensation;
        Self {
            scenario: scenario.into(),
            controller: controller.into(),
            duration_s,
            eval_start_s,
            ticks: s.ticks,
            truth_known: true,
            zeta: Some(c.zeta),
            delta_max_m: Some(c.delta_max_m),
            zeta_measured: s.compensation_measured.unwrap_or(*c).zeta,
            delta_max_measured_m: s.compensation_measured.unwrap_or(*c).delta_max_m,
            heave_estimate: None,
            safe_state_ticks: s.safe_state_ticks,
            rms_load_m: c.rms_load_m,
            rms_heave_m: c.rms_heave_m,
            heave_peak_m: c.heave_peak_m,
            zeta_eq21_literal: c.zeta_eq21_literal,
            zeta_eq21_note: "eq. 21 read literally divides by the heave at every zero crossing; secondary figure, use zeta",
            rise_time_s: s.step.map(|x| x.rise_time_s),
            peak_time_s: s.step.map(|x| x.peak_time_s),
            overshoot: s.step.map(|x| x.overshoot),
            settling_time_s: s.step.map(|x| x.settling_time_s),
            energy_motor_j: s.energy_motor_j,
            energy_recovered_j: s.energy_recovered_j,
            energy_dissipated_j: s.energy_dissipated_j,
            net_energy_j: s.energy_motor_j - s.energy_recovered_j,
            recovered_fraction: if s.energy_motor_j > 0.0 {
                s.energy_recovered_j / s.energy_motor_j
            } else {
                0.0
            },
            valve_peak_a: s.valve_peak_a,
            valve_saturated_fraction: s.valve_saturated_fraction,
            winch: WinchJson::new(s),
            wall_time_s,
            realtime_factor: duration_s / wall_time_s.max(1e-9),
            timing: None,
            group: None,
        }
    }

    /// A run with no true heave (a live unit): the scores against it are unknown.
    pub fn without_truth(mut self) -> Self {
        self.truth_known = false;
        self.zeta = None;
        self.delta_max_m = None;
        self
    }

    pub fn write(&self, dir: &Path) -> Result<PathBuf, ReportError> {
        let path = dir.join("summary.json");
        let mut text = serde_json::to_string_pretty(self).expect("a summary always serialises");
        text.push('\n');
        write_reserved(&path, text.as_bytes())?;
        Ok(path)
    }
}

#[cfg(test)]
mod trace_tests {
    use super::*;

    /// Issue 25 item 6: a run folder on a disk that fills up still gets its summary, written
    /// over the room reserved at the start. On a 2 MB tmpfs of its own (root mounts it, as CI
    /// runs; elsewhere the test says it was skipped).
    #[test]
    fn a_reserved_summary_is_written_on_a_full_disk() {
        let dir = std::env::temp_dir().join(format!("ahc-full-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mounted = std::process::Command::new("mount")
            .args(["-t", "tmpfs", "-o", "size=2m", "tmpfs"])
            .arg(&dir)
            .status()
            .is_ok_and(|s| s.success());
        if !mounted {
            eprintln!("skipped: could not mount a tmpfs (needs root)");
            return;
        }
        let summary = dir.join("summary.json");
        reserve(&summary, SUMMARY_RESERVE).unwrap();
        let placeholder: serde_json::Value =
            serde_json::from_slice(&std::fs::read(&summary).unwrap()).unwrap();
        assert_eq!(placeholder["state"], "reserved");
        // Fill the rest of the disk.
        let filler = vec![0u8; 4 << 20];
        assert!(std::fs::write(dir.join("filler"), &filler).is_err());
        let text = br#"{"complete": false, "record_error": "disk full"}"#;
        assert!(
            write_atomic(&dir.join("other.json"), text).is_err(),
            "the disk is full"
        );
        let written = write_reserved(&summary, text);
        let back = std::fs::read(&summary);
        let _ = std::process::Command::new("umount").arg(&dir).status();
        written.unwrap();
        assert_eq!(back.unwrap(), text);
    }

    /// A disk that fills up (`/dev/full` stands in for it): the writer stops, says why, counts
    /// the rows it could not keep, and what it wrote before stays whole rows.
    #[test]
    fn a_full_disk_stops_the_trace_not_the_caller() {
        let dir = std::env::temp_dir().join(format!("ahc-trace-full-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut w = TraceWriter::create(&dir).unwrap();
        let row = TraceRow {
            t_s: 0.001,
            ..Default::default()
        };
        for _ in 0..10 {
            w.row(&row);
        }
        w.flush();
        assert!(w.failure().is_none());
        let Ok(full) = std::fs::OpenOptions::new().write(true).open("/dev/full") else {
            return; // no /dev/full on this system
        };
        w.file = full;
        for _ in 0..5 {
            w.row(&row);
        }
        w.flush();
        assert!(w.failure().is_some_and(|e| e.contains("trace.csv.tmp")));
        w.row(&row);
        assert_eq!(w.rows_lost, 6);
        let kept = std::fs::read_to_string(dir.join("trace.csv.tmp")).unwrap();
        assert_eq!(kept.lines().count(), 11, "{kept}");
        assert!(kept.ends_with('\n'));
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[cfg(test)]
mod view_tests {
    use super::*;

    #[test]
    fn a_salvaged_summary_reads_back_with_what_it_has() {
        let text = r#"{"duration_s": 12.5, "group": {"complete": false, "ended": "the monitor was killed", "rows_in_trace": 12000, "last_status": {}}}"#;
        let v: SummaryView = serde_json::from_str(text).unwrap();
        assert_eq!((v.zeta, v.duration_s, v.truth_known), (None, 12.5, None));
        let g = v.group.unwrap();
        assert_eq!(g.ended.as_deref(), Some("the monitor was killed"));
        assert_eq!((g.rows_in_trace, g.complete), (Some(12000), Some(false)));
        assert!(v.timing.is_none());
    }

    #[test]
    fn heat_map_has_a_cell_per_grid_point() {
        let map = heatmap::HeatMap {
            title: "ζ".into(),
            rows: vec!["1 m".into(), "0.5 m".into()],
            row_axis: "Hs".into(),
            cols: vec!["6 s".into(), "8 s".into(), "10 s".into()],
            col_axis: "Tp".into(),
            values: vec![
                vec![Some(0.9), None, Some(0.99)],
                vec![Some(0.5), Some(0.8), Some(1.0)],
            ],
            text: vec![vec!["90 %".into(), "—".into(), "99 %".into()]; 2],
            flags: vec![vec!["S".into(), String::new(), "<X>".into()]; 2],
            good: 1.0,
            bad: 0.8,
        };
        let svg = heatmap::render(&[map], "a note\nand another");
        assert_eq!(svg.matches("<rect").count(), 1 + 6);
        // No value: grey; the flags are escaped.
        assert!(
            svg.contains("#bbbbbb") && svg.contains("&lt;X&gt;"),
            "{svg}"
        );
        assert!(svg.contains("a note") && svg.contains("and another"));
    }
}
