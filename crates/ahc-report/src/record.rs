//! `summary.json` and `status.json`, typed (issue 26 item 4): the run record that `ahc sim` and
//! the monitor write and that the report page, `ahc bench` and `ahc run`'s closing lines read
//! back. One type serves both sides, so a key cannot be written under one name and read under
//! another; its JSON Schema, generated from these types (`schemars`), is
//! `docs/run-record.schema.json`, held to them by a test.
//!
//! Units are in the names (`_m`, `_s`, `_us`, `_ns`, `_j`, `_a`, `_n`, `_rad_s`); a fraction is
//! 0-1. A figure that is `null` is unknown (no evaluated sample, no truth), never 0: a figure is
//! written through [`finite`], since JSON has no NaN.

use ahc_record::Summary;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The record's type and version, in its `schema` key. A reader refuses another version
/// ([`RunRecord::read`]).
pub const SCHEMA: &str = "ahc.run-record.v1";

/// `summary.json`: one run, start-up included; its scores over the evaluation window.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct RunRecord {
    /// [`SCHEMA`].
    pub schema: String,
    /// The scenario's name.
    pub scenario: String,
    /// The controller's name at the start (`adrc`, `pid-overshoot`, a file's stem).
    pub controller: String,
    /// Simulated time the record covers, s (a run stopped early: up to its stop).
    pub duration_s: f64,
    /// Start of the evaluation window, s.
    pub eval_start_s: f64,
    /// Whether the ship's true heave is known (simulation, a modelled unit, a recording); with a
    /// live unit on a vessel it is not, and `zeta` and `delta_max_m` are null.
    pub truth_known: bool,
    /// The scores (absent in a record the launcher salvaged after the monitor's death).
    #[serde(flatten)]
    pub scores: Option<Scores>,
    /// The heave estimate and the predicted heave against the truth (a unit, modelled or
    /// replayed, with a truth).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heave_estimate: Option<Estimate>,
    /// What the winch did over the whole run, start-up included.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub winch: Option<Winch>,
    /// The vessel and what its geometry is worth (a vessel scenario under `ahc sim`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vessel: Option<Vessel>,
    /// The controller's timing (`ahc run` in realtime).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub timing: Option<Timing>,
    /// The process group's record (`ahc run`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub group: Option<Group>,
}

/// The scores of a run (`summary.json`'s top level).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Scores {
    /// Ticks (1 ms) run.
    pub ticks: u64,
    /// Compensation rate 1 − RMS(load)/RMS(heave) over the evaluation window, against the *true*
    /// heave (the load's height in the earth frame).
    pub zeta: Option<f64>,
    /// Largest |load position| over the evaluation window, m (eq. 22), against the true heave.
    pub delta_max_m: Option<f64>,
    /// ζ against the heave the controller got (what a vessel can compute).
    pub zeta_measured: Option<f64>,
    /// Δmax against the heave the controller got, m.
    pub delta_max_measured_m: Option<f64>,
    /// Ticks in the controller's safe state (the brake asked for).
    pub safe_state_ticks: u64,
    /// RMS of the load's position (earth frame) over the evaluation window, m.
    pub rms_load_m: Option<f64>,
    /// RMS of the true heave over the evaluation window, m.
    pub rms_heave_m: Option<f64>,
    /// Largest |heave| over the evaluation window, m.
    pub heave_peak_m: Option<f64>,
    /// Eq. 21 taken literally; see `zeta_eq21_note`.
    pub zeta_eq21_literal: Option<f64>,
    /// Why `zeta_eq21_literal` is a secondary figure.
    pub zeta_eq21_note: String,
    /// Step response (a step scenario; times from the step): rise time 10-90 %, s.
    pub rise_time_s: Option<f64>,
    /// Step response: time of the peak, s.
    pub peak_time_s: Option<f64>,
    /// Step response: overshoot, fraction of the step.
    pub overshoot: Option<f64>,
    /// Step response: settling time into a 5 % band (the paper's), s.
    pub settling_time_s: Option<f64>,
    /// Energy the motor took from the network in motor mode, J.
    pub energy_motor_j: f64,
    /// Energy returned to the network in pump mode, J.
    pub energy_recovered_j: f64,
    /// Energy dissipated in the unit and the rope, J.
    pub energy_dissipated_j: f64,
    /// `energy_motor_j` − `energy_recovered_j`: what the network supplied net, J.
    pub net_energy_j: f64,
    /// `energy_recovered_j` / `energy_motor_j`. Above 1 when the run lowers the load (its
    /// potential energy is recovered too), as in a step of payout.
    pub recovered_fraction: f64,
    /// Largest |valve current| commanded, A.
    pub valve_peak_a: f64,
    /// Fraction of ticks with the valve current at its limit I_max.
    pub valve_saturated_fraction: f64,
    /// Wall-clock time of the run, s (this machine).
    pub wall_time_s: f64,
    /// Simulated seconds per wall second (1 for a realtime group).
    pub realtime_factor: f64,
}

