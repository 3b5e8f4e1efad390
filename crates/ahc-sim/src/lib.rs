//! The offline simulator: plant, controller and heave source in one loop, one control tick at a time.
//!
//! One tick k (t = k h, h = 1 ms), in the order the real-time processes follow:
//! 1. the heave source gives the measured heave at t and the heave acceleration at t + h/2;
//! 2. the plant's sensors are read at t;
//! 3. the controller turns heave and sensors into a valve current (or, in a bump test, the
//!    equilibrium current plus the bump);
//! 4. the plant integrates from t to t + h with the current held (zero-order hold) and the mid-tick
//!    heave acceleration applied to the load, in `substeps` RK4 steps.
//!
//! The row written for tick k holds the heave, the sensors at t and the current commanded at t.

use ahc_control::{ControlInputs, ControlOutputs, Controller, ControllerState, OperatingPoint};
use ahc_heave::{HeaveConfig, HeaveError, HeaveGenerator};
use ahc_metrics::{Compensation, CompensationAccumulator, StepInfo, step_info};
use ahc_plant::{Plant, PlantInput, PlantState};

/// What drives the valve. (Unboxed on purpose, like [`Controller`]: no allocation to build a run.)
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Drive {
    /// Closed loop under a controller.
    Closed(Controller),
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
}

/// One row of the trace, SI units (heave and load positive up, winch speed positive hauling in).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TraceRow {
    pub t_s: f64,
    /// Measured heave, m.
    pub heave_m: f64,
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
    pub const CSV_HEADER: &'static str = "t_s,heave_m,load_m,piston_m,winch_speed_rad_s,pressure_pa,tension_n,valve_a,payout_m,winch_speed_ref_rad_s,piston_ref_m,hydraulic_power_w";
}

/// What a run measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    pub compensation: Compensation,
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
    let i_eq = plant.equilibrium_current_a();
    let i_max = plant.params().i_max_a;
    let omega_limit = MAX_SPEED_FACTOR * plant.params().omega_max_rad_s();

    let mut x: PlantState = plant.equilibrium();
    let mut ctl_state = ControllerState::default();
    if let Drive::Closed(c) = &run.drive {
        c.prime(&mut ctl_state, &equilibrium_operating_point(plant));
    }

    let mut acc = CompensationAccumulator::new(run.eval_start_s);
    let mut step_trace = run.step_at_s.map(|_| {
        (
            Vec::with_capacity(n as usize),
            Vec::with_capacity(n as usize),
        )
    });
    let (mut valve_peak_a, mut saturated) = (0.0f64, 0u64);

    for _ in 0..n {
        let tick = heave.next_tick();
        let y = plant.outputs(&x);
        let inputs = ControlInputs {
            heave_m: tick.measured.pos_m,
            payout_m: y.payout_m,
            winch_speed_rad_s: y.winch_speed_rad_s,
            piston_m: y.piston_m,
        };
        let out = match &run.drive {
            Drive::Closed(c) => c.process(&mut ctl_state, &inputs),
            Drive::Bump { step_a, at_s } => ControlOutputs {
                valve_a: i_eq + if tick.t_s >= *at_s { *step_a } else { 0.0 },
                ..Default::default()
            },
        };
        let row = TraceRow {
            t_s: tick.t_s,
            heave_m: tick.measured.pos_m,
            load_m: tick.measured.pos_m - y.payout_m,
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
        acc.push(row.t_s, row.heave_m, row.load_m);
        if let Some((t, p)) = &mut step_trace {
            t.push(row.t_s);
            p.push(row.payout_m);
        }
        valve_peak_a = valve_peak_a.max(out.valve_a.abs());
        if out.valve_a.abs() >= i_max {
            saturated += 1;
        }

        let input = PlantInput {
            valve_a: out.valve_a,
            heave_acc_m_s2: tick.load_acc_mid_m_s2,
            brake: false,
        };
        plant.step(&mut x, &input, h, run.substeps);

        if let Some(what) = diverged(&x, &out, y.payout_m, omega_limit) {
            let hint = match &run.drive {
                Drive::Closed(c) => match c.eso_report() {
                    Some(r) if r.iter().any(|&v| v >= 1.0) => format!(
                        " (the controller's discrete ESO is unstable: spectral radii outer/middle/inner {:.2}/{:.2}/{:.2})",
                        r[0], r[1], r[2]
                    ),
                    _ => String::new(),
                },
                Drive::Bump { .. } => String::new(),
            };
            return Err(SimError::Diverged {
                t_s: tick.t_s + h,
                what,
                hint,
            });
        }
    }

    let step = match (&step_trace, run.step_at_s) {
        (Some((t, p)), Some(at)) => step_info(t, p, at, 0.05),
        _ => None,
    };
    Ok(Summary {
        compensation: acc.finish(),
        step,
        energy_motor_j: x.e_motor_j,
        energy_recovered_j: x.e_pump_j,
        energy_dissipated_j: x.e_diss_j,
        ticks: n,
        valve_peak_a,
        valve_saturated_fraction: saturated as f64 / n.max(1) as f64,
    })
}

/// The operating point at the plant's static equilibrium: nothing moves, the middle loop holds the
/// piston where the load is held, the inner loop holds the leakage current.
pub fn equilibrium_operating_point(plant: &Plant) -> OperatingPoint {
    let eq = plant.equilibrium();
    let y = plant.outputs(&eq);
    OperatingPoint {
        inputs: ControlInputs {
            heave_m: 0.0,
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
