//! What a run records, in one place for `ahc sim` and the group's monitor: the [`TraceRow`] of a
//! tick, and the [`Recorder`] that turns rows into the run's [`Summary`].
//!
//! Frame and signs as in `ahc-plant`: heave and load positive up, payout positive down (paid
//! out), winch speed positive hauling in. `heave_m` is the ship's *true* heave wherever it is
//! known (simulation, a modelled unit, a replayed record); `heave_measured_m` is the heave the
//! controller got. With a live unit there is no truth: both columns hold the measured heave and
//! the summary says `truth_known: false`.

use ahc_metrics::{
    Compensation, CompensationAccumulator, EstimateAccumulator, EstimateStats, StepInfo, step_info,
};
pub use ahc_types::Motion;
use std::collections::VecDeque;

/// One row of the trace, SI units.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TraceRow {
    pub t_s: f64,
    /// The ship's true heave, m.
    pub heave_m: f64,
    /// The heave the controller got (the estimate; the truth under ideal sensing), m.
    pub heave_measured_m: f64,
    /// Load position in the earth frame relative to its start, m: heave minus payout.
    pub load_m: f64,
    /// Payout (the compensating motion), m.
    pub payout_m: f64,
    pub piston_m: f64,
    pub winch_speed_rad_s: f64,
    pub pressure_pa: f64,
    pub tension_n: f64,
    pub valve_a: f64,
    pub winch_speed_ref_rad_s: f64,
    pub piston_ref_m: f64,
    pub hydraulic_power_w: f64,
    /// The operator's payout, m (0 without operations): the wire-out asked for, less the start's.
    pub payout_set_m: f64,
    /// Where the load hangs at rest on that wire-out, m below its start (`payout_set_m` and the
    /// rope's longer static stretch, `ahc_plant::Plant::load_at_rest_below_m`): the load's
    /// earth-frame trajectory is `−load_set_m`, and the run is scored on the load's distance
    /// from it ([`TraceRow::load_off_m`]). Both are columns of an operated run's trace.
    pub load_set_m: f64,
    /// The constant-tension law's set-point, N, while the load is landed or lifting off (0
    /// while it hangs: the position law runs; `ahc_task::landing`). A column of an operated
    /// run's trace.
    pub tension_set_n: f64,
    /// On a vessel: the ship's roll and pitch and the MRU's own heave (`heave_m` is then the
    /// sheave's).
    pub ship: Option<ShipRow>,
}

/// A vessel's part of a trace row: rad (roll port up, pitch bow down), m.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ShipRow {
    pub roll_rad: f64,
    pub pitch_rad: f64,
    pub heave_mru_m: f64,
}

impl TraceRow {
    pub const CSV_HEADER: &'static str = "t_s,heave_m,load_m,piston_m,winch_speed_rad_s,pressure_pa,tension_n,valve_a,payout_m,winch_speed_ref_rad_s,piston_ref_m,hydraulic_power_w,heave_measured_m";
    /// The columns a vessel's trace has after [`Self::CSV_HEADER`]'s.
    pub const CSV_SHIP_COLUMNS: &'static str = ",roll_rad,pitch_rad,heave_mru_m";
    /// The columns an operated run's trace has after those.
    pub const CSV_OPERATED_COLUMNS: &'static str = ",payout_set_m,load_set_m,tension_set_n";

    /// The load's distance from the operator's trajectory, m, up: what ζ and Δmax score (the
    /// load's own earth-frame motion when nobody lowers it).
    #[inline]
    pub fn load_off_m(&self) -> f64 {
        self.load_m + self.load_set_m
    }
}

/// Energy integrals of the plant at the end of the run, J.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Energy {
    pub motor_j: f64,
    pub recovered_j: f64,
    pub dissipated_j: f64,
}

