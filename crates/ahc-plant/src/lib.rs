//! The winch plant of Li et al., J. Mar. Sci. Eng. 2024, 12, 346 (eqs. 1-11), as plain Rust.
//!
//! Knows nothing of configuration files, IPC or time: [`Plant::step`] advances a [`PlantState`] by one
//! control tick under a held [`PlantInput`], with fixed-step RK4 substeps (the reference);
//! [`ExactStep`] advances it exactly where the plant is linear (the zero-order-hold transition
//! matrices of each regime), and [`Stepper`] is either, as a run chooses ([`Integrator`]).
//!
//! # Frame and signs (used everywhere in this project)
//! * Ship heave `x_h` is positive **up**; its acceleration `a_h` likewise.
//! * The plant is written in ship-relative coordinates. `s` is the distance of the load below the
//!   ship-fixed sheave (positive **down**), so the load's earth-fixed height is `x_h - s` + const.
//! * The motor shaft angle `theta` and speed `omega` are positive when **hauling in**. The paid-out
//!   (unstretched) rope length is `L0 - (R/i) * theta`.
//! * Rope stretch `dl = s - L0 + (R/i) * theta` (eq. 9-10 rearranged); tension
//!   `T = max(0, k_l dl + C_l dl')` (a rope cannot push).
//! * Load, two-mass form of eq. 11: `m s'' = m g - T + m a_h`. Eq. 11 read literally adds `m g` to a
//!   tension that already contains the static stretch, counting gravity twice. With heave positive up
//!   the inertial term is `+ m a_h` (a ship accelerating up pulls the sheave away from the load).
//! * Secondary unit, eqs. 7-8 as one signed equation: `J w' = p_s D - B w - (R/i) T`. The unit is a
//!   motor (draws flow from the network) when `p_s D w > 0` and a pump (returns flow) when `< 0`.

mod exact;
mod params;
mod state;
pub mod subsea;

pub use exact::{ExactCounts, ExactStep, Integrator, Regime, Stepper};
pub use params::{PlantError, PlantParams, ValveModel};
pub use state::PlantState;
pub use subsea::{Rope, Seabed, Subsea, Water};

/// What the plant is given for one control tick; held constant over the tick (zero-order hold).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlantInput {
    /// Servo-valve current, A. Saturated at ±`i_max` by the valve itself.
    pub valve_a: f64,
    /// Ship heave acceleration applied to the load, m/s², positive up (taken at mid-tick by callers).
    pub heave_acc_m_s2: f64,
    /// Ship heave rate at the same instant, m/s, positive up: with the load in water its drag
    /// acts on its earth-frame speed ([`subsea`]); unused in air.
    pub heave_vel_m_s: f64,
    /// Ship heave at the same instant, m, positive up: where the sheave is over a seabed
    /// ([`subsea`] S4); unused without one.
    pub heave_m: f64,
    /// The winch brake is asked for (the safe state of the real-time system; not in the paper).
    /// It grips `brake_delay_s` after the request, then brakes the drum with `brake_torque_nm`
    /// at the motor shaft: the drum decelerates and the load through the rope, and the drum
    /// slips while the rope pulls harder than the brake holds.
    pub brake: bool,
}

/// The ship's motion that reaches the load over a tick, positive up: the heave at the tick's
/// start, m, its rate, m/s, and the heave acceleration at mid-tick, m/s².
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct HeaveOverTick {
    pub pos_m: f64,
    pub rate_m_s: f64,
    pub acc_mid_m_s2: f64,
}

impl PlantInput {
    /// The input of a tick of `dt` s: the valve current and the brake as the drive applies them,
    /// the heave acceleration at mid-tick, and the heave rate and position carried to mid-tick
    /// along it (the one rule for `ahc sim` and plant-process).
    #[inline]
    pub fn over_tick(valve_a: f64, brake: bool, heave: HeaveOverTick, dt: f64) -> Self {
        let half = 0.5 * dt;
        Self {
            valve_a,
            heave_acc_m_s2: heave.acc_mid_m_s2,
            heave_vel_m_s: heave.rate_m_s + half * heave.acc_mid_m_s2,
            heave_m: heave.pos_m + half * (heave.rate_m_s + 0.5 * half * heave.acc_mid_m_s2),
            brake,
        }
    }
}

