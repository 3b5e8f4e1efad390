//! Landing and lift-off (issue 30): the task's mode, hanging or landed, and the swaps between
//! the position law of the bank and the constant-tension law ([`ahc_control::TensionConfig`]).
//!
//! The winch does not know where the seabed is; it knows its tension. With the load hanging at
//! rest the tension at the sheave is its weight in water `W` and the rope's `w L` (L the wire
//! out, [`ahc_plant::subsea`] S2). A load that lands takes its weight off the rope while the
//! operator's payout goes on:
//!
//! * **Touchdown**: the tension below `w L + TOUCH_SHARE · W` for [`TOUCH_TICKS`] fresh samples in
//!   a row, while compensating and the operator lowers at an approach speed (at most
//!   [`APPROACH_M_S`]), swaps to the constant-tension law at that tick, primed on the position law's last outputs (bumpless, as a switch of the bank is),
//!   its set-point starting at the tension measured and ramped to `w L + LANDED_SHARE · W`.
//!   The operator's profile stops where it is: the load is down. The approach is the
//!   operator's word that a landing is due (the commanded depth near the seabed): a hanging
//!   load's tension also dips when the drum stops hard (the admission check's start from the
//!   governor's speed took it under the touchdown's share for longer than its ticks), and
//!   a load at rest or lowered fast is never taken for landed. Landed at full speed, it is the
//!   envelope's slack-rope trip that stops the payout.
//! * **Held**: the law holds the set-point; the drum follows the ship by itself.
//! * **Lift-off**: a `hoist` or a `goto` shallower than the wire out ramps the set-point to the
//!   full hanging tension at [`LIFT_RATE`] of `W` a second; once the tension measured reaches
//!   `w L + LIFT_SHARE · W` the load is all but off the bottom, and the task swaps back to the
//!   position law (primed on the tension law's outputs), the operator's profile restarted at
//!   the payout where the drum is, and the request that lifted it put in place.
//!
//! A request that would drive a landed load into the seabed (`lower`, a deeper `goto`) or give
//! it to the ship (`disengage`) is refused ([`crate::operate::OpRefusal::Landed`]).

use crate::TICK_S;
use crate::operate::OpCommand;
use ahc_control::{TensionConfig, TensionState};

/// Touchdown: the share of the load's weight in water left on the rope, and for how many fresh
/// samples in a row (below the landed share: the law's first set-point is the tension
/// measured, ramped up to the landed one). At the operator's landing speed (0.05 m/s) and 100 m of rope (1e5 N/m) the
/// tension falls 5 kN/s once the load is down: 0.8 s from hanging to 0.55 of the load's
/// weight, 38 mm of rope.
pub const TOUCH_SHARE: f64 = 0.55;
pub const TOUCH_TICKS: u32 = 20;
/// The fastest lowering that is a landing approach, m/s (the shipped approach is 0.05 m/s; DNV
/// guidance on subsea lifts plans a landing at a few cm/s, the splash zone's speeds aside).
pub const APPROACH_M_S: f64 = 0.1;
/// Landed: the share of the load's weight the rope keeps. The rope stays well taut (its slack
/// trip is at `t_min`) and the load stays down with 40 % of its weight on the seabed. The
/// share is set by the winch envelope's floor: the displacement whose torque carries 4.37 kN
/// at the sheave for a landed load (`winch` W2, written for a hanging load; the drive, which
/// does not know the mode, applies the same floor). At 0.5 of the shipped block's 8.53 kN and
/// 13 m of rope the set-point was 4.38 kN, on the floor: the envelope cut the law's piston
/// whenever its feedforward dipped, and the tension left its ±5 % (−7.7 %). At 0.6 it is
/// 5.24 kN, 0.5 mm of piston above the floor.
pub const LANDED_SHARE: f64 = 0.6;
/// Lift-off: the share of the load's weight on the rope at which the position law takes it
/// back, and the set-point's ramp, share of the load's weight per second (from the landed
/// share to lift-off in 1.75 s: a load on a soft seabed breaks out gently).
pub const LIFT_SHARE: f64 = 0.95;
pub const LIFT_RATE: f64 = 0.2;

/// What the task needs to land a load (a plant with a rope in water): the law and the weights.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LandingConfig {
    pub law: TensionConfig,
    /// The load's weight in water W, N, and the rope's, N/m (S2).
    pub load_weight_n: f64,
    pub rope_weight_n_per_m: f64,
    /// The wire out at the start, m (the payout's zero).
    pub wire_start_m: f64,
}