/// What a run measured.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Summary {
    /// Against the true heave.
    pub compensation: Compensation,
    /// Against the heave the controller got (`None` when it got the truth: the same as the above).
    pub compensation_measured: Option<Compensation>,
    /// The heave estimate, and the heave predicted `predict_s` ahead, against the truth.
    pub heave_estimate: Option<EstimateStats>,
    pub heave_predicted: Option<EstimateStats>,
    /// Ticks the controller spent in its safe state (valve neutral, brake).
    pub safe_state_ticks: u64,
    pub step: Option<StepInfo>,
    /// Energy drawn from the network in motor mode, J.
    pub energy_motor_j: f64,
    /// Energy returned to the network in pump mode, J.
    pub energy_recovered_j: f64,
    /// Energy dissipated in the unit and the rope, J.
    pub energy_dissipated_j: f64,
    pub ticks: u64,
    /// Largest |valve current| commanded, A, and the fraction of ticks at the limit.
    pub valve_peak_a: f64,
    pub valve_saturated_fraction: f64,
    /// What the winch did over the *whole* run, start-up included (a runaway before the scored
    /// window must not print as a good run).
    pub winch: WinchStats,
    /// The controller's safe-state episodes by cause name over the whole run (the caller's,
    /// from the task's accounts: the recorder does not see causes).
    pub safe_episodes: Vec<(&'static str, u32)>,
    /// From the task's counters too: ticks its command was cut by the winch's bounds, ticks
    /// the reference was held at the compensation window's edge, and the window's alarms.
    pub winch_cuts: u64,
    pub window_ticks: u64,
    pub window_alarms: u64,
}

/// The winch over the whole run: the worst it did against its limits.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WinchStats {
    /// Largest |drum speed|, rad/s, and the ticks above the rated top speed n_max.
    pub speed_peak_rad_s: f64,
    pub ticks_over_n_max: u64,
    /// Least and largest rope tension, N, and the ticks below the slack limit `t_min`.
    pub tension_min_n: f64,
    pub tension_max_n: f64,
    pub slack_ticks: u64,
    /// The limits counted against: n_max, rad/s, and `t_min`, N.
    pub n_max_rad_s: f64,
    pub t_min_n: f64,
    /// The winch-speed set-point's change from one row to the next, rad/s: a spiky actuator
    /// shows as a largest step far above the median (issue 27).
    pub set_point_steps: Steps,
}

/// The sizes of a signal's steps from one row to the next: the largest, and a histogram of
/// [`Steps::BINS`] logarithmic bins from 1e-9 (8 a decade; a step below 1e-9 counts in the
/// first, one above 1e3 in the last) for the median.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Steps {
    pub max: f64,
    last: Option<f64>,
    bins: [u64; Steps::BINS],
}

impl Default for Steps {
    fn default() -> Self {
        Self {
            max: 0.0,
            last: None,
            bins: [0; Steps::BINS],
        }
    }
}

impl Steps {
    pub const BINS: usize = 96;
    const PER_DECADE: f64 = 8.0;
    const FLOOR_LOG10: f64 = -9.0;

    fn push(&mut self, x: f64) {
        if let Some(last) = self.last.replace(x) {
            let step = (x - last).abs();
            if step.is_finite() {
                self.max = self.max.max(step);
                let i = ((step.log10() - Self::FLOOR_LOG10) * Self::PER_DECADE).floor();
                self.bins[(i.max(0.0) as usize).min(Self::BINS - 1)] += 1;
            }
        }
    }

    /// The median step, to its bin (the bin's geometric centre: within a factor 1.16); 0
    /// before two rows.
    pub fn median(&self) -> f64 {
        let n: u64 = self.bins.iter().sum();
        let mut below = 0;
        for (i, c) in self.bins.iter().enumerate() {
            below += c;
            if n > 0 && 2 * below >= n {
                return 10f64.powf(Self::FLOOR_LOG10 + (i as f64 + 0.5) / Self::PER_DECADE);
            }
        }
        0.0
    }
}

impl WinchStats {
    fn push(&mut self, row: &TraceRow) {
        self.set_point_steps.push(row.winch_speed_ref_rad_s);
        let (n_max, t_min) = (self.n_max_rad_s, self.t_min_n);
        let w = row.winch_speed_rad_s.abs();
        if self.speed_peak_rad_s.is_nan() || w > self.speed_peak_rad_s {
            self.speed_peak_rad_s = w;
        }
        self.ticks_over_n_max += u64::from(w > n_max);
        self.tension_min_n = self.tension_min_n.min(row.tension_n);
        self.tension_max_n = self.tension_max_n.max(row.tension_n);
        self.slack_ticks += u64::from(row.tension_n < t_min);
    }
}