/// `winch`: the whole run against the winch's limits (issue 25).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Winch {
    /// Largest |drum speed|, rad/s.
    pub speed_peak_rad_s: f64,
    /// The rated top speed n_max, rad/s.
    pub n_max_rad_s: f64,
    /// Ticks with |drum speed| above n_max.
    pub ticks_over_n_max: u64,
    /// Least rope tension, N.
    pub tension_min_n: f64,
    /// Largest rope tension, N.
    pub tension_max_n: f64,
    /// The slack-rope limit `t_min`, N.
    pub t_min_n: f64,
    /// Ticks with the tension below `t_min`.
    pub slack_ticks: u64,
    /// Safe-state episodes by cause over the whole run (the winch envelope's trips among them:
    /// `overspeed`, `slack_rope`, `overload`, `piston_at_stop`).
    pub safe_episodes: BTreeMap<String, u32>,
    /// Ticks the winch's bounds cut the command (speed governor, tension floor).
    pub winch_cuts: u64,
    /// Ticks the outer reference was held at the compensation window's edge (±4 m).
    pub window_ticks: u64,
    /// Alarms of the compensation window (the reference reaching its edge).
    pub window_alarms: u64,
    /// The winch-speed set-point's largest change from one row to the next, rad/s: with the
    /// median beside it, a spiky actuator at a glance (issue 27).
    pub set_point_step_max_rad_s: f64,
    /// The set-point's median change from one row to the next (to a factor 1.16), rad/s.
    pub set_point_step_median_rad_s: f64,
}

/// `vessel`: where the load hangs on the ship, and the same run with the MRU's own heave used at
/// the sheave, as if the two were one point (the naive baseline).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Vessel {
    /// Where the waves go against the bow, deg (180 head seas, 90 beam seas from starboard).
    pub wave_heading_deg: f64,
    /// The MRU's mounting point, ship frame [x forward, y port, z up], m.
    pub mru_m: [f64; 3],
    /// The sheave at the start, ship frame, m.
    pub sheave_m: [f64; 3],
    /// Where the lever arm from the MRU to the sheave was taken into account: `receiver` (the
    /// unit's heave, roll and pitch taken to the sheave), `unit` (its monitoring point set to the
    /// sheave) or `none` (the MRU's heave used at the sheave).
    pub lever_arm: String,
    /// ζ of the naive twin run (the MRU's own heave used at the sheave), against the sheave's
    /// true heave over the same window; null when the run is itself naive, and in the group's
    /// record (`ahc sim` runs the twin).
    pub naive_zeta: Option<f64>,
    /// Δmax of the naive twin run, m.
    pub naive_delta_max_m: Option<f64>,
}

