//! Writing a run folder: `trace.csv` (1 kHz, header row, SI), `summary.json`, `plot.svg`.
//! Files are written to a temporary name and renamed, so a folder never holds a half-written file.

pub mod envelope;
pub mod hdr;
pub mod headline;
pub mod heatmap;
pub mod page;
pub mod record;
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

use ahc_record::{Plot, TraceRow};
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
    /// A vessel's trace: the ship's columns after the others.
    ship: bool,
    /// An operated run's trace: the operator's payout after those.
    operated: bool,
}

/// Rows are written out when this much is buffered (and at every flush).
const TRACE_BUFFER: usize = 1 << 20;

impl TraceWriter {
    /// Rows go to `trace.csv.tmp` until [`TraceWriter::finish`] renames it `trace.csv`; `ship`:
    /// a vessel's run, with [`TraceRow::CSV_SHIP_COLUMNS`]; `operated`: a run with operator's
    /// requests, with [`TraceRow::CSV_OPERATED_COLUMNS`].
    pub fn create(dir: &Path, ship: bool, operated: bool) -> Result<Self, ReportError> {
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
            ship,
            operated,
        };
        w.buf.extend_from_slice(TraceRow::CSV_HEADER.as_bytes());
        if ship {
            w.buf
                .extend_from_slice(TraceRow::CSV_SHIP_COLUMNS.as_bytes());
        }
        if operated {
            w.buf
                .extend_from_slice(TraceRow::CSV_OPERATED_COLUMNS.as_bytes());
        }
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
        if self.ship {
            self.line.pop(); // the newline
            let s = r.ship.unwrap_or_default();
            let _ = writeln!(
                self.line,
                ",{:?},{:?},{:?}",
                s.roll_rad, s.pitch_rad, s.heave_mru_m
            );
        }
        if self.operated {
            self.line.pop();
            let _ = writeln!(
                self.line,
                ",{:?},{:?},{:?}",
                r.payout_set_m, r.load_set_m, r.tension_set_n
            );
        }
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
        let mut w = TraceWriter::create(&dir, false, false).unwrap();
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
