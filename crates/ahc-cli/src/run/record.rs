//! The run's end on the launcher's side: a record salvaged after the monitor's death, the
//! closing lines.

use ahc_report::record::{Group, RunOf, RunRecord, Status};
use anyhow::Result;
use std::path::Path;

/// Whether the monitor wrote its whole record (`status.json` says `finished`, the last thing it
/// writes after `summary.json`).
pub fn written(out: &Path) -> bool {
    Status::read(out).is_some_and(|s| s.state == "finished")
}

/// After the monitor's death: `trace.csv.tmp` (whole rows, flushed every second) becomes
/// `trace.csv`, and `summary.json` is written from the monitor's last `status.json`, with
/// `complete: false` and why the run ended. Both by write-then-rename.
pub fn salvage_record(out: &Path, of: &RunOf, why: &str) -> Result<String> {
    let tmp = out.join("trace.csv.tmp");
    let rows = if tmp.exists() {
        let text = std::fs::read_to_string(&tmp)?;
        std::fs::rename(&tmp, out.join("trace.csv"))?;
        text.lines().count().saturating_sub(1)
    } else {
        0
    };
    let status = Status::read(out);
    let t_s = status.as_ref().and_then(|s| s.t_s).unwrap_or(0.0);
    let group = Group {
        complete: false,
        ended: Some(why.into()),
        rows_in_trace: Some(rows as u64),
        last_status: status,
        recorded: None,
    };
    let of = RunOf {
        duration_s: t_s,
        ..of.clone()
    };
    RunRecord::salvaged(&of, Some(group)).write(out)?;
    Ok(format!(
        "record salvaged: {rows} rows in trace.csv (up to t = {t_s:.1} s), summary.json marked incomplete"
    ))
}

pub fn print_headline(out: &Path) {
    match RunRecord::read(out) {
        Ok(r) => ahc_report::headline::group(&r, out)
            .iter()
            .for_each(|l| println!("{l}")),
        Err(e) => ahc_log::warn!("summary.json unreadable: {e}"),
    }
}