impl Vessel {
    /// A vessel scenario's geometry (`None` for a heave signal), without the naive twin's scores
    /// (`ahc sim` runs the twin; the group does not).
    pub fn of(spec: &ahc_heave::HeaveSpec) -> Option<Self> {
        let v = ahc_heave::VesselSpec::of(spec)?;
        let xyz = |p: ahc_heave::vessel::Point| [p.x_m, p.y_m, p.z_m];
        Some(Self {
            wave_heading_deg: v.wave_heading_deg,
            mru_m: xyz(v.mru),
            sheave_m: xyz(v.sheave),
            lever_arm: v.lever_arm.name().into(),
            naive_zeta: None,
            naive_delta_max_m: None,
        })
    }
}

/// `heave_estimate`: the estimate the controller got against the truth.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Estimate {
    /// The estimator (`kalman`, `oscillators`, `lowpass`).
    pub estimator: String,
    /// RMS error of the estimate against the truth, m.
    pub rms_error_m: f64,
    /// Largest |error| of the estimate against the truth, m.
    pub max_error_m: f64,
    /// The lag that best aligns the estimate with the truth, s (positive: late).
    pub lag_s: f64,
    /// The horizon the controller predicts the heave over, s.
    pub predict_s: f64,
    /// RMS error of the predicted heave against the truth at the predicted time, m.
    pub predicted_rms_error_m: Option<f64>,
    /// The predicted heave's lag against the truth at the predicted time, s.
    pub predicted_lag_s: Option<f64>,
}

/// `timing`: the controller's timing over the run, from its HDR histograms (the run folder's
/// `<metric>.hdr`, `.hgrm` and `.hlog` hold them whole).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Timing {
    /// How late the controller woke against its tick's deadline.
    pub wake_lateness: Percentiles,
    /// Time between two wake-ups.
    pub period: Percentiles,
    /// The tick's work, wake-up to command published.
    pub compute: Percentiles,
    /// The heave sample's time stamp to the command the drive applied.
    pub sensor_to_actuator: Percentiles,
    /// Age of the heave sample the tick used.
    pub heave_age: Percentiles,
    /// Age of the plant sample the tick used.
    pub plant_age: Percentiles,
    /// Ticks whose work ran past the next tick's deadline.
    pub overruns: u64,
    /// Wake-ups later than 500 µs.
    pub wakeups_over_500us: u64,
    /// Which real-time settings took effect (pinned, SCHED_FIFO, mlockall, …).
    pub rt_flags: BTreeMap<String, bool>,
}

impl Timing {
    /// From the six figures in the order of [`crate::hdr::TIMING_METRICS`].
    pub fn new(
        metrics: [Percentiles; 6],
        overruns: u64,
        wakeups_over_500us: u64,
        rt_flags: BTreeMap<String, bool>,
    ) -> Self {
        let [
            wake_lateness,
            period,
            compute,
            sensor_to_actuator,
            heave_age,
            plant_age,
        ] = metrics;
        Self {
            wake_lateness,
            period,
            compute,
            sensor_to_actuator,
            heave_age,
            plant_age,
            overruns,
            wakeups_over_500us,
            rt_flags,
        }
    }
}

/// Percentiles of one timing, µs (null: nothing recorded), and the samples recorded.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Percentiles {
    /// Median, µs.
    pub p50_us: Option<f64>,
    /// 90th percentile, µs.
    pub p90_us: Option<f64>,
    /// 99th percentile, µs.
    pub p99_us: Option<f64>,
    /// 99.9th percentile, µs.
    pub p99_9_us: Option<f64>,
    /// 99.99th percentile, µs.
    pub p99_99_us: Option<f64>,
    /// Largest, µs.
    pub max_us: Option<f64>,
    /// Samples recorded.
    pub count: u64,
}

impl Percentiles {
    /// Of a histogram of ns.
    pub fn of(h: &hdrhistogram::Histogram<u64>) -> Self {
        let us = |ns: u64| (!h.is_empty()).then_some(ns as f64 / 1000.0);
        let q = |p: f64| us(h.value_at_quantile(p));
        Self {
            p50_us: q(0.5),
            p90_us: q(0.9),
            p99_us: q(0.99),
            p99_9_us: q(0.999),
            p99_99_us: q(0.9999),
            max_us: us(h.max()),
            count: h.len(),
        }
    }
}