/// What sensors on the real winch would read, derived from a [`PlantState`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlantOutputs {
    /// Control-cylinder piston position, m (positive = displacement hauling in).
    pub piston_m: f64,
    /// Motor shaft speed, rad/s, positive hauling in.
    pub winch_speed_rad_s: f64,
    /// The payout the winch measures, m, positive paying out (down): the paper's load
    /// displacement below its initial ship-relative position (its outer loop closes on the load);
    /// with a `[rope]` the drum's encoder, `−(R/i) θ` (a load at depth is not measured at 1 kHz).
    pub payout_m: f64,
    /// The load's true displacement below its initial ship-relative position, m, positive down
    /// (`payout_m` itself in the paper's plant; the drum's payout plus the rope's stretch with a
    /// `[rope]`). What a run is scored on, not a sensor.
    pub load_below_m: f64,
    /// Control-cylinder pressure difference, Pa.
    pub pressure_pa: f64,
    /// Rope tension, N.
    pub tension_n: f64,
    /// Hydraulic power drawn from the constant-pressure network, W (negative = recovered).
    pub hydraulic_power_w: f64,
}

/// A validated plant: parameters plus the constants derived from them once.
#[derive(Debug, Clone, PartialEq)]
pub struct Plant {
    p: PlantParams,
    /// D_max / x_gmax, m³/(rad·m) (eq. 6).
    disp_gain: f64,
    /// R / i_jt, m/rad: rope metres per motor radian.
    rope_ratio: f64,
    /// 4 β_e / V_t, Pa/m³ (eq. 3).
    hyd_cap: f64,
    /// Unstretched rope length paid out at theta = 0, m.
    l0: f64,
    /// The rope and the load at depth, when the plant has either ([`subsea`]).
    subsea: Option<Subsea>,
    /// Load position `s` at the static equilibrium, m.
    s0: f64,
    /// Reciprocals of the masses and the inertia (the right-hand side runs 40 times a tick).
    inv_m_g: f64,
    inv_m_eq: f64,
    inv_j: f64,
}

impl Plant {
    /// Validates `params` and precomputes the derived constants.
    pub fn new(params: PlantParams) -> Result<Self, PlantError> {
        params.validate()?;
        let disp_gain = params.d_max_m3_per_rad() / params.x_gmax_m;
        let rope_ratio = params.drum_radius_m / params.gear_ratio;
        let hyd_cap = 4.0 * params.beta_e_pa / params.v_t_m3;
        let l0 = params.rope_length_m;
        let subsea = Some(params.subsea).filter(|s| s.rope.is_some() || s.water.is_some());
        let s0 = match subsea {
            None => l0 + params.m_eq_kg * params.g_m_s2 / params.k_l_n_per_m,
            Some(sub) => {
                let a = sub.at(
                    l0,
                    params.m_eq_kg,
                    params.g_m_s2,
                    params.k_l_n_per_m,
                    params.c_l_n_s_per_m,
                );
                l0 + a.load_weight_n / a.k
            }
        };
        Ok(Self {
            subsea,
            inv_m_g: 1.0 / params.m_g_kg,
            inv_m_eq: 1.0 / params.m_eq_kg,
            inv_j: 1.0 / params.j_er_kg_m2,
            p: params,
            disp_gain,
            rope_ratio,
            hyd_cap,
            l0,
            s0,
        })
    }

    pub fn params(&self) -> &PlantParams {
        &self.p
    }

    /// R / i_jt, m of rope per rad of motor shaft.
    pub fn rope_ratio(&self) -> f64 {
        self.rope_ratio
    }

    /// Maximum rope speed at the speed limit n_max, m/s (0.500 m/s for Table 2).
    pub fn max_rope_speed_m_s(&self) -> f64 {
        self.p.omega_max_rad_s() * self.rope_ratio
    }

    /// Maximum static pull at full displacement, N (15.92 kN for Table 2).
    pub fn max_pull_n(&self) -> f64 {
        self.p.p_s_pa * self.p.d_max_m3_per_rad() / self.rope_ratio
    }

    /// Hydraulic natural frequency of the control piston, rad/s: sqrt(4 β_e A_g² / (V_t m_g)).
    pub fn piston_hydraulic_mode_rad_s(&self) -> f64 {
        (self.hyd_cap * self.p.a_g_m2 * self.p.a_g_m2 / self.p.m_g_kg).sqrt()
    }

