//! The closed-loop check every controller passes before it may run, at start-up and on a retune
//! (ADRC and PID alike): the candidate, inside this task (envelope and slew included), compensates
//! the paper's sine (0.5 m, 10 s) on the nonlinear plant model for [`CHECK_S`]. Refused when it
//! does not settle: a non-finite command, a load that moves more than the ship over the last
//! period (ζ < [`MIN_ZETA`]), or motion that still grows (the last half period's RMS more than
//! [`MAX_GROWTH`] times the one before, plus 1 mm).
//!
//! Why a simulated check and not a linearised one: the loops act through saturations (valve,
//! stroke, rope speed) and the ADRC's fal() nonlinearity, so a linearisation at the equilibrium
//! says nothing about the limit cycles that made retunes harmful (issue 15: `h1 = 1e308` gave
//! ζ = −377 %); the model run sees them. Its cost: ≈ 20 000 plant ticks, ≈ 25 ms, off the
//! real-time thread (the control thread, or the loading of a run file).

use crate::{ControllerTask, HeaveIn, Input, PlantIn, TICK_S, TaskConfig};
use ahc_control::Law;
use ahc_plant::{Plant, PlantInput};

/// Length of the check, s (two periods of the sine: the first to start, the second scored).
pub const CHECK_S: f64 = 20.0;
/// The smallest ζ over the scored period (0: the load moves as much as the ship, uncompensated).
pub const MIN_ZETA: f64 = 0.0;
/// How much the load's RMS motion may grow from one half period to the next, at most.
pub const MAX_GROWTH: f64 = 2.0;

const AMPLITUDE_M: f64 = 0.5;
const PERIOD_S: f64 = 10.0;

/// What the check measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopCheck {
    /// ζ over the scored period.
    pub zeta: f64,
    /// RMS of the load's motion over the two halves of the scored period, m.
    pub rms_halves_m: [f64; 2],
}

/// Why a controller was refused.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum UnstableLoop {
    #[error("its command is not finite at t = {t_s:.3} s of the closed-loop check")]
    NonFinite { t_s: f64 },
    #[error(
        "in the closed-loop check (the paper's sine on the plant model) the load moves more than the ship: zeta {:.1} % (at least {:.0} % needed)",
        100.0 * .0.zeta,
        100.0 * MIN_ZETA
    )]
    Amplifies(LoopCheck),
    #[error(
        "in the closed-loop check (the paper's sine on the plant model) the load's motion still grows: RMS {:.1} mm then {:.1} mm",
        1e3 * .0.rms_halves_m[0],
        1e3 * .0.rms_halves_m[1]
    )]
    Grows(LoopCheck),
    /// The winch's envelope tripped during the check (overspeed, slack rope, overload, the
    /// piston at its stop): a law that runs the winch out of its limits on the paper's sine is
    /// not admitted.
    #[error(
        "in the closed-loop check (the paper's sine on the plant model) it tripped the winch's envelope at t = {t_s:.3} s ({cause})"
    )]
    Tripped { t_s: f64, cause: &'static str },
}

/// Runs the check (module docs).
pub fn closed_loop<C: Law>(plant: &Plant, c: &C) -> Result<LoopCheck, UnstableLoop> {
    let start = crate::equilibrium_operating_point(plant);
    let mut cfg = TaskConfig::for_plant(plant, crate::DEFAULT_STALE_TICKS);
    // The law's own behaviour, not the envelope's: the bounds off (a law they alone held in
    // bounds would pass), the trips on (one that runs the winch out of its limits does not).
    cfg.winch = cfg.winch.trips_only();
    let mut task = ControllerTask::new(vec![c.clone()], &start, cfg, vec![]);
    let mut x = plant.equilibrium();
    let payout0 = plant.outputs(&x).payout_m;
    let n = (CHECK_S / TICK_S).round() as u64;
    let half = n / 4;
    let (mut load2, mut heave2, mut halves) = (0.0, 0.0, [0.0f64; 2]);
    let w = std::f64::consts::TAU / PERIOD_S;
    for k in 0..n {
        let t = k as f64 * TICK_S;
        let (s, co) = (w * t).sin_cos();
        let y = plant.outputs(&x);
        let heave = HeaveIn {
            seq: k,
            heave_m: AMPLITUDE_M * s,
            rate_m_s: AMPLITUDE_M * w * co,
            acc_m_s2: -AMPLITUDE_M * w * w * s,
            ..Default::default()
        };
        let p = PlantIn::sensed(k, &y);
        let cmd = task.tick(k, Input::Admitted(heave), Input::Admitted(p));
        if !cmd.valve_a.is_finite() || task.counters().nonfinite_outputs > 0 {
            return Err(UnstableLoop::NonFinite { t_s: t });
        }
        if task.safe_state() {
            // Fresh inputs every tick: only a trip brings the safe state here.
            let cause = task
                .counters()
                .accounts
                .episodes_by_cause()
                .find(|(_, n)| *n > 0)
                .map_or("safe state", |(name, _)| name);
            return Err(UnstableLoop::Tripped { t_s: t, cause });
        }
        if k >= n / 2 {
            let load = heave.heave_m - (y.payout_m - payout0);
            load2 += load * load;
            heave2 += heave.heave_m * heave.heave_m;
            halves[usize::from(k >= n / 2 + half)] += load * load;
        }
        let tm = t + 0.5 * TICK_S;
        let u = PlantInput {
            valve_a: cmd.valve_a,
            heave_acc_m_s2: -AMPLITUDE_M * w * w * (w * tm).sin(),
            brake: cmd.brake_request,
        };
        plant.step(&mut x, &u, TICK_S, 10);
    }
    let rms = |sum2: f64| (sum2 / half as f64).sqrt();
    let check = LoopCheck {
        zeta: 1.0 - (load2 / heave2).sqrt(),
        rms_halves_m: [rms(halves[0]), rms(halves[1])],
    };
    // (A NaN ζ, from a load that left every float behind, is refused too.)
    if check.zeta.is_nan() || check.zeta < MIN_ZETA {
        Err(UnstableLoop::Amplifies(check))
    } else if check.rms_halves_m[1] > MAX_GROWTH * check.rms_halves_m[0] + 1e-3 {
        Err(UnstableLoop::Grows(check))
    } else {
        Ok(check)
    }
}

/// Why a controller may not run on this plant.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum NotAdmitted {
    #[error(transparent)]
    Envelope(#[from] crate::EnvelopeError),
    #[error(transparent)]
    Unstable(#[from] UnstableLoop),
}

/// The admission rule, written once: a controller may run (at start-up, as a scheduled change,
/// as a retune) when its limits are inside the plant's [`crate::Envelope`] and it passes the
/// closed-loop check on the plant.
#[derive(Debug, Clone)]
pub struct Admission {
    pub envelope: crate::Envelope,
    plant: Plant,
}

impl Admission {
    pub fn for_plant(plant: &Plant) -> Self {
        Self {
            envelope: crate::Envelope::for_plant(plant.params()),
            plant: plant.clone(),
        }
    }

    /// What the check measured, or why the controller is refused. ≈ 25 ms: never on the
    /// real-time thread.
    pub fn admit<C: Law>(&self, c: &C) -> Result<LoopCheck, NotAdmitted> {
        self.envelope.admits(c)?;
        Ok(closed_loop(&self.plant, c)?)
    }
}
