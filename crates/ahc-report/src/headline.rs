//! A run's headline: the lines `ahc sim` and `ahc run` print at its end, from its record
//! (`summary.json`), so that a spiky or tripped run is visible without opening a file. One
//! description for both commands; they print what these return.

use crate::record::{RunRecord, Vessel, Winch};
use std::path::Path;

/// `ahc sim`'s closing lines: the scores, the run's speed, the unit's telegrams (`telegrams`:
/// the receiving chain's report, if a unit was modelled), a step's figures, the energy, the
/// folder.
pub fn sim(r: &RunRecord, telegrams: Option<&str>, out: &Path) -> Vec<String> {
    let mut l = scores(r);
    let Some(s) = &r.scores else { return l };
    l.push(format!(
        "{} with {}: {:.0} s simulated in {:.2} s ({:.0}x real time)",
        r.scenario, r.controller, r.duration_s, s.wall_time_s, s.realtime_factor
    ));
    if let Some(t) = telegrams {
        l.push(format!("  telegrams: {t}"));
    }
    if let (Some(r), Some(p), Some(o), Some(st)) =
        (s.rise_time_s, s.peak_time_s, s.overshoot, s.settling_time_s)
    {
        l.push(format!(
            "  step: rise {r:.3} s, peak {p:.3} s, overshoot {:.2} %, settling (5 %) {st:.3} s",
            100.0 * o
        ));
    }
    l.push(format!(
        "  energy: {:.1} kJ drawn (motor), {:.1} kJ recovered (pump), {:.0} % recovered",
        s.energy_motor_j / 1e3,
        s.energy_recovered_j / 1e3,
        100.0 * s.recovered_fraction
    ));
    l.push(format!("  run folder: {}", out.display()));
    l
}

/// ζ and Δmax against the true heave and, where the controller saw a measured one, against
/// that; the vessel's naive twin; the winch over the whole run.
fn scores(r: &RunRecord) -> Vec<String> {
    let Some(s) = &r.scores else {
        return Vec::new();
    };
    let pct = |v: Option<f64>| v.map_or("—".into(), |z| format!("{:.2} %", 100.0 * z));
    let m = |v: Option<f64>| v.map_or("—".into(), |d| format!("{d:.4} m"));
    let mut l = match (s.zeta, s.delta_max_m) {
        (Some(z), Some(d)) => vec![
            format!(
                "  compensation rate zeta   {:.2} %   (against the true heave, from t = {} s)",
                100.0 * z,
                r.eval_start_s
            ),
            format!("  max load error Δmax      {d:.4} m"),
        ],
        _ => vec!["  compensation rate zeta   unknown: no true heave on a live unit".into()],
    };
    l.extend(r.vessel.iter().flat_map(vessel));
    l.extend(r.winch.iter().flat_map(|w| winch(w, s.valve_peak_a)));
    let measured = format!(
        "  against the measured heave: zeta {}, Δmax {}",
        pct(s.zeta_measured),
        m(s.delta_max_measured_m)
    );
    if let Some(e) = &r.heave_estimate {
        l.push(measured);
        let predicted = match e.predicted_rms_error_m {
            Some(p) => format!(
                "; predicted {:.0} ms ahead: rms error {:.1} mm",
                1e3 * e.predict_s,
                1e3 * p
            ),
            None => String::new(),
        };
        l.push(format!(
            "  heave estimate ({}): rms error {:.1} mm, lag {:.1} ms{predicted}",
            e.estimator,
            1e3 * e.rms_error_m,
            1e3 * e.lag_s,
        ));
    } else if !r.truth_known {
        l.push(measured);
    }
    l
}

/// Where the load hangs, and the naive twin's scores beside the run's.
fn vessel(v: &Vessel) -> Vec<String> {
    let [x, y, z] = v.sheave_m;
    let arm = match v.lever_arm.as_str() {
        "receiver" => "the unit's heave, roll and pitch taken to the sheave by the receiver",
        "unit" => "the unit reports at the sheave",
        _ => "none, the MRU's heave used at the sheave",
    };
    let mut l = vec![format!(
        "  vessel: waves at {:.0}° to the bow, sheave at x {x} m, y {y} m, z {z} m; lever arm: {arm}",
        v.wave_heading_deg,
    )];
    if let (Some(zeta), Some(d)) = (v.naive_zeta, v.naive_delta_max_m) {
        l.push(format!(
            "  the MRU's heave used at the sheave instead: zeta {:.2} %, Δmax {d:.4} m (same sea, same window)",
            100.0 * zeta
        ));
    }
    l
}