/// How a run is scored.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecorderConfig {
    /// Scoring starts here, s (start-up excluded).
    pub eval_start_s: f64,
    /// Control period, s.
    pub tick_s: f64,
    /// The heave the controller gets is not the truth (a modelled unit, a replayed record): score
    /// against both, and score the estimate.
    pub measured_apart: bool,
    /// The prediction horizon of the controller active at the start, s (0: none).
    pub predict_s: f64,
    /// A step scenario's step time, s: keep the payout for the step-response figures.
    pub step_at_s: Option<f64>,
    /// The valve's rated current, A (saturation counted at it).
    pub i_max_a: f64,
    /// Rows expected (capacity of the step trace).
    pub ticks: u64,
    /// The winch's rated top speed n_max, rad/s, and its slack-rope limit `t_min`, N.
    pub n_max_rad_s: f64,
    pub tension_min_n: f64,
}

/// The heave the outer loop predicts `predict_s` ahead (the same extrapolation,
/// `Reference::predicted`), scored against the truth when the truth reaches that time.
struct Predicted {
    acc: EstimateAccumulator,
    /// Predictions made in the last `horizon` ticks, oldest first.
    pending: VecDeque<f64>,
    predict_s: f64,
    horizon: usize,
}

impl Predicted {
    fn push(&mut self, t_s: f64, truth_m: f64, measured: &Motion) {
        let r = ahc_control::Reference {
            r: measured.pos_m,
            r_dot: measured.vel_m_s,
            r_ddot: measured.acc_m_s2,
        };
        self.pending.push_back(r.predicted(self.predict_s).r);
        if self.pending.len() > self.horizon
            && let Some(p) = self.pending.pop_front()
        {
            self.acc.push(t_s, truth_m, p);
        }
    }
}

/// The run's figures, accumulated row by row. Everything is allocated in [`Recorder::new`].
pub struct Recorder {
    truth: CompensationAccumulator,
    measured: Option<CompensationAccumulator>,
    estimate: Option<EstimateAccumulator>,
    predicted: Option<Predicted>,
    step_trace: Option<(Vec<f64>, Vec<f64>)>,
    step_at_s: Option<f64>,
    valve_peak_a: f64,
    saturated: u64,
    safe_ticks: u64,
    rows: u64,
    i_max: f64,
    winch: WinchStats,
}

impl Recorder {
    pub fn new(cfg: &RecorderConfig) -> Self {
        let e0 = cfg.eval_start_s;
        let apart = cfg.measured_apart;
        let horizon = (cfg.predict_s / cfg.tick_s).round() as usize;
        let n = cfg.ticks as usize;
        Self {
            truth: CompensationAccumulator::new(e0),
            measured: apart.then(|| CompensationAccumulator::new(e0)),
            estimate: apart.then(|| EstimateAccumulator::new(e0, cfg.tick_s)),
            predicted: (apart && horizon > 0).then(|| Predicted {
                acc: EstimateAccumulator::new(e0, cfg.tick_s),
                pending: VecDeque::with_capacity(horizon + 1),
                predict_s: cfg.predict_s,
                horizon,
            }),
            step_trace: cfg
                .step_at_s
                .map(|_| (Vec::with_capacity(n), Vec::with_capacity(n))),
            step_at_s: cfg.step_at_s,
            valve_peak_a: 0.0,
            saturated: 0,
            safe_ticks: 0,
            rows: 0,
            i_max: cfg.i_max_a,
            winch: WinchStats {
                tension_min_n: f64::INFINITY,
                tension_max_n: f64::NEG_INFINITY,
                n_max_rad_s: cfg.n_max_rad_s,
                t_min_n: cfg.tension_min_n,
                ..WinchStats::default()
            },
        }
    }

    /// One tick's row, the heave the controller got (for the prediction's score) and whether
    /// the controller was in its safe state.
    pub fn push(&mut self, row: &TraceRow, measured: &Motion, safe: bool) {
        self.truth.push(row.t_s, row.heave_m, row.load_off_m());
        self.winch.push(row);
        if let Some(m) = &mut self.measured {
            m.push(
                row.t_s,
                row.heave_measured_m,
                row.heave_measured_m - row.payout_m + row.payout_set_m,
            );
        }
        if let Some(e) = &mut self.estimate {
            e.push(row.t_s, row.heave_m, row.heave_measured_m);
        }
        if let Some(p) = &mut self.predicted {
            p.push(row.t_s, row.heave_m, measured);
        }
        if let Some((t, p)) = &mut self.step_trace {
            t.push(row.t_s);
            p.push(row.payout_m);
        }
        self.valve_peak_a = self.valve_peak_a.max(row.valve_a.abs());
        self.saturated += u64::from(row.valve_a.abs() >= self.i_max);
        self.safe_ticks += u64::from(safe);
        self.rows += 1;
    }