    /// Displacement of eq. 6, clamped at ±D_max, m³/rad.
    #[inline]
    pub fn displacement(&self, x_g: f64) -> f64 {
        self.disp_gain * x_g.clamp(-self.p.x_gmax_m, self.p.x_gmax_m)
    }

    /// Valve current that holds the static equilibrium (balances the leakage `C_t p`), A.
    pub fn equilibrium_current_a(&self) -> f64 {
        let eq = self.equilibrium();
        self.p.c_t * eq.p / self.p.k_v
    }

    /// The exact static equilibrium: winch at rest, rope tension = m g, the piston at the displacement
    /// whose torque holds the load (eq. 7 with w' = w = 0), the cylinder pressure that holds the piston
    /// against its spring (eq. 5) and the valve flow that balances the leakage (eq. 3).
    pub fn equilibrium(&self) -> PlantState {
        let p = &self.p;
        let tension = self.static_tension_n(self.l0);
        let d = self.rope_ratio * tension / p.p_s_pa;
        let x_g = d / self.disp_gain;
        let pressure = self.spring_pressure_pa(x_g);
        let q = p.c_t * pressure;
        PlantState {
            x_g,
            v_g: 0.0,
            p: pressure,
            q_v: q,
            q_v_dot: 0.0,
            theta: 0.0,
            omega: 0.0,
            s: self.s0,
            s_dot: 0.0,
            e_motor_j: 0.0,
            e_pump_j: 0.0,
            e_diss_j: 0.0,
            brake_s: 0.0,
        }
    }

    /// The static tension at the sheave with `length_m` of rope out, N: the load's weight (in
    /// water, with a `[water]`) and the rope's ([`subsea`] S2). `m g` for the paper's plant.
    pub fn static_tension_n(&self, length_m: f64) -> f64 {
        let p = &self.p;
        match self.subsea {
            None => p.m_eq_kg * p.g_m_s2,
            Some(sub) => {
                let a = self.at_length(&sub, length_m);
                a.load_weight_n + a.rope_weight_n
            }
        }
    }

    /// Where the load hangs at rest with `payout_m` more rope out than at the start, m below its
    /// start: the payout and, with a `[rope]`, the rope's longer static stretch (W/k grows with
    /// the length: 77 mm more at 100 m than at 10 m for the shipped rope and load). The load's
    /// place on the operator's trajectory, which a run is scored against.
    pub fn load_at_rest_below_m(&self, payout_m: f64) -> f64 {
        let Some(sub @ Subsea { rope: Some(_), .. }) = self.subsea else {
            return payout_m;
        };
        let stretch = |l: f64| {
            let a = self.at_length(&sub, l);
            a.load_weight_n / a.k
        };
        payout_m + stretch(self.l0 + payout_m) - stretch(self.l0)
    }

    /// The seabed's push on the load in state `x`, N, up (0 off the bottom or without a
    /// `[seabed]`, [`subsea`] S4), the sheave at `heave_m` m moving at `heave_vel_m_s` m/s: the
    /// truth of a landing, not a sensor (the winch knows it from its tension).
    pub fn seabed_n(&self, x: &PlantState, heave_m: f64, heave_vel_m_s: f64) -> f64 {
        self.subsea
            .map_or(0.0, |s| s.contact_n(x.s, x.s_dot, heave_m, heave_vel_m_s))
    }

    /// The rope and the water, if the plant models them ([`subsea`]).
    pub fn subsea(&self) -> Option<&Subsea> {
        self.subsea.as_ref()
    }

    /// The rope at depth, if the plant has one (`[rope]`: the payout is then the drum's).
    pub fn rope(&self) -> Option<&Rope> {
        self.subsea.as_ref().and_then(|s| s.rope.as_ref())
    }

    /// The unstretched rope between the sheave and the load in state `x`, m: `L0 − (R/i) θ`.
    #[inline]
    pub fn rope_length_m(&self, x: &PlantState) -> f64 {
        self.l0 - self.rope_ratio * x.theta
    }

    /// The rope paid out at the start, m (`rope_length` of `plant.toml`).
    pub fn start_length_m(&self) -> f64 {
        self.l0
    }

    #[inline]
    fn at_length(&self, sub: &Subsea, length_m: f64) -> subsea::AtLength {
        let p = &self.p;
        sub.at(
            length_m,
            p.m_eq_kg,
            p.g_m_s2,
            p.k_l_n_per_m,
            p.c_l_n_s_per_m,
        )
    }