/// `group`: how the run went as the monitor saw it, or, salvaged by the launcher after the
/// monitor's death, why it ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Group {
    /// Whether every planned tick was recorded (and the trace written whole).
    pub complete: bool,
    /// A salvaged record: why the run ended.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ended: Option<String>,
    /// A salvaged record: the whole rows kept in `trace.csv`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rows_in_trace: Option<u64>,
    /// A salvaged record: the monitor's last `status.json`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub last_status: Option<Status>,
    /// The monitor's record (absent in a salvaged one).
    #[serde(flatten)]
    pub recorded: Option<Recorded>,
}

/// What the monitor recorded of a group's run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Recorded {
    /// `realtime` or `lockstep`.
    pub mode: String,
    /// The group's iceoryx2 service prefix.
    pub prefix: String,
    /// Ticks the run file asks for.
    pub ticks_planned: u64,
    /// Rows written to `trace.csv`.
    pub rows_recorded: u64,
    /// Ticks given up (a sample never came).
    pub rows_missing: u64,
    /// Rows recorded with the command the drive held (the controller skipped the tick).
    pub rows_command_held: u64,
    /// Samples received on each topic.
    pub samples_received: PerTopic,
    /// The group's clock origin, ns (CLOCK_MONOTONIC), sent by the launcher to all four.
    pub t0_ns: u64,
    /// Whether the group had a truth topic (a simulated plant).
    pub truth_known: bool,
    /// The controller's first safe-state tick.
    pub controller_safe_state_tick: Option<u64>,
    /// The controller's safe-state episodes as the record shows them, [from, to) ticks (to:
    /// null while one lasted to the end).
    pub controller_safe_state_episodes: Vec<[Option<u64>; 2]>,
    /// The task's own count of safe-state episodes (the sum of their causes).
    pub controller_safe_state_episode_count: u32,
    /// The count of safe-state episodes the record shows (episodes can begin and end in rows
    /// never recorded).
    pub controller_safe_state_episodes_in_record: u64,
    /// The drive's brake episodes, [from, to) ticks.
    pub plant_brake_episodes: Vec<[Option<u64>; 2]>,
    /// The count of the drive's brake episodes.
    pub plant_brake_episode_count: u64,
    /// The drive's first brake tick.
    pub plant_brake_tick: Option<u64>,
    /// The newest tick of each topic.
    pub last_seq: PerTopic,
    /// Moving windows of the scores, one a second.
    pub windows: Vec<Window>,
    /// Controller changes, in time order.
    pub events: Vec<Event>,
    /// The scores of each stretch under one controller.
    pub segments: Vec<Segment>,
    /// The heave samples by quality.
    pub heave: HeaveQuality,
    /// Why `trace.csv` stopped being written (a full disk).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub record_error: Option<String>,
    /// Rows lost after `trace.csv` stopped being written.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trace_rows_lost: Option<u64>,
    /// Samples the controller found stale.
    pub stale_inputs: u64,
    /// Samples the controller refused as not finite.
    pub rejected_nonfinite: u64,
    /// Samples the controller refused as absurd (beyond the plant's bounds).
    pub rejected_absurd: u64,
    /// Samples the controller refused for their time stamp.
    pub rejected_time: u64,
    /// Commands the drive refused.
    pub plant_rejected_commands: u64,
    /// Ticks the drive ran without a fresh command.
    pub plant_stale_commands: u64,
    /// What the group rode through and what it did not.
    pub ride_through: RideThrough,
}

