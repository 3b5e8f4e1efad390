//! The offline simulator: plant, controller task and heave source in one loop, one control tick at
//! a time.
//!
//! One tick k (t = k h, h = 1 ms), in the order the real-time processes follow:
//! 1. the heave source gives the ship's *true* heave at t and its acceleration at t + h/2;
//! 2. the heave the controller gets: the truth itself (ideal sensing), or, with a modelled MRU
//!    ([`Measurement`]), the estimate of the same `ahc-mru` chain a live unit's telegrams go
//!    through (model → telegram bytes → decode → validate → estimator);
//! 3. the plant's sensors are read at t;
//! 4. the controller task (`ahc_task`, the code rt-controller runs: bank, safe state, schedule)
//!    turns the measured heave and the sensors into a valve current (or, in a bump test, the
//!    equilibrium current plus the bump);
//! 5. the plant integrates from t to t + h with the current held (zero-order hold), the brake as
//!    the task asks, and the *true* mid-tick heave acceleration applied to the load.
//!
//! The row written for tick k holds the true and the measured heave, the sensors at t and the
//! current commanded at t. ζ and Δmax are scored against the true heave (the load's height in the
//! earth frame); `zeta_measured` against the heave the controller got.

use ahc_control::{ControlInputs, ControlOutputs, Controller, OperatingPoint};
use ahc_heave::{HeaveConfig, HeaveError, HeaveGenerator};
use ahc_metrics::{
    Compensation, CompensationAccumulator, EstimateAccumulator, EstimateStats, StepInfo, step_info,
};
use ahc_mru::chain::ModelledUnit;
use ahc_mru::signal::SignalQuality;
use ahc_plant::{Plant, PlantInput, PlantState};
use ahc_task::{ControllerTask, HeaveIn, PlantIn, Scheduled, TaskConfig};

pub use ahc_mru::chain::Measurement;

/// What drives the valve. (Unboxed on purpose, like [`Controller`]: no allocation to build a run.)
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Drive {
    /// Closed loop under a controller.
    Closed(Controller),
    /// Closed loop under a bank of controllers (the first active) and scripted changes.
    Bank {
        bank: Vec<Controller>,
        schedule: Vec<Scheduled>,
    },
    /// Open-loop bump test: the equilibrium current plus `step_a` from `at_s` on.
    Bump { step_a: f64, at_s: f64 },
}

/// A run: what it simulates, for how long, and what it evaluates.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    pub plant: Plant,
    pub drive: Drive,
    pub heave: HeaveConfig,
    /// Evaluation of ζ and Δmax starts here, s (start-up excluded).
    pub eval_start_s: f64,
    /// For a step scenario: the step time, s, for the step-response figures of the payout.
    pub step_at_s: Option<f64>,
    /// RK4 substeps per tick.
    pub substeps: u32,
    /// `None`: ideal sensing (the controller gets the true heave).
    pub measurement: Option<Measurement>,
    /// The controller task's staleness rule, ticks (the run file's `stale_ticks`).
    pub stale_ticks: u64,
}

/// One row of the trace, SI units (heave and load positive up, winch speed positive hauling in).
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
}

impl TraceRow {
    pub const CSV_HEADER: &'static str = "t_s,heave_m,load_m,piston_m,winch_speed_rad_s,pressure_pa,tension_n,valve_a,payout_m,winch_speed_ref_rad_s,piston_ref_m,hydraulic_power_w,heave_measured_m";
}

/// What a run measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    /// Against the true heave.
    pub compensation: Compensation,
    /// Against the heave the controller got (`None` under ideal sensing: the same as the above).
    pub compensation_measured: Option<Compensation>,
    /// The heave estimate, and the heave predicted `predict_s` ahead, against the truth.
    pub heave_estimate: Option<EstimateStats>,
    pub heave_predicted: Option<EstimateStats>,
    /// Ticks the controller task spent in its safe state (valve neutral, brake).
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
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    #[error("heave: {0}")]
    Heave(#[from] HeaveError),
    #[error("the run diverged at t = {t_s:.3} s: {what}{hint}. Stopped rather than write garbage.")]
    Diverged {
        t_s: f64,
        what: String,
        hint: String,
    },
}

/// Limits beyond which a run is declared diverged (far outside anything the winch can do).
const MAX_PAYOUT_M: f64 = 100.0;
const MAX_SPEED_FACTOR: f64 = 20.0;