    /// ζ and Δmax against the truth over the rows pushed so far (the live view's "run").
    pub fn so_far(&self) -> Compensation {
        self.truth.finish()
    }

    /// The figures over the rows pushed, with the plant's energy integrals at the end.
    pub fn finish(&self, energy: Energy, ticks: u64) -> Summary {
        let step = match (&self.step_trace, self.step_at_s) {
            (Some((t, p)), Some(at)) => step_info(t, p, at, 0.05),
            _ => None,
        };
        Summary {
            compensation: self.truth.finish(),
            compensation_measured: self.measured.map(|m| m.finish()),
            heave_estimate: self.estimate.as_ref().map(|e| e.finish()),
            heave_predicted: self.predicted.as_ref().map(|p| p.acc.finish()),
            safe_state_ticks: self.safe_ticks,
            step,
            energy_motor_j: energy.motor_j,
            energy_recovered_j: energy.recovered_j,
            energy_dissipated_j: energy.dissipated_j,
            ticks,
            valve_peak_a: self.valve_peak_a,
            valve_saturated_fraction: self.saturated as f64 / ticks.max(1) as f64,
            winch: self.winch,
            safe_episodes: Vec::new(),
            winch_cuts: 0,
            window_ticks: 0,
            window_alarms: 0,
        }
    }
}

/// ζ and Δmax over the last [`Windows::SPAN`] seconds, one accumulator per second: the live
/// figure of a run (the monitor's line, `summary.json`'s `group.windows`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    /// End of the window, s.
    pub t_end_s: f64,
    /// Seconds in the window (fewer than `SPAN` at the start).
    pub window_s: usize,
    pub zeta: f64,
    pub delta_max_m: f64,
}

/// Per-second sums of load² and heave² and the largest |load| of the last [`Windows::SPAN`]
/// seconds.
#[derive(Debug, Clone)]
pub struct Windows {
    seconds: VecDeque<(f64, f64, f64)>,
    current: (f64, f64, f64),
    ticks_per_s: u64,
}

impl Windows {
    pub const SPAN: usize = 10;

    pub fn new(tick_s: f64) -> Self {
        Self {
            seconds: VecDeque::with_capacity(Self::SPAN + 1),
            current: (0.0, 0.0, 0.0),
            ticks_per_s: (1.0 / tick_s).round() as u64,
        }
    }

    /// Tick `k`'s heave and load position, m; at the end of every second, the window that ends
    /// there.
    pub fn push(&mut self, k: u64, heave_m: f64, load_m: f64) -> Option<Window> {
        let c = &mut self.current;
        c.0 += load_m * load_m;
        c.1 += heave_m * heave_m;
        c.2 = c.2.max(load_m.abs());
        if !(k + 1).is_multiple_of(self.ticks_per_s) {
            return None;
        }
        self.seconds.push_back(std::mem::take(c));
        if self.seconds.len() > Self::SPAN {
            self.seconds.pop_front();
        }
        let (l2, h2, mx) = self.seconds.iter().fold((0.0, 0.0, 0.0f64), |a, s| {
            (a.0 + s.0, a.1 + s.1, a.2.max(s.2))
        });
        Some(Window {
            t_end_s: (k + 1) as f64 / self.ticks_per_s as f64,
            window_s: self.seconds.len(),
            zeta: if h2 > 0.0 {
                1.0 - (l2 / h2).sqrt()
            } else {
                f64::NAN
            },
            delta_max_m: mx,
        })
    }
}

/// ζ and Δmax of one controller's stretch of a run (between two changes).
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentScore {
    pub controller: String,
    pub from_s: f64,
    pub to_s: f64,
    /// `None` when the stretch lies before the evaluation start.
    pub compensation: Option<Compensation>,
}

/// The run cut at every controller change, each stretch scored.
#[derive(Debug, Clone)]
pub struct Segments {
    list: Vec<(u64, String, CompensationAccumulator)>,
    eval_start_s: f64,
}