    /// The cylinder pressure that holds the piston at `x_g` against its spring at rest (eq. 5
    /// with the piston still), Pa.
    pub fn spring_pressure_pa(&self, x_g: f64) -> f64 {
        self.p.k_g_n_per_m * x_g / self.p.a_g_m2
    }

    /// A state that reads `y` (the inverse of [`Plant::outputs`] for what the sensors give): the
    /// piston, the pressure and the drum speed as read; the load where the payout puts it, moving
    /// with the drum (`s' = −(R/i) ω`, so the rope's stretch is steady); the stretch that gives
    /// the tension read, `dl = T / k_l`; the piston at rest and the valve's flow balancing the
    /// leakage (eq. 3). What the sensors do not see (the rope's and the piston's velocities
    /// against their steady values) is taken at rest. Energies 0, brake released.
    pub fn state_from_outputs(&self, y: &PlantOutputs) -> PlantState {
        let p = &self.p;
        let (s, dl) = match self.subsea {
            None => (self.s0 + y.payout_m, y.tension_n.max(0.0) / p.k_l_n_per_m),
            // The drum's payout is read; the stretch from the tension less the rope's weight.
            Some(sub) => {
                let a = self.at_length(&sub, self.l0 + y.payout_m);
                let dl = (y.tension_n - a.rope_weight_n).max(0.0) / a.k;
                (self.l0 + y.payout_m + dl, dl)
            }
        };
        PlantState {
            x_g: y.piston_m,
            v_g: 0.0,
            p: y.pressure_pa,
            q_v: p.c_t * y.pressure_pa,
            q_v_dot: 0.0,
            // dl = s − L0 + (R/i) θ (module docs).
            theta: (dl - s + self.l0) / self.rope_ratio,
            omega: y.winch_speed_rad_s,
            s,
            s_dot: -self.rope_ratio * y.winch_speed_rad_s,
            e_motor_j: 0.0,
            e_pump_j: 0.0,
            e_diss_j: 0.0,
            brake_s: 0.0,
        }
    }

    /// Rope stretch, m, and its rate, m/s (eqs. 9-10 in the frame of the module docs).
    #[inline]
    fn stretch(&self, x: &PlantState) -> (f64, f64) {
        let dl = x.s - self.l0 + self.rope_ratio * x.theta;
        let dl_dot = x.s_dot + self.rope_ratio * x.omega;
        (dl, dl_dot)
    }

    /// Rope tension at the sheave, N: `max(0, k_l dl + C_l dl')`; with a `[rope]` its
    /// stiffness and damping at the length out, and its weight added ([`subsea`] S1-S2).
    #[inline]
    pub fn tension(&self, x: &PlantState) -> f64 {
        let (dl, dl_dot) = self.stretch(x);
        match self.subsea {
            None => (self.p.k_l_n_per_m * dl + self.p.c_l_n_s_per_m * dl_dot).max(0.0),
            Some(sub) => {
                let a = self.at_length(&sub, self.rope_length_m(x));
                (a.k * dl + a.c * dl_dot).max(0.0) + a.rope_weight_n
            }
        }
    }

    /// The rope and the load's equations (eqs. 9-11 in the two-mass form; [`subsea`] S1-S3 at
    /// depth): the tension at the sheave, N, the load's `s''`, m/s², and the power the water's
    /// drag takes from the load, W.
    #[inline]
    fn rope_and_load(&self, x: &PlantState, u: &PlantInput) -> (f64, f64, f64) {
        let p = &self.p;
        let (dl, dl_dot) = self.stretch(x);
        let Some(sub) = self.subsea else {
            let tension = (p.k_l_n_per_m * dl + p.c_l_n_s_per_m * dl_dot).max(0.0);
            return (
                tension,
                p.g_m_s2 - tension * self.inv_m_eq + u.heave_acc_m_s2,
                0.0,
            );
        };
        let a = self.at_length(&sub, self.rope_length_m(x));
        let tension = (a.k * dl + a.c * dl_dot).max(0.0);
        let z_dot = u.heave_vel_m_s - x.s_dot;
        let drag = sub.drag_n(z_dot);
        let contact = sub.contact_n(x.s, x.s_dot, u.heave_m, u.heave_vel_m_s);
        let s_ddot = u.heave_acc_m_s2 - (tension - a.load_weight_n + drag + contact) * a.inv_mass;
        (tension + a.rope_weight_n, s_ddot, -drag * z_dot)
    }

