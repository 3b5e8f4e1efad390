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
    let r = match RunRecord::read(out) {
        Ok(r) => r,
        Err(e) => return ahc_log::warn!("summary.json unreadable: {e}"),
    };
    println!("ahc run: run folder {}", out.display());
    let nan = |v: Option<f64>| v.unwrap_or(f64::NAN);
    match &r.scores {
        Some(s) if s.zeta.is_some() => println!(
            "  ζ = {:.2} %, Δmax = {:.4} m over {:.1} s",
            100.0 * nan(s.zeta),
            nan(s.delta_max_m),
            r.duration_s
        ),
        Some(s) if !r.truth_known => println!(
            "  ζ against the true heave: unknown (heave from a unit: the group has only what it measured); against the measured heave ζ = {:.2} %, Δmax = {:.4} m over {:.1} s",
            100.0 * nan(s.zeta_measured),
            nan(s.delta_max_measured_m),
            r.duration_s
        ),
        _ if r.duration_s < r.eval_start_s => println!(
            "  ζ and Δmax: none, the run ended ({:.1} s) before the evaluation window (from {} s)",
            r.duration_s, r.eval_start_s
        ),
        _ => println!("  ζ and Δmax: none (no evaluated samples: see summary.json)"),
    }
    if let (Some(w), Some(s)) = (&r.winch, &r.scores) {
        crate::sim::print_winch(w, s.valve_peak_a);
    }
    if let Some(t) = &r.timing {
        let w = &t.wake_lateness;
        println!(
            "  controller wake-up lateness p50 {:.1} µs, p99 {:.1} µs, p99.9 {:.1} µs, max {:.1} µs; overruns {}; wake-ups > 500 µs {}",
            nan(w.p50_us),
            nan(w.p99_us),
            nan(w.p99_9_us),
            nan(w.max_us),
            t.overruns,
            t.wakeups_over_500us
        );
    }
    let Some(g) = &r.group else { return };
    if let Some(why) = &g.ended {
        let rows = g.rows_in_trace.map_or("?".into(), |n| n.to_string());
        println!("  INCOMPLETE run ({why}): {rows} rows kept in trace.csv");
    }
    let Some(rec) = &g.recorded else { return };
    if !g.complete {
        println!(
            "  INCOMPLETE run: {} of {} ticks recorded",
            rec.rows_recorded, rec.ticks_planned
        );
    }
    if rec.plant_brake_tick.is_some() || rec.controller_safe_state_tick.is_some() {
        let tick = |v: Option<u64>| v.map_or("none".to_string(), |t| format!("tick {t}"));
        println!(
            "  safe state: controller {}, plant brake {} (first occurrence)",
            tick(rec.controller_safe_state_tick),
            tick(rec.plant_brake_tick)
        );
    }
}
