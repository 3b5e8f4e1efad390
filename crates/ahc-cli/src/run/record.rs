//! The run's end on the launcher's side: a record salvaged after the monitor's death, the
//! closing lines.

use anyhow::Result;
use std::path::Path;

/// Whether the monitor wrote its whole record (`status.json` says `finished`, the last thing it
/// writes after `summary.json`).
pub fn written(out: &Path) -> bool {
    std::fs::read_to_string(out.join("status.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .is_some_and(|s| s["state"] == "finished")
}

/// After the monitor's death: `trace.csv.tmp` (whole rows, flushed every second) becomes
/// `trace.csv`, and `summary.json` is written from the monitor's last `status.json`, with
/// `complete: false` and why the run ended. Both by write-then-rename.
pub fn salvage_record(out: &Path, why: &str) -> Result<String> {
    let tmp = out.join("trace.csv.tmp");
    let rows = if tmp.exists() {
        let text = std::fs::read_to_string(&tmp)?;
        std::fs::rename(&tmp, out.join("trace.csv"))?;
        text.lines().count().saturating_sub(1)
    } else {
        0
    };
    let mut status: serde_json::Value = std::fs::read_to_string(out.join("status.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or_else(|| serde_json::json!({}));
    let t_s = status.get("t_s").and_then(|v| v.as_f64()).unwrap_or(0.0);
    let group = serde_json::json!({
        "complete": false,
        "ended": why,
        "rows_in_trace": rows,
        "last_status": status.take(),
    });
    let summary = serde_json::json!({ "duration_s": t_s, "group": group });
    ahc_report::write_atomic(
        &out.join("summary.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    Ok(format!(
        "record salvaged: {rows} rows in trace.csv (up to t = {t_s:.1} s), summary.json marked incomplete"
    ))
}

pub fn print_headline(text: &str, out: &Path) {
    let Ok(s) = serde_json::from_str::<ahc_report::SummaryView>(text) else {
        ahc_log::warn!("summary.json unreadable");
        return;
    };
    let nan = |v: Option<f64>| v.unwrap_or(f64::NAN);
    println!("ahc run: run folder {}", out.display());
    match s.zeta {
        Some(z) => println!(
            "  ζ = {:.2} %, Δmax = {:.4} m over {:.1} s",
            100.0 * z,
            nan(s.delta_max_m),
            s.duration_s
        ),
        None if s.truth_known == Some(false) => println!(
            "  ζ against the true heave: unknown (heave from a unit: the group has only what it measured); against the measured heave ζ = {:.2} %, Δmax = {:.4} m over {:.1} s",
            100.0 * nan(s.zeta_measured),
            nan(s.delta_max_measured_m),
            s.duration_s
        ),
        None if s.duration_s < s.eval_start_s => println!(
            "  ζ and Δmax: none, the run ended ({:.1} s) before the evaluation window (from {} s)",
            s.duration_s, s.eval_start_s
        ),
        None => println!("  ζ and Δmax: none (no evaluated samples: see summary.json)"),
    }
    if let Some(w) = &s.winch {
        crate::sim::print_winch(w, s.valve_peak_a.unwrap_or(f64::NAN));
    }
    if let Some(t) = &s.timing {
        let w = &t.wake_lateness;
        println!(
            "  controller wake-up lateness p50 {:.1} µs, p99 {:.1} µs, p99.9 {:.1} µs, max {:.1} µs; overruns {}; wake-ups > 500 µs {}",
            nan(w.p50_us),
            nan(w.p99_us),
            nan(w.p99_9_us),
            nan(w.max_us),
            t.overruns.unwrap_or(0),
            t.wakeups_over_500us.unwrap_or(0)
        );
    }
    let Some(g) = &s.group else { return };
    let count = |v: Option<u64>| v.map_or("?".to_string(), |n| n.to_string());
    if let Some(why) = &g.ended {
        println!(
            "  INCOMPLETE run ({why}): {} rows kept in trace.csv",
            count(g.rows_in_trace)
        );
    } else if g.complete == Some(false) {
        println!(
            "  INCOMPLETE run: {} of {} ticks recorded",
            count(g.rows_recorded),
            count(g.ticks_planned)
        );
    }
    if g.plant_brake_tick.is_some() || g.controller_safe_state_tick.is_some() {
        let tick = |v: Option<u64>| v.map_or("none".to_string(), |t| format!("tick {t}"));
        println!(
            "  safe state: controller {}, plant brake {} (first occurrence)",
            tick(g.controller_safe_state_tick),
            tick(g.plant_brake_tick)
        );
    }
}