    /// Sensor view of a state.
    pub fn outputs(&self, x: &PlantState) -> PlantOutputs {
        PlantOutputs {
            piston_m: x.x_g,
            winch_speed_rad_s: x.omega,
            payout_m: match self.rope() {
                Some(_) => self.rope_length_m(x) - self.l0,
                None => x.s - self.s0,
            },
            load_below_m: x.s - self.s0,
            pressure_pa: x.p,
            tension_n: self.tension(x),
            hydraulic_power_w: self.p.p_s_pa * self.displacement(x.x_g) * x.omega,
        }
    }

    /// Time derivative of the state (eqs. 1-11) under a held input.
    #[inline]
    pub fn derivative(&self, x: &PlantState, u: &PlantInput) -> PlantState {
        let p = &self.p;
        let i = u.valve_a.clamp(-p.i_max_a, p.i_max_a);
        // Servo valve: eq. 2 (proportional) or eq. 1 (second order).
        let (q, q_v_dot, q_v_ddot) = match p.valve {
            ValveModel::Proportional => (p.k_v * i, 0.0, 0.0),
            ValveModel::SecondOrder { omega_n, zeta } => (
                x.q_v,
                x.q_v_dot,
                omega_n * omega_n * (p.k_v * i - x.q_v) - 2.0 * zeta * omega_n * x.q_v_dot,
            ),
        };
        // Control cylinder: continuity eq. 3 (C_t of eq. 4 given as one coefficient) and forces eq. 5.
        let p_dot = self.hyd_cap * (q - p.a_g_m2 * x.v_g - p.c_t * x.p);
        let friction = p.f_fg_n * sign(x.v_g);
        let a_g = (p.a_g_m2 * x.p - p.b_g_n_s_per_m * x.v_g - p.k_g_n_per_m * x.x_g - friction)
            * self.inv_m_g;
        // Rope and load: eqs. 9-11, two-mass form (with the rope and water of `subsea`).
        let (tension, s_ddot, drag_loss) = self.rope_and_load(x, u);
        // Secondary unit, eqs. 7-8 (signed), eq. 6 for the displacement.
        let d = self.displacement(x.x_g);
        // The unit's torque on the shaft less the rope's (eqs. 7-8), N·m, and the brake's.
        let drive = p.p_s_pa * d - p.b_er * x.omega - self.rope_ratio * tension;
        let (theta_dot, omega_dot, brake_loss) = match self.brake_mode(x, u, drive) {
            Brake::Held => (0.0, 0.0, 0.0),
            Brake::Off => (x.omega, drive * self.inv_j, 0.0),
            Brake::Slipping(dir) => {
                let t_b = p.brake_torque_nm;
                (
                    x.omega,
                    (drive - dir * t_b) * self.inv_j,
                    t_b * x.omega.abs(),
                )
            }
        };
        let [e_motor, e_pump, e_diss] = self.energy_rates(x, theta_dot);
        PlantState {
            x_g: x.v_g,
            v_g: a_g,
            p: p_dot,
            q_v: q_v_dot,
            q_v_dot: q_v_ddot,
            theta: theta_dot,
            omega: omega_dot,
            s: x.s_dot,
            s_dot: s_ddot,
            e_motor_j: e_motor,
            e_pump_j: e_pump,
            e_diss_j: e_diss + brake_loss + drag_loss,
            brake_s: if u.brake { 1.0 } else { 0.0 },
        }
    }

    /// The energy integrals' rates, W: drawn in motor mode, returned in pump mode (the sign of
    /// the power p_s D ω), dissipated in the unit's viscous loss and the rope's damper, with the
    /// drum turning at `w` rad/s (0 while the brake holds it). The brake's own loss is the
    /// caller's.
    #[inline]
    pub(crate) fn energy_rates(&self, x: &PlantState, w: f64) -> [f64; 3] {
        let p = &self.p;
        let power = p.p_s_pa * self.displacement(x.x_g) * w;
        let (dl, dl_dot) = self.stretch(x);
        let (k, c) = match self.subsea {
            None => (p.k_l_n_per_m, p.c_l_n_s_per_m),
            Some(sub) => {
                let a = self.at_length(&sub, self.rope_length_m(x));
                (a.k, a.c)
            }
        };
        let rope_loss = if k * dl + c * dl_dot > 0.0 {
            c * dl_dot * dl_dot
        } else {
            0.0
        };
        [
            power.max(0.0),
            (-power).max(0.0),
            p.b_er * w * w + rope_loss,
        ]
    }