/// The task's mode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Mode {
    /// The load hangs; the position law of the bank runs. `low`: fresh samples in a row with
    /// the tension under the touchdown's.
    Hanging { low: u32 },
    /// The load is down; the tension law holds `set_n`, ramped toward `to_n`, N.
    Landed { set_n: f64, to_n: f64 },
    /// Lifting off: the set-point ramped to the hanging tension; `then` is the request that
    /// asked for it, put in place at lift-off.
    Lifting { set_n: f64, then: OpCommand },
}

impl Default for Mode {
    fn default() -> Self {
        Mode::Hanging { low: 0 }
    }
}

/// The mode and the tension law's state (`Copy`, the task's).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Landing {
    pub mode: Mode,
    pub law: TensionState,
    /// This process restarted into a running group and has not resumed yet
    /// ([`crate::ControllerTask::start_safe`]): the operator's payout and the mode are the
    /// winch's, found at the first resume.
    pub restarted: bool,
}

/// What a tick's sample does to the mode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Transition {
    None,
    /// Touchdown: swap to the tension law.
    Landed,
    /// Lift-off: swap back, then put this request in place.
    Lifted(OpCommand),
}

impl LandingConfig {
    /// For `plant`, with a rope and water (a load in air, or on the paper's spring, is not
    /// landed by this winch: `None`). The law's gains, swept on `lower-land` (100 m) and its
    /// seabed at 13 m: c_a = 5 000 N·s/m damps the drum on 100 m of rope at ζ ≈ 0.5 (T4); k_p is
    /// what holds the first 0.1 s after the swap, when the drum still pays out the approach:
    /// the tension undershoots its set-point by 5.6 / 7.7 % (100 / 13 m) at k_p = 0.5, 4.7 / 6.4 %
    /// at 1, 3.8 / 4.8 % at 2 (shipped; c_a = 10 000 did worse), and from 1 s on holds within
    /// 0.3 / 1.0 %; k_i = 5 /s. Stable on the stiffest rope, landed at 10.6 m (within 0.4 %).
    pub fn for_plant(plant: &ahc_plant::Plant) -> Option<Self> {
        let (rope, water) = (plant.rope()?, plant.subsea()?.water?);
        let p = plant.params();
        let rr = plant.rope_ratio();
        let torque_per_m = p.p_s_pa * p.d_max_m3_per_rad() / p.x_gmax_m;
        let piston_loop_rad_s = 100.0;
        Some(Self {
            law: TensionConfig {
                rope_ratio_m: rr,
                torque_per_m,
                inertia_kg_m2: p.j_er_kg_m2,
                viscous_nm_s: p.b_er,
                kp: 2.0,
                ki_per_s: 5.0,
                damping_n_s_per_m: 5000.0,
                piston_loop_rad_s,
                piston_gain_a_per_m: piston_loop_rad_s * p.a_g_m2 / p.k_v,
                stroke_m: p.x_gmax_m,
                valve_max_a: p.i_max_a,
                h: TICK_S,
            },
            load_weight_n: (p.m_eq_kg - water.rho_kg_m3 * water.volume_m3) * p.g_m_s2,
            rope_weight_n_per_m: rope.weight_n_per_m,
            wire_start_m: plant.start_length_m(),
        })
    }

    /// The tension at the sheave with `share` of the load's weight on the rope and `payout_m`
    /// paid out since the start, N.
    #[inline]
    pub fn tension_n(&self, share: f64, payout_m: f64) -> f64 {
        self.rope_weight_n_per_m * (self.wire_start_m + payout_m) + share * self.load_weight_n
    }

    /// One fresh sample's effect on the mode (`approaching`: the operator's profile lowers at
    /// an approach speed; `compensating`: engaged, no blend under way), and the set-point's
    /// ramp.
    pub(crate) fn step(
        &self,
        mode: &mut Mode,
        tension_n: f64,
        payout_m: f64,
        approaching: bool,
        compensating: bool,
    ) -> Transition {
        let ramp = LIFT_RATE * self.load_weight_n * TICK_S;
        match mode {
            Mode::Hanging { low } => {
                let under = tension_n < self.tension_n(TOUCH_SHARE, payout_m);
                *low = if under && approaching && compensating {
                    *low + 1
                } else {
                    0
                };
                if *low < TOUCH_TICKS {
                    return Transition::None;
                }
                *mode = Mode::Landed {
                    set_n: tension_n,
                    to_n: self.tension_n(LANDED_SHARE, payout_m),
                };
                Transition::Landed
            }
            Mode::Landed { set_n, to_n } => {
                *set_n += (*to_n - *set_n).clamp(-ramp, ramp);
                Transition::None
            }
            Mode::Lifting { set_n, then } => {
                if tension_n >= self.tension_n(LIFT_SHARE, payout_m) {
                    let then = *then;
                    *mode = Mode::default();
                    return Transition::Lifted(then);
                }
                *set_n = (*set_n + ramp).min(self.tension_n(1.0, payout_m));
                Transition::None
            }
        }
    }
}