/// A figure for each of the group's topics (`truth`: null without a truth topic).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct PerTopic {
    /// `<prefix>/heave`: the heave the controller gets (mru-feeder).
    pub heave: Option<u64>,
    /// `<prefix>/truth`: the true heave (mru-feeder, a simulated plant only).
    pub truth: Option<u64>,
    /// `<prefix>/plant`: the winch's sensors (plant-process).
    pub plant: Option<u64>,
    /// `<prefix>/command`: the valve command (rt-controller).
    pub command: Option<u64>,
    /// `<prefix>/telemetry`: the controller's telemetry (rt-controller).
    pub telemetry: Option<u64>,
}

/// The scores of the last `window_s` seconds, at `t_end_s`, s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Window {
    /// End of the window, s.
    pub t_end_s: f64,
    /// Seconds in the window (fewer than 10 at the start).
    pub window_s: u64,
    /// ζ over the window.
    pub zeta: Option<f64>,
    /// Δmax over the window, m.
    pub delta_max_m: Option<f64>,
}

impl From<&ahc_record::Window> for Window {
    fn from(w: &ahc_record::Window) -> Self {
        Self {
            t_end_s: w.t_end_s,
            window_s: w.window_s as u64,
            zeta: finite(w.zeta),
            delta_max_m: finite(w.delta_max_m),
        }
    }
}

/// A controller change (a swap or a retune) as the task made it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Event {
    /// The tick the change took effect at.
    pub tick: u64,
    /// Its time, s.
    pub t_s: f64,
    /// `switch` or `retune`; `operator` or `refused` (an operator's request, `to` its command);
    /// `landed` or `lifted off` (the task's swap to the constant-tension law and back).
    pub kind: String,
    /// The controller before.
    pub from: String,
    /// The controller after (a retune: the controller retuned).
    pub to: String,
    /// `schedule` or `operator`.
    pub requester: String,
    /// The valve current's change over the change's tick, A.
    pub valve_bump_a: f64,
}

/// One stretch under one controller, its scores (null: no evaluated sample in it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Segment {
    /// The controller of the stretch.
    pub controller: String,
    /// Its start, s.
    pub from_s: f64,
    /// Its end, s.
    pub to_s: f64,
    /// ζ over its evaluated samples.
    pub zeta: Option<f64>,
    /// Δmax over its evaluated samples, m.
    pub delta_max_m: Option<f64>,
    /// Its ticks inside the evaluation window.
    pub evaluated_samples: u64,
}

/// The heave samples by quality; the first invalid and the last usable tick; the unit's
/// latency, s, and the telegrams its intake refused.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct HeaveQuality {
    /// Ticks with a good heave.
    pub ticks_good: u64,
    /// Ticks with a degraded heave (the unit's status, a bridged gap).
    pub ticks_degraded: u64,
    /// Ticks with an invalid heave (the controller treats it as missing).
    pub ticks_invalid: u64,
    /// The first tick with an invalid heave.
    pub first_invalid_tick: Option<u64>,
    /// The last tick with a usable heave.
    pub last_usable_tick: Option<u64>,
    /// The unit's latency the estimator compensates, s.
    pub delay_s: f64,
    /// Telegrams the intake refused.
    pub telegrams_rejected: u64,
}

/// `ride_through`: ticks bridged by each process, the controller's safe-state episodes and the
/// drive's brake episodes by cause, the lengths of the gaps in the controller's inputs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct RideThrough {
    /// Ticks each process bridged on its last samples.
    pub bridged_ticks: Bridged,
    /// The controller's safe-state episodes by cause (`no_heave`, `no_plant`, `late_wakeup`,
    /// the winch's trips, …).
    pub controller_safe_state_episodes_by_cause: BTreeMap<String, u32>,
    /// The drive's brake episodes by cause.
    pub plant_brake_episodes_by_cause: BrakeCauses,
    /// The gaps in the controller's inputs by length.
    pub stall_lengths: Vec<StallBin>,
}

/// Ticks each process bridged on its last samples.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Bridged {
    /// Ticks rt-controller ran on its last heave and plant samples.
    #[serde(rename = "rt-controller")]
    pub rt_controller: u64,
    /// Ticks plant-process ran on the set-point buffer (no fresh command).
    #[serde(rename = "plant-process")]
    pub plant_process: u64,
}

