//! The closed-loop check every controller passes before it may run, at start-up and on a retune
//! (ADRC and PID alike): the candidate, inside this task (envelope and slew included), compensates
//! the paper's sine (0.5 m, 10 s) on the nonlinear plant model for [`CHECK_S`]. Refused when it
//! does not settle: a non-finite command, a load that moves more than the ship over the last
//! period (ζ < [`MIN_ZETA`]), or motion that still grows (the last half period's RMS more than
//! [`MAX_GROWTH`] times the one before, plus 1 mm), or a trip of the winch's envelope.
//!
//! It starts from rest (the law alone) and from the edges of what the envelope lets a law reach
//! (the law inside the envelope; [`Start::edges`]); a change asked for while the winch runs
//! also from where it is then ([`Admission::admit_now`]). Issue 25: laws that settle from rest
//! but not from the drum at the governor's speed exist among the retunes inside every domain.
//!
//! Why a simulated check and not a linearised one: the loops act through saturations (valve,
//! stroke, rope speed) and the ADRC's fal() nonlinearity, so a linearisation at the equilibrium
//! says nothing about the limit cycles that made retunes harmful (issue 15: `h1 = 1e308` gave
//! ζ = −377 %); the model run sees them. Its cost: ≈ 20 000 plant ticks, ≈ 25 ms, off the
//! real-time thread (the control thread, or the loading of a run file); the admission runs three.

use crate::{ControllerTask, HeaveIn, Input, PlantIn, TICK_S, TaskConfig};
use ahc_control::Law;
use ahc_plant::{Plant, PlantInput, PlantOutputs, PlantState};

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

/// Where a check starts: the winch's state and the valve current applied there. The law is primed
/// at it as a change primes the incoming law (bumpless, [`crate::operating_point_at`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Start {
    pub x: PlantState,
    /// A.
    pub valve_a: f64,
}

impl Start {
    /// The static equilibrium, where a run starts.
    pub fn equilibrium(plant: &Plant) -> Self {
        Self {
            x: plant.equilibrium(),
            valve_a: plant.equilibrium_current_a(),
        }
    }

    /// Where the winch is now, as its sensors read it ([`Plant::state_from_outputs`]).
    pub fn sensed(plant: &Plant, y: &PlantOutputs, valve_a: f64) -> Self {
        Self {
            x: plant.state_from_outputs(y),
            valve_a,
        }
    }

    /// Where the winch is as the task last sensed it (`p`), with `valve_a` applied; the
    /// pressure not sensed is the one that holds the piston against its spring.
    pub fn plant_in(plant: &Plant, p: &PlantIn, valve_a: f64) -> Self {
        let y = PlantOutputs {
            piston_m: p.piston_m,
            winch_speed_rad_s: p.winch_speed_rad_s,
            payout_m: p.payout_m,
            load_below_m: p.payout_m,
            pressure_pa: plant.spring_pressure_pa(p.piston_m),
            tension_n: p.tension_n,
            hydraulic_power_w: 0.0,
        };
        Self::sensed(plant, &y, valve_a)
    }

    /// The edges of what the winch's envelope lets any law reach: the drum at the governor's
    /// speed ((1 + [`crate::winch::GOVERNOR_MARGIN`]) n_max), paying out and hauling in, the load and the
    /// piston at the equilibrium's. A law admitted from these and from rest cannot be made
    /// unstable by the state an earlier law left behind, as far as these three reach.
    pub fn edges(plant: &Plant) -> [Self; 2] {
        let w = (1.0 + crate::winch::GOVERNOR_MARGIN) * plant.params().omega_max_rad_s();
        let eq = plant.outputs(&plant.equilibrium());
        [-w, w].map(|winch_speed_rad_s| {
            let y = PlantOutputs {
                winch_speed_rad_s,
                ..eq
            };
            Self::sensed(plant, &y, plant.equilibrium_current_a())
        })
    }
}

/// Runs the check (module docs) from the equilibrium.
pub fn closed_loop<C: Law>(plant: &Plant, c: &C) -> Result<LoopCheck, UnstableLoop> {
    closed_loop_from(plant, c, &Start::equilibrium(plant), Bounds::Off)
}

/// Whether the winch's envelope bounds the law in a check (its trips are always on).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bounds {
    /// The law alone: one the bounds alone held in the envelope would pass with them.
    Off,
    /// The law inside the envelope, as it runs.
    On,
}