impl Mode {
    /// The tension law's set-point, N (`None`: hanging, the position law runs).
    pub fn set_n(&self) -> Option<f64> {
        match self {
            Mode::Hanging { .. } => None,
            Mode::Landed { set_n, .. } | Mode::Lifting { set_n, .. } => Some(*set_n),
        }
    }
}

impl<C: ahc_control::Law> crate::ControllerTask<C> {
    /// The tension law and its set-point while the load is landed or lifting off (`None`:
    /// hanging, the bank's law runs).
    #[inline]
    pub(crate) fn landed(&self) -> Option<(TensionConfig, f64)> {
        Some((self.cfg.landing?.law, self.landing.mode.set_n()?))
    }

    /// The mode on tick `k`'s fresh plant sample `p` (`h` the heave carried to `k`), and the
    /// swap it makes: at touchdown to the tension law, primed on what the bank's law applied
    /// last; at lift-off back to the bank's law, primed on what the tension law applied, the
    /// operator's profile restarted where the drum is.
    #[inline]
    pub(crate) fn land(&mut self, k: u64, h: &crate::HeaveIn, p: &crate::PlantIn) {
        let Some(cfg) = self.cfg.landing else {
            return;
        };
        let v = self.payout.vel_m_s;
        let approaching = v > 0.0 && v <= APPROACH_M_S;
        let compensating = self.compensation.engaged && self.compensation.weight(k).is_none();
        let step = cfg.step(
            &mut self.landing.mode,
            p.tension_n,
            p.payout_m,
            approaching,
            compensating,
        );
        match step {
            Transition::None => {}
            Transition::Landed => {
                self.advance_payout(k);
                self.cfg.operating.halt(&mut self.payout);
                let (inputs, _) = self.reference(k, h, p, &self.payout);
                let applied = self.bank[self.active].last_output(&self.state);
                let set_n = self.landing.mode.set_n().unwrap_or(p.tension_n);
                cfg.law
                    .prime(&mut self.landing.law, &inputs, set_n, &applied);
            }
            Transition::Lifted(then) => {
                // The profile at the payout where the drum is: the reference is the payout.
                let (heave, _) = self.reference(k, h, p, &crate::operate::Payout::default());
                self.payout = crate::operate::Payout {
                    pos_m: p.payout_m - heave.heave_m,
                    ..Default::default()
                };
                self.payout_k = Some(k);
                let op = self.operating_point(k, h, p, self.landing.law.last);
                self.bank[self.active].prime(&mut self.state, &op);
                self.cfg.operating.apply(&mut self.payout, then);
            }
        }
    }

    /// A restarted task's first resume at tick `k`, on the fresh samples `h`, `p`, with a rope
    /// at depth: its operator's profile starts where the drum is (the reference is the payout,
    /// the heave's part aside), not at the run's start: from 0 the resume's blend would haul a
    /// load lowered 90 m back up by 90 m at the governor's speed. A tension under the
    /// touchdown's share is a landed load (held at constant tension from the tension read: the
    /// approach that found the landing is not there to find it again). (The paper's plant
    /// keeps the blend back to its fixed trajectory.)
    pub(crate) fn rejoin(&mut self, k: u64, h: &crate::HeaveIn, p: &crate::PlantIn) {
        if !std::mem::take(&mut self.landing.restarted) || !self.cfg.operating.at_depth {
            return;
        }
        let (heave, _) = self.reference(k, h, p, &crate::operate::Payout::default());
        self.payout = crate::operate::Payout {
            pos_m: p.payout_m - heave.heave_m,
            ..Default::default()
        };
        self.payout_k = Some(k);
        if let Some(cfg) = self.cfg.landing
            && p.tension_n < cfg.tension_n(TOUCH_SHARE, p.payout_m)
        {
            self.landing.mode = Mode::Landed {
                set_n: p.tension_n,
                to_n: cfg.tension_n(LANDED_SHARE, p.payout_m),
            };
        }
    }

    /// Whether a landed load refuses `cmd`: anything that would lower it into the seabed or
    /// hand it to the ship.
    pub(crate) fn landed_refuses(&self, cmd: OpCommand) -> bool {
        if self.landing.mode.set_n().is_none() {
            return false;
        }
        let wire_now = self.cfg.operating.wire_start_m
            + self.last_plant.map_or(self.payout.pos_m, |p| p.payout_m);
        match cmd {
            OpCommand::Stop | OpCommand::Hoist(_) => false,
            OpCommand::Goto(wire, _) => wire >= wire_now,
            OpCommand::Lower(_) | OpCommand::Engage | OpCommand::Disengage => true,
        }
    }