/// The drive's brake episodes: its watchdog (no command past the ride-through), or asked for.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct BrakeCauses {
    /// The drive's watchdog: no command past the ride-through.
    pub no_command: u64,
    /// The controller asked for the brake.
    pub requested: u64,
}

/// Gaps of `from_ticks` to `to_ticks` − 1 ticks (to: null, no upper end), and how many.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct StallBin {
    /// The shortest gap in the bin, ticks.
    pub from_ticks: u64,
    /// The bin's end (exclusive), ticks; null: no upper end.
    pub to_ticks: Option<u64>,
    /// Gaps in the bin.
    pub count: u32,
}

/// `status.json`: the monitor's progress while the run goes on (`running`, every second),
/// `finished` once it wrote `summary.json`; `reserved` is the placeholder of a run's start.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Status {
    /// Whether the run was recorded to its end.
    pub complete: bool,
    /// `reserved`, `running` or `finished`.
    pub state: String,
    /// Ticks the run file asks for.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ticks_planned: Option<u64>,
    /// Rows written so far.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rows_recorded: Option<u64>,
    /// Ticks given up so far.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rows_missing: Option<u64>,
    /// Simulated time recorded, s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub t_s: Option<f64>,
    /// The newest moving window of the scores.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub last_window: Option<Window>,
    /// The controller's safe-state episodes so far, [from, to) ticks.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub controller_safe_state_episodes: Option<Vec<[Option<u64>; 2]>>,
    /// The drive's brake episodes so far, [from, to) ticks.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plant_brake_episodes: Option<Vec<[Option<u64>; 2]>>,
    /// The newest tick of each topic.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub last_seq: Option<PerTopic>,
}

impl Status {
    /// The monitor's last word: it wrote `summary.json`.
    pub fn finished(complete: bool) -> Self {
        Self {
            complete,
            state: "finished".into(),
            ..Self::default()
        }
    }

    /// `status.json` of the run folder `dir`, if there is a readable one.
    pub fn read(dir: &Path) -> Option<Self> {
        let text = std::fs::read_to_string(dir.join("status.json")).ok()?;
        serde_json::from_str(&text).ok()
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("a status always serialises")
    }
}

/// `x`, or `None` for a NaN or an infinity (JSON has neither).
pub fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

impl Winch {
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

impl Estimate {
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

impl Scores {
    pub fn new(s: &Summary, duration_s: f64, wall_time_s: f64) -> Self {
        let c = &s.compensation;
        let m = s.compensation_measured.unwrap_or(*c);
        Self {
            ticks: s.ticks,
            zeta: finite(c.zeta),
            delta_max_m: finite(c.delta_max_m),
            zeta_measured: finite(m.zeta),
            delta_max_measured_m: finite(m.delta_max_m),
            safe_state_ticks: s.safe_state_ticks,
            rms_load_m: finite(c.rms_load_m),
            rms_heave_m: finite(c.rms_heave_m),
            heave_peak_m: finite(c.heave_peak_m),
            zeta_eq21_literal: finite(c.zeta_eq21_literal),
            zeta_eq21_note: "eq. 21 read literally divides by the heave at every zero crossing; secondary figure, use zeta".into(),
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
            wall_time_s,
            realtime_factor: duration_s / wall_time_s.max(1e-9),
        }
    }
}

/// What a record is of: the scenario, the controller, the time it covers and its window.
#[derive(Debug, Clone)]
pub struct RunOf<'a> {
    pub scenario: &'a str,
    pub controller: &'a str,
    pub duration_s: f64,
    pub eval_start_s: f64,
}

/// Why a `summary.json` could not be read.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: {source}")]
    Decode {
        path: PathBuf,
        #[source]
        source: serde_json::Error,
    },
    #[error("{path}: a record of type {found:?}, this program reads {SCHEMA:?}")]
    Version { path: PathBuf, found: String },
}