impl Segments {
    pub fn new(eval_start_s: f64, first: &str) -> Self {
        Self {
            list: vec![(0, first.into(), CompensationAccumulator::new(eval_start_s))],
            eval_start_s,
        }
    }

    /// From tick `k` on, `controller` runs.
    pub fn switch(&mut self, k: u64, controller: &str) {
        let acc = CompensationAccumulator::new(self.eval_start_s);
        self.list.push((k, controller.into(), acc));
    }

    pub fn push(&mut self, row: &TraceRow) {
        if let Some(s) = self.list.last_mut() {
            s.2.push(row.t_s, row.heave_m, row.load_off_m());
        }
    }

    /// The stretch under way: its start, s, and its score so far.
    pub fn current(&self, tick_s: f64) -> Option<(f64, Compensation)> {
        self.list
            .last()
            .map(|(k, _, acc)| (*k as f64 * tick_s, acc.finish()))
    }

    /// The scores, the last stretch ending at tick `end`.
    pub fn finish(&self, end: u64, tick_s: f64) -> Vec<SegmentScore> {
        let ends = self.list.iter().skip(1).map(|s| s.0).chain([end]);
        self.list
            .iter()
            .zip(ends)
            .map(|((start, name, acc), end)| {
                let c = acc.finish();
                SegmentScore {
                    controller: name.clone(),
                    from_s: *start as f64 * tick_s,
                    to_s: end as f64 * tick_s,
                    compensation: (c.samples > 0).then_some(c),
                }
            })
            .collect()
    }
}

/// The curves of the run's plot (true heave, the heave the controller got where it differs,
/// payout, load), decimated in bounded memory over any run length: every `stride`-th tick, and at
/// [`Plot::POINTS`] every other point is dropped and the stride doubled (a soak grew 30 MB an hour
/// with unbounded curves).
#[derive(Debug, Clone)]
pub struct Plot {
    pub heave: Vec<(f64, f64)>,
    /// `Some` when the controller got a measured heave, not the truth.
    pub measured: Option<Vec<(f64, f64)>>,
    pub payout: Vec<(f64, f64)>,
    pub load: Vec<(f64, f64)>,
    stride: u64,
}

impl Plot {
    /// Points per curve (a 10-minute run at every 10th tick).
    pub const POINTS: usize = 60_000;

    pub fn new(measured_apart: bool) -> Self {
        let curve = || Vec::with_capacity(Self::POINTS);
        Self {
            heave: curve(),
            measured: measured_apart.then(curve),
            payout: curve(),
            load: curve(),
            stride: 10,
        }
    }

    pub fn push(&mut self, k: u64, row: &TraceRow) {
        if !k.is_multiple_of(self.stride) {
            return;
        }
        self.heave.push((row.t_s, row.heave_m));
        if let Some(m) = &mut self.measured {
            m.push((row.t_s, row.heave_measured_m));
        }
        self.payout.push((row.t_s, row.payout_m));
        self.load.push((row.t_s, row.load_off_m()));
        if self.heave.len() >= Self::POINTS {
            let every_other = |v: &mut Vec<(f64, f64)>| {
                let mut i = 0;
                v.retain(|_| {
                    i += 1;
                    i % 2 == 1
                });
            };
            for v in [&mut self.heave, &mut self.payout, &mut self.load] {
                every_other(v);
            }
            if let Some(m) = &mut self.measured {
                every_other(m);
            }
            self.stride *= 2;
        }
    }
}

#[cfg(test)]
mod steps_tests {
    use super::Steps;

    /// The largest step exactly, the median to its bin: 999 steps of 0.01 and one of 50.
    #[test]
    fn steps_keep_the_largest_and_the_median() {
        let mut s = Steps::default();
        assert_eq!(s.median(), 0.0);
        let mut x = 0.0;
        for i in 0..1000 {
            x += if i == 500 { 50.0 } else { 0.01 };
            s.push(x);
        }
        assert!((s.max - 50.0).abs() < 1e-9, "{}", s.max);
        let m = s.median();
        assert!((0.01 / 1.16..=0.01 * 1.16).contains(&m), "{m}");
        // Out of the histogram's range: counted at its ends, the largest still exact.
        s.push(x + 1e6);
        s.push(x + 1e6);
        assert!((s.max - 1e6).abs() < 1e-6, "{}", s.max);
    }
}