/// The whole run against the winch's limits, start-up included: a runaway or a slack rope
/// before the scored window shows here whatever ζ says; the actuator's peak and largest step
/// against the run's own median.
pub fn winch(w: &Winch, valve_peak_a: f64) -> Vec<String> {
    let trips: Vec<String> = w
        .safe_episodes
        .iter()
        .filter(|(_, n)| **n > 0)
        .map(|(k, n)| format!("{k} {n}"))
        .collect();
    let trips = match trips.is_empty() {
        true => "none".into(),
        false => trips.join(", "),
    };
    let mut l = vec![format!(
        "  winch, whole run: peak {:.1} rad/s ({:.2} n_max, {} ticks over), tension {:.0}-{:.0} N ({} ticks slack); safe-state episodes: {trips}",
        w.speed_peak_rad_s,
        w.speed_peak_rad_s / w.n_max_rad_s,
        w.ticks_over_n_max,
        w.tension_min_n,
        w.tension_max_n,
        w.slack_ticks,
    )];
    if w.winch_cuts > 0 || w.window_alarms > 0 {
        l.push(format!(
            "  winch envelope: {} ticks cut by its bounds; compensation window: {} alarm(s), {} ticks at its edge",
            w.winch_cuts, w.window_alarms, w.window_ticks
        ));
    }
    let (step, median) = (w.set_point_step_max_rad_s, w.set_point_step_median_rad_s);
    let against = match median > 0.0 {
        true => format!("{:.0}× the median", step / median),
        false => "no median".into(),
    };
    l.push(format!(
        "  actuator: valve peak {:.3} mA; winch-speed set-point step largest {step:.3} rad/s, median {median:.2e} rad/s ({against})",
        1e3 * valve_peak_a,
    ));
    l
}

/// `ahc run`'s closing lines: the scores (or why there are none), the winch, the controller's
/// timing, an incomplete run's account, the first safe state.
pub fn group(r: &RunRecord, out: &Path) -> Vec<String> {
    let mut l = vec![format!("ahc run: run folder {}", out.display())];
    let nan = |v: Option<f64>| v.unwrap_or(f64::NAN);
    l.push(match &r.scores {
        Some(s) if s.zeta.is_some() => format!(
            "  ζ = {:.2} %, Δmax = {:.4} m over {:.1} s",
            100.0 * nan(s.zeta),
            nan(s.delta_max_m),
            r.duration_s
        ),
        Some(s) if !r.truth_known => format!(
            "  ζ against the true heave: unknown (heave from a unit: the group has only what it measured); against the measured heave ζ = {:.2} %, Δmax = {:.4} m over {:.1} s",
            100.0 * nan(s.zeta_measured),
            nan(s.delta_max_measured_m),
            r.duration_s
        ),
        _ if r.duration_s < r.eval_start_s => format!(
            "  ζ and Δmax: none, the run ended ({:.1} s) before the evaluation window (from {} s)",
            r.duration_s, r.eval_start_s
        ),
        _ => "  ζ and Δmax: none (no evaluated samples: see summary.json)".into(),
    });
    if let (Some(w), Some(s)) = (&r.winch, &r.scores) {
        l.extend(winch(w, s.valve_peak_a));
    }
    if let Some(t) = &r.timing {
        let w = &t.wake_lateness;
        l.push(format!(
            "  controller wake-up lateness p50 {:.1} µs, p99 {:.1} µs, p99.9 {:.1} µs, max {:.1} µs; overruns {}; wake-ups > 500 µs {}",
            nan(w.p50_us),
            nan(w.p99_us),
            nan(w.p99_9_us),
            nan(w.max_us),
            t.overruns,
            t.wakeups_over_500us
        ));
    }
    l.extend(group_account(r));
    l
}

/// An incomplete run's account and the first safe state, from the group's part of the record.
fn group_account(r: &RunRecord) -> Vec<String> {
    let mut l = Vec::new();
    let Some(g) = &r.group else { return l };
    if let Some(why) = &g.ended {
        let rows = g.rows_in_trace.map_or("?".into(), |n| n.to_string());
        l.push(format!(
            "  INCOMPLETE run ({why}): {rows} rows kept in trace.csv"
        ));
    }
    let Some(rec) = &g.recorded else { return l };
    if !g.complete {
        l.push(format!(
            "  INCOMPLETE run: {} of {} ticks recorded",
            rec.rows_recorded, rec.ticks_planned
        ));
    }
    if rec.plant_brake_tick.is_some() || rec.controller_safe_state_tick.is_some() {
        let tick = |v: Option<u64>| v.map_or("none".to_string(), |t| format!("tick {t}"));
        l.push(format!(
            "  safe state: controller {}, plant brake {} (first occurrence)",
            tick(rec.controller_safe_state_tick),
            tick(rec.plant_brake_tick)
        ));
    }
    l
}