impl RunRecord {
    /// The record of a run of `s` (a complete one: with scores and the winch's figures).
    pub fn new(of: &RunOf, s: &Summary, wall_time_s: f64) -> Self {
        Self {
            scores: Some(Scores::new(s, of.duration_s, wall_time_s)),
            winch: Some(Winch::new(s)),
            ..Self::salvaged(of, None)
        }
    }

    /// A record with no scores: the run's identity and, if any, the group's part (the
    /// launcher's, for a run whose monitor died before it wrote its own).
    pub fn salvaged(of: &RunOf, group: Option<Group>) -> Self {
        Self {
            schema: SCHEMA.into(),
            scenario: of.scenario.into(),
            controller: of.controller.into(),
            duration_s: of.duration_s,
            eval_start_s: of.eval_start_s,
            truth_known: true,
            scores: None,
            heave_estimate: None,
            winch: None,
            vessel: None,
            timing: None,
            group,
        }
    }

    /// A run with no true heave (a live unit): the scores against it are unknown.
    pub fn without_truth(mut self) -> Self {
        self.truth_known = false;
        if let Some(s) = &mut self.scores {
            s.zeta = None;
            s.delta_max_m = None;
        }
        self
    }

    /// ζ against the truth where it is known, else against the measured heave.
    pub fn zeta(&self) -> Option<f64> {
        let s = self.scores.as_ref()?;
        s.zeta.or(s.zeta_measured)
    }

    /// Δmax, m, likewise.
    pub fn delta_max_m(&self) -> Option<f64> {
        let s = self.scores.as_ref()?;
        s.delta_max_m.or(s.delta_max_measured_m)
    }

    /// The group's own record, if the monitor wrote one.
    pub fn recorded(&self) -> Option<&Recorded> {
        self.group.as_ref()?.recorded.as_ref()
    }

    pub fn to_json(&self) -> String {
        let mut text = serde_json::to_string_pretty(self).expect("a record always serialises");
        text.push('\n');
        text
    }

    /// Writes `dir/summary.json` (over the room reserved for it if the disk is full).
    pub fn write(&self, dir: &Path) -> Result<PathBuf, crate::ReportError> {
        let path = dir.join("summary.json");
        crate::write_reserved(&path, self.to_json().as_bytes())?;
        Ok(path)
    }

    /// Reads `dir/summary.json`, refusing a record of another version.
    pub fn read(dir: &Path) -> Result<Self, RecordError> {
        let path = dir.join("summary.json");
        let text = std::fs::read_to_string(&path).map_err(|source| RecordError::Io {
            path: path.clone(),
            source,
        })?;
        Self::parse(&text).map_err(|e| e.at(path))
    }

    /// A record from its text (the path in an error is empty: [`RecordError::at`] sets it).
    pub fn parse(text: &str) -> Result<Self, RecordError> {
        #[derive(Deserialize)]
        struct Head {
            #[serde(default)]
            schema: String,
        }
        let decode = |source| RecordError::Decode {
            path: PathBuf::new(),
            source,
        };
        let head: Head = serde_json::from_str(text).map_err(decode)?;
        if head.schema != SCHEMA {
            return Err(RecordError::Version {
                path: PathBuf::new(),
                found: head.schema,
            });
        }
        serde_json::from_str(text).map_err(decode)
    }

    /// The JSON Schema of `summary.json` (`docs/run-record.schema.json`).
    pub fn json_schema() -> String {
        let schema = schemars::schema_for!(RunRecord);
        let mut text = serde_json::to_string_pretty(&schema).expect("a schema serialises");
        text.push('\n');
        text
    }
}