    /// What the brake does in state `x` under `u`, with the shaft's other torques `drive`, N·m.
    /// Engaged (asked for at least `brake_delay_s`), it holds a drum at rest as long as the
    /// other torques are within its torque, else it slips against the motion (or, from rest,
    /// against the torque that moves it).
    #[inline]
    fn brake_mode(&self, x: &PlantState, u: &PlantInput, drive: f64) -> Brake {
        let t_b = self.p.brake_torque_nm;
        if !(u.brake && x.brake_s >= self.p.brake_delay_s) {
            Brake::Off
        } else if x.omega != 0.0 {
            Brake::Slipping(sign(x.omega))
        } else if drive.abs() <= t_b {
            Brake::Held
        } else {
            Brake::Slipping(sign(drive))
        }
    }

    /// Advances `x` by `dt` seconds in `substeps` classical RK4 steps with `u` held.
    ///
    /// The project's reference integrator: 10 substeps of 0.1 ms per 1 ms tick (the piston's
    /// hydraulic mode is ≈ 1480 rad/s). Allocation-free; cost is 4 `derivative` calls per substep.
    pub fn step(&self, x: &mut PlantState, u: &PlantInput, dt: f64, substeps: u32) {
        let h = dt / f64::from(substeps.max(1));
        if !u.brake {
            x.brake_s = 0.0;
        }
        for _ in 0..substeps.max(1) {
            self.stop_if_braked(x, u, h);
            let k1 = self.derivative(x, u);
            let k2 = self.derivative(&x.add_scaled(&k1, 0.5 * h), u);
            let k3 = self.derivative(&x.add_scaled(&k2, 0.5 * h), u);
            let k4 = self.derivative(&x.add_scaled(&k3, h), u);
            *x = x.rk4_combine(&k1, &k2, &k3, &k4, h);
        }
    }

    /// An engaged brake that would stop the drum within this substep (its torque takes out the
    /// shaft's momentum in less than `h`) and can hold it there (the rope and the unit pull less
    /// than its torque) stops it, so that a drum at rest is held instead of chattering about zero
    /// speed (the friction torque is discontinuous there).
    #[inline]
    fn stop_if_braked(&self, x: &mut PlantState, u: &PlantInput, h: f64) {
        let p = &self.p;
        if u.brake
            && x.brake_s >= p.brake_delay_s
            && x.omega != 0.0
            && x.omega.abs() * p.j_er_kg_m2 <= p.brake_torque_nm * h
        {
            let at_rest = p.p_s_pa * self.displacement(x.x_g) - self.rope_ratio * self.tension(x);
            if at_rest.abs() <= p.brake_torque_nm {
                x.omega = 0.0;
            }
        }
    }

    /// Mechanical energy of the winch and load relative to the equilibrium, J: kinetic energy of
    /// shaft and load, rope strain energy, and gravity (ship frame, no heave acceleration).
    /// With the energy integrals of the state, `e_motor - e_pump = ΔE_mech + e_diss` holds for
    /// the paper's plant; not with a `[rope]` (its stiffness changes with the length out, and
    /// its weight moves with it) or a `[water]` (buoyancy), which this sum leaves out.
    pub fn mechanical_energy_j(&self, x: &PlantState) -> f64 {
        let p = &self.p;
        let (dl, _) = self.stretch(x);
        let strain = if dl > 0.0 {
            0.5 * p.k_l_n_per_m * dl * dl
        } else {
            0.0
        };
        0.5 * p.j_er_kg_m2 * x.omega * x.omega + 0.5 * p.m_eq_kg * x.s_dot * x.s_dot + strain
            - p.m_eq_kg * p.g_m_s2 * (x.s - self.s0)
    }
}

/// The brake's effect on the drum over a derivative evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Brake {
    /// Released, or asked for but not yet gripping.
    Off,
    /// Gripping a drum at rest with the torque to hold it.
    Held,
    /// Gripping and slipping: friction against the direction (±1).
    Slipping(f64),
}

/// Sign with `sign(0) = 0` (Rust's `f64::signum(0.0)` is 1.0).
#[inline]
pub(crate) fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests;