/// Runs the check (module docs) from `start`, with or without the winch's bounds. The load's
/// motion is scored as heave − payout, the payout from the equilibrium's (where the law's outer
/// loop aims it: at the heave), whatever the payout at the start: a start away from it is a
/// transient the first period absorbs.
pub fn closed_loop_from<C: Law>(
    plant: &Plant,
    c: &C,
    start: &Start,
    bounds: Bounds,
) -> Result<LoopCheck, UnstableLoop> {
    let mut x = start.x;
    let y0 = plant.outputs(&x);
    let op = crate::operating_point_at(plant, &y0, start.valve_a);
    let mut cfg = TaskConfig::for_plant(plant, crate::DEFAULT_STALE_TICKS);
    if bounds == Bounds::Off {
        cfg.winch = cfg.winch.trips_only();
    }
    // The law's own loop: no operator lowers the load, nothing lands.
    cfg.landing = None;
    let mut task = ControllerTask::new(vec![c.clone()], &op, cfg, vec![]);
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
            heave: crate::Motion {
                pos_m: AMPLITUDE_M * s,
                vel_m_s: AMPLITUDE_M * w * co,
                acc_m_s2: -AMPLITUDE_M * w * w * s,
            },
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
            let load = heave.heave.pos_m - y.load_below_m;
            load2 += load * load;
            heave2 += heave.heave.pos_m * heave.heave.pos_m;
            halves[usize::from(k >= n / 2 + half)] += load * load;
        }
        let tm = t + 0.5 * TICK_S;
        let u = PlantInput {
            valve_a: cmd.valve_a,
            heave_acc_m_s2: -AMPLITUDE_M * w * w * (w * tm).sin(),
            heave_vel_m_s: AMPLITUDE_M * w * (w * tm).cos(),
            heave_m: AMPLITUDE_M * (w * tm).sin(),
            brake: cmd.brake_request.is_some(),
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

/// Where a refused check started.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StartedAt {
    /// The equilibrium, the law alone ([`Bounds::Off`]).
    Rest,
    /// An edge of [`Start::edges`], the law inside the envelope.
    PayingOut,
    HaulingIn,
    /// The winch's state when the change was asked for, the law inside the envelope.
    Now,
}

impl std::fmt::Display for StartedAt {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            StartedAt::Rest => "from rest",
            StartedAt::PayingOut => "from paying out at the governor's speed",
            StartedAt::HaulingIn => "from hauling in at the governor's speed",
            StartedAt::Now => "from the winch's state now",
        })
    }
}

/// Why a controller may not run on this plant.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum NotAdmitted {
    #[error(transparent)]
    Envelope(#[from] crate::EnvelopeError),
    /// (From rest the message is the check's alone, as before the other starts existed.)
    #[error("{why}{}", if *from == StartedAt::Rest { String::new() } else { format!(", started {from}") })]
    Unstable { from: StartedAt, why: UnstableLoop },
}

/// The admission rule, written once: a controller may run (at start-up, as a scheduled change,
/// as a retune) when its limits are inside the plant's [`crate::Envelope`] and it passes the
/// closed-loop check on the plant: the law alone from rest, and inside the winch's envelope from
/// the envelope's edges ([`Start::edges`]); a change asked for while the winch runs also from
/// the winch's state then ([`Admission::admit_now`]).
///
/// What that proves: on the plant model and the paper's sine, the law settles without a trip
/// from those starts, so a sequence of admitted changes cannot leave the next law a state it
/// was not checked from, as far as the edges reach (the speed band; not the load's or the
/// piston's far states, nor another sea). What it does not: the real winch is not the model,
/// the sea is not the sine, and a sensor can lie. The winch's envelope ([`crate::winch`]) is
/// there for those: it bounds and trips whatever the check did not see.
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

    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// What the check measured from rest, or why the controller is refused. Three checks,
    /// ≈ 60 ms: never on the real-time thread.
    pub fn admit<C: Law>(&self, c: &C) -> Result<LoopCheck, NotAdmitted> {
        self.envelope.admits(c)?;
        let refused = |from| move |why| NotAdmitted::Unstable { from, why };
        let rest = closed_loop(&self.plant, c).map_err(refused(StartedAt::Rest))?;
        let [out, haul] = Start::edges(&self.plant);
        for (start, from) in [(out, StartedAt::PayingOut), (haul, StartedAt::HaulingIn)] {
            closed_loop_from(&self.plant, c, &start, Bounds::On).map_err(refused(from))?;
        }
        Ok(rest)
    }

    /// The check of a controller already admitted, from the winch's state `now` (a switch or a
    /// retune asked for while the winch runs; ≈ 20 ms).
    pub fn admit_now<C: Law>(&self, c: &C, now: &Start) -> Result<LoopCheck, NotAdmitted> {
        closed_loop_from(&self.plant, c, now, Bounds::On).map_err(|why| NotAdmitted::Unstable {
            from: StartedAt::Now,
            why,
        })
    }
}