impl RecordError {
    fn at(self, p: PathBuf) -> Self {
        match self {
            Self::Io { source, .. } => Self::Io { path: p, source },
            Self::Decode { source, .. } => Self::Decode { path: p, source },
            Self::Version { found, .. } => Self::Version { path: p, found },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn of() -> RunOf<'static> {
        RunOf {
            scenario: "sine",
            controller: "adrc",
            duration_s: 30.0,
            eval_start_s: 5.0,
        }
    }

    /// A record reads back as it was written, a salvaged one too (its scores absent, not 0).
    #[test]
    fn a_record_reads_back_as_written() {
        let mut summary = Summary::default();
        summary.compensation.zeta = 0.98;
        summary.compensation.delta_max_m = f64::NAN;
        let full = RunRecord::new(&of(), &summary, 2.0);
        let back = RunRecord::parse(&full.to_json()).unwrap();
        assert_eq!(back, full);
        let s = back.scores.unwrap();
        assert_eq!((s.zeta, s.delta_max_m), (Some(0.98), None));

        let group = Group {
            complete: false,
            ended: Some("the monitor failed".into()),
            rows_in_trace: Some(12),
            last_status: Some(Status::finished(false)),
            recorded: None,
        };
        let salvaged = RunRecord::salvaged(&of(), Some(group));
        let back = RunRecord::parse(&salvaged.to_json()).unwrap();
        assert_eq!(back, salvaged);
        assert!(back.scores.is_none() && back.winch.is_none() && back.recorded().is_none());
        assert!(!salvaged.to_json().contains("\"zeta\""));
    }

    /// Another version, or none, is refused by name, not read into wrong fields.
    #[test]
    fn a_record_of_another_version_is_refused() {
        let text = RunRecord::new(&of(), &Summary::default(), 1.0)
            .to_json()
            .replace(SCHEMA, "ahc.run-record.v0");
        let e = RunRecord::parse(&text).unwrap_err();
        assert!(e.to_string().contains("ahc.run-record.v0"), "{e}");
        assert!(matches!(
            RunRecord::parse("{\"zeta\": 1.0}"),
            Err(RecordError::Version { .. })
        ));
    }

    /// `Timing::new` takes the figures in the order of `TIMING_METRICS`, whose names are the
    /// record's keys.
    #[test]
    fn timing_keys_follow_the_metric_names() {
        let metrics = std::array::from_fn(|i| Percentiles {
            count: i as u64,
            ..Percentiles::default()
        });
        let t = Timing::new(metrics, 0, 0, BTreeMap::new());
        let v = serde_json::to_value(&t).unwrap();
        for (i, name) in crate::hdr::TIMING_METRICS.iter().enumerate() {
            assert_eq!(v[name]["count"], i as u64, "{name}");
        }
    }

    /// Every field of the schema says what it is and in which unit: its doc comment.
    #[test]
    fn every_field_of_the_schema_is_described() {
        fn walk(v: &serde_json::Value, at: &str, bare: &mut Vec<String>) {
            let Some(o) = v.as_object() else { return };
            if let Some(props) = o.get("properties").and_then(|p| p.as_object()) {
                for (name, p) in props {
                    if p.get("description").is_none() {
                        bare.push(format!("{at}.{name}"));
                    }
                }
            }
            for (k, sub) in o {
                walk(sub, &format!("{at}/{k}"), bare);
            }
        }
        let schema: serde_json::Value = serde_json::from_str(&RunRecord::json_schema()).unwrap();
        let mut bare = Vec::new();
        walk(&schema, "", &mut bare);
        assert!(bare.is_empty(), "fields without a description: {bare:?}");
    }

    /// The shipped schema is the one these types generate (`UPDATE_SCHEMA=1 cargo test -p
    /// ahc-report` writes it).
    #[test]
    fn the_shipped_schema_is_generated_from_the_types() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/run-record.schema.json");
        let now = RunRecord::json_schema();
        if std::env::var_os("UPDATE_SCHEMA").is_some() {
            std::fs::write(&path, &now).unwrap();
        }
        let shipped = std::fs::read_to_string(&path).unwrap_or_default();
        assert!(
            shipped == now,
            "{} is not the schema of the types: run `UPDATE_SCHEMA=1 cargo test -p ahc-report` and commit it",
            path.display()
        );
    }
}