/// Runs `run` for `duration_s`, handing every row to `sink`.
pub fn simulate(
    run: &Run,
    duration_s: f64,
    mut sink: impl FnMut(&TraceRow),
) -> Result<Summary, SimError> {
    let heave_cfg = HeaveConfig {
        duration_s,
        ..run.heave.clone()
    };
    let mut heave = HeaveGenerator::new(&heave_cfg)?;
    let plant = &run.plant;
    let h = heave_cfg.tick_s;
    let n = (duration_s / h).round() as u64;
    let omega_limit = MAX_SPEED_FACTOR * plant.params().omega_max_rad_s();
    let mut sensing = run
        .measurement
        .map(|m| ModelledUnit::new(m.model, &m.receiver, h));
    let mut driver = Driver::new(run);
    let mut rec = Recorder::new(run, n, h, driver.predict_s());
    let mut x: PlantState = plant.equilibrium();

    for k in 0..n {
        let tick = heave.next_tick();
        let truth = tick.measured;
        // What the controller gets: the truth, or the estimate of the modelled unit's telegrams.
        let (measured, usable) = match sensing.as_mut() {
            None => (truth, true),
            Some(unit) => {
                let s = unit.tick(tick.t_s, truth.pos_m, truth.acc_m_s2);
                let m = ahc_heave::HeaveSample {
                    pos_m: s.heave_m,
                    vel_m_s: s.rate_m_s,
                    acc_m_s2: s.acc_m_s2,
                };
                (m, s.quality != SignalQuality::Invalid)
            }
        };
        let y = plant.outputs(&x);
        let (out, brake) = driver.command(k, tick.t_s, usable.then_some(&measured), &y);
        let row = TraceRow {
            t_s: tick.t_s,
            heave_m: truth.pos_m,
            heave_measured_m: measured.pos_m,
            load_m: truth.pos_m - y.payout_m,
            payout_m: y.payout_m,
            piston_m: y.piston_m,
            winch_speed_rad_s: y.winch_speed_rad_s,
            pressure_pa: y.pressure_pa,
            tension_n: y.tension_n,
            valve_a: out.valve_a,
            winch_speed_ref_rad_s: out.winch_speed_ref_rad_s,
            piston_ref_m: out.piston_ref_m,
            hydraulic_power_w: y.hydraulic_power_w,
        };
        sink(&row);
        rec.push(&row, &measured, brake);

        // As plant-process applies a command: the brake with the valve at neutral.
        let input = PlantInput {
            valve_a: if brake { 0.0 } else { out.valve_a },
            heave_acc_m_s2: tick.load_acc_mid_m_s2,
            brake,
        };
        plant.step(&mut x, &input, h, run.substeps);

        if let Some(what) = diverged(&x, &out, y.payout_m, omega_limit) {
            return Err(SimError::Diverged {
                t_s: tick.t_s + h,
                what,
                hint: driver.divergence_hint(),
            });
        }
    }
    Ok(rec.finish(&x, n, run.step_at_s))
}

/// What commands the valve: the controller task (as rt-controller runs it) or a bump test.
/// (One value per run: the size difference does not matter.)
#[allow(clippy::large_enum_variant)]
enum Driver {
    Task(Box<ControllerTask>),
    Bump { step_a: f64, at_s: f64, i_eq: f64 },
}

impl Driver {
    fn new(run: &Run) -> Self {
        let (bank, schedule) = match &run.drive {
            Drive::Closed(c) => (vec![c.clone()], Vec::new()),
            Drive::Bank { bank, schedule } => (bank.clone(), schedule.clone()),
            Drive::Bump { step_a, at_s } => {
                return Self::Bump {
                    step_a: *step_a,
                    at_s: *at_s,
                    i_eq: run.plant.equilibrium_current_a(),
                };
            }
        };
        let cfg = TaskConfig {
            stale_ticks: run.stale_ticks,
            rope_ratio: run.plant.rope_ratio(),
        };
        let start = equilibrium_operating_point(&run.plant);
        Self::Task(Box::new(ControllerTask::new(bank, &start, cfg, schedule)))
    }

    /// The prediction horizon of the controller active at the start, s.
    fn predict_s(&self) -> f64 {
        match self {
            Self::Task(t) => t.active_controller().predict_s(),
            Self::Bump { .. } => 0.0,
        }
    }

    /// The outputs for tick `k` and whether the brake is asked for.
    fn command(
        &mut self,
        k: u64,
        t_s: f64,
        heave: Option<&ahc_heave::HeaveSample>,
        y: &ahc_plant::PlantOutputs,
    ) -> (ControlOutputs, bool) {
        match self {
            Self::Task(task) => {
                let h = heave.map(|m| HeaveIn {
                    seq: k,
                    t_ns: 0,
                    heave_m: m.pos_m,
                    rate_m_s: m.vel_m_s,
                    acc_m_s2: m.acc_m_s2,
                });
                let p = PlantIn {
                    seq: k,
                    t_ns: 0,
                    payout_m: y.payout_m,
                    winch_speed_rad_s: y.winch_speed_rad_s,
                    piston_m: y.piston_m,
                };
                let c = task.tick(k, h, Some(p));
                let out = ControlOutputs {
                    valve_a: c.valve_a,
                    winch_speed_ref_rad_s: c.winch_speed_ref_rad_s,
                    piston_ref_m: c.piston_ref_m,
                };
                (out, c.brake_request)
            }
            Self::Bump { step_a, at_s, i_eq } => {
                let bump = if t_s >= *at_s { *step_a } else { 0.0 };
                let out = ControlOutputs {
                    valve_a: *i_eq + bump,
                    ..Default::default()
                };
                (out, false)
            }
        }
    }