    /// A landed load's admitted request (`true`: taken here): a hoist or a shallower goto
    /// lifts it off (put in place at lift-off), a stop cancels a lift.
    pub(crate) fn lift(&mut self, cmd: OpCommand) -> bool {
        let Some(cfg) = self.cfg.landing else {
            return false;
        };
        let payout = self.last_plant.map_or(0.0, |p| p.payout_m);
        self.landing.mode = match (self.landing.mode, cmd) {
            (Mode::Hanging { .. }, _) => return false,
            (Mode::Landed { set_n, .. } | Mode::Lifting { set_n, .. }, OpCommand::Stop) => {
                Mode::Landed {
                    set_n,
                    to_n: cfg.tension_n(LANDED_SHARE, payout),
                }
            }
            (Mode::Landed { set_n, .. } | Mode::Lifting { set_n, .. }, then) => {
                Mode::Lifting { set_n, then }
            }
        };
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg() -> LandingConfig {
        let mut p = ahc_plant::PlantParams::table2();
        p.subsea.rope = Some(ahc_plant::Rope {
            ea_n: 1e7,
            damping_ratio: 0.05,
            mass_kg_per_m: 1.07,
            weight_n_per_m: 9.1,
            on_drum_m: 1200.0,
        });
        p.subsea.water = Some(ahc_plant::Water {
            rho_kg_m3: 1025.0,
            volume_m3: 0.127,
            added_mass_coeff: 0.69,
            drag_coeff: 1.05,
            area_m2: 0.253,
        });
        LandingConfig::for_plant(&ahc_plant::Plant::new(p).unwrap()).unwrap()
    }

    /// Touchdown takes [`TOUCH_TICKS`] samples in a row under its tension, compensating and on
    /// an approach; a shorter dip, no approach or a blend starts the count again.
    #[test]
    fn touchdown_needs_the_tension_low_for_its_ticks_while_compensating_on_an_approach() {
        let c = cfg();
        let low = c.tension_n(TOUCH_SHARE, 0.0) - 1.0;
        let mut m = Mode::default();
        for _ in 0..TOUCH_TICKS - 1 {
            assert_eq!(c.step(&mut m, low, 0.0, true, true), Transition::None);
        }
        // A sample back up (the rope's mode in a wave) starts again.
        c.step(&mut m, c.tension_n(1.0, 0.0), 0.0, true, true);
        for _ in 0..TOUCH_TICKS - 1 {
            c.step(&mut m, low, 0.0, true, true);
        }
        assert_eq!(
            m,
            Mode::Hanging {
                low: TOUCH_TICKS - 1
            }
        );
        for (approaching, compensating) in [(false, true), (true, false)] {
            let mut m = Mode::default();
            for _ in 0..2 * TOUCH_TICKS {
                c.step(&mut m, low, 0.0, approaching, compensating);
            }
            assert_eq!(m, Mode::Hanging { low: 0 });
        }
        let mut m = Mode::default();
        let mut t = Transition::None;
        for _ in 0..TOUCH_TICKS {
            t = c.step(&mut m, low, 0.0, true, true);
        }
        assert_eq!(t, Transition::Landed);
        assert_eq!(m.set_n(), Some(low), "starts at the tension measured");
    }

    /// Landed, the set-point ramps to the landed share; lifting, to the hanging tension, and
    /// the swap back comes once the tension measured reaches the lift-off share.
    #[test]
    fn the_set_point_ramps_and_the_lift_off_comes_at_its_share() {
        let c = cfg();
        let landed = c.tension_n(LANDED_SHARE, 4.0);
        let mut m = Mode::Landed {
            set_n: c.tension_n(TOUCH_SHARE, 4.0),
            to_n: landed,
        };
        for _ in 0..2_000 {
            c.step(&mut m, landed, 4.0, false, true);
        }
        assert_eq!(m.set_n(), Some(landed));
        let then = OpCommand::Hoist(0.1);
        let mut m = Mode::Lifting {
            set_n: landed,
            then,
        };
        let lift = c.tension_n(LIFT_SHARE, 4.0);
        // (LIFT_RATE of the weight a second: 1.75 s from the landed share to lift-off's.)
        for _ in 0..1_750 {
            assert_eq!(
                c.step(&mut m, lift - 1.0, 4.0, false, true),
                Transition::None
            );
        }
        assert!(m.set_n().unwrap() > lift - 1.0);
        assert_eq!(
            c.step(&mut m, lift, 4.0, false, true),
            Transition::Lifted(then)
        );
        assert_eq!(m, Mode::default());
    }
}