    fn divergence_hint(&self) -> String {
        match self {
            Self::Task(t) => match t.active_controller().eso_report() {
                Some(r) if r.iter().any(|&v| v >= 1.0) => format!(
                    " (the controller's discrete ESO is unstable: spectral radii outer/middle/inner {:.2}/{:.2}/{:.2})",
                    r[0], r[1], r[2]
                ),
                _ => String::new(),
            },
            Self::Bump { .. } => String::new(),
        }
    }
}

/// The heave the controller's outer loop predicts `predict_s` ahead (the same extrapolation,
/// `Reference::predicted`), scored against the truth when the truth reaches that time.
struct Predicted {
    acc: EstimateAccumulator,
    /// Predictions made in the last `horizon` ticks, oldest first.
    pending: std::collections::VecDeque<f64>,
    predict_s: f64,
    horizon: usize,
}

impl Predicted {
    fn push(&mut self, t_s: f64, truth_m: f64, measured: &ahc_heave::HeaveSample) {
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

/// The run's figures, accumulated row by row.
struct Recorder {
    truth: CompensationAccumulator,
    measured: Option<CompensationAccumulator>,
    estimate: Option<EstimateAccumulator>,
    predicted: Option<Predicted>,
    step_trace: Option<(Vec<f64>, Vec<f64>)>,
    valve_peak_a: f64,
    saturated: u64,
    safe_ticks: u64,
    i_max: f64,
}

impl Recorder {
    fn new(run: &Run, n: u64, h: f64, predict_s: f64) -> Self {
        let modelled = run.measurement.is_some();
        let e0 = run.eval_start_s;
        let horizon = (predict_s / h).round() as usize;
        Self {
            truth: CompensationAccumulator::new(e0),
            measured: modelled.then(|| CompensationAccumulator::new(e0)),
            estimate: modelled.then(|| EstimateAccumulator::new(e0, h)),
            predicted: (modelled && horizon > 0).then(|| Predicted {
                acc: EstimateAccumulator::new(e0, h),
                pending: std::collections::VecDeque::with_capacity(horizon + 1),
                predict_s,
                horizon,
            }),
            step_trace: run.step_at_s.map(|_| {
                (
                    Vec::with_capacity(n as usize),
                    Vec::with_capacity(n as usize),
                )
            }),
            valve_peak_a: 0.0,
            saturated: 0,
            safe_ticks: 0,
            i_max: run.plant.params().i_max_a,
        }
    }

    fn push(&mut self, row: &TraceRow, measured: &ahc_heave::HeaveSample, brake: bool) {
        self.truth.push(row.t_s, row.heave_m, row.load_m);
        if let Some(m) = &mut self.measured {
            m.push(
                row.t_s,
                row.heave_measured_m,
                row.heave_measured_m - row.payout_m,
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
        self.safe_ticks += u64::from(brake);
    }

    fn finish(&self, x: &PlantState, n: u64, step_at_s: Option<f64>) -> Summary {
        let step = match (&self.step_trace, step_at_s) {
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
            energy_motor_j: x.e_motor_j,
            energy_recovered_j: x.e_pump_j,
            energy_dissipated_j: x.e_diss_j,
            ticks: n,
            valve_peak_a: self.valve_peak_a,
            valve_saturated_fraction: self.saturated as f64 / n.max(1) as f64,
        }
    }
}

/// The operating point at the plant's static equilibrium: nothing moves, the middle loop holds the
/// piston where the load is held, the inner loop holds the leakage current.
pub fn equilibrium_operating_point(plant: &Plant) -> OperatingPoint {
    let eq = plant.equilibrium();
    let y = plant.outputs(&eq);
    OperatingPoint {
        inputs: ControlInputs {
            heave_m: 0.0,
            heave_rate_m_s: 0.0,
            heave_acc_m_s2: 0.0,
            payout_m: y.payout_m,
            winch_speed_rad_s: y.winch_speed_rad_s,
            piston_m: y.piston_m,
        },
        rates: ControlInputs::default(),
        outputs: ControlOutputs {
            valve_a: plant.equilibrium_current_a(),
            winch_speed_ref_rad_s: 0.0,
            piston_ref_m: y.piston_m,
        },
    }
}

fn diverged(x: &PlantState, out: &ControlOutputs, payout: f64, omega_limit: f64) -> Option<String> {
    if !x.is_finite() {
        return Some("the plant state is no longer finite".into());
    }
    if !(out.valve_a.is_finite()
        && out.piston_ref_m.is_finite()
        && out.winch_speed_ref_rad_s.is_finite())
    {
        return Some("the controller output is no longer finite".into());
    }
    if payout.abs() > MAX_PAYOUT_M {
        return Some(format!("payout {payout:.1} m is beyond ±{MAX_PAYOUT_M} m"));
    }
    if x.omega.abs() > omega_limit {
        return Some(format!(
            "winch speed {:.0} rad/s is beyond {omega_limit:.0} rad/s",
            x.omega
        ));
    }
    None
}

/// Checks that a heave configuration can run (the same check [`simulate`] makes first).
pub fn check_heave(heave: &HeaveConfig) -> Result<(), HeaveError> {
    HeaveGenerator::new(heave).map(|_| ())
}
