/// The plant's continuous state. SI units; signs as in the crate docs.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlantState {
    /// Control-cylinder piston position, m.
    pub x_g: f64,
    /// Piston velocity, m/s.
    pub v_g: f64,
    /// Cylinder pressure difference, Pa.
    pub p: f64,
    /// Valve flow, m³/s (a state only for the second-order valve of eq. 1).
    pub q_v: f64,
    /// Valve flow rate, m³/s².
    pub q_v_dot: f64,
    /// Motor shaft angle, rad, positive hauling in.
    pub theta: f64,
    /// Motor shaft speed, rad/s, positive hauling in.
    pub omega: f64,
    /// Load distance below the sheave, m, positive down (ship frame).
    pub s: f64,
    /// Its rate, m/s.
    pub s_dot: f64,
    /// Energy drawn from the network in motor mode since the start, J (integral of max(P, 0)).
    pub e_motor_j: f64,
    /// Energy returned to the network in pump mode, J (integral of max(-P, 0)).
    pub e_pump_j: f64,
    /// Energy dissipated in the unit's viscous loss, the rope damper and the brake, J.
    pub e_diss_j: f64,
    /// How long the brake has been asked for, s (0 while released): it engages once this reaches
    /// the brake's delay. (Integrated with the rest; its rate is 1 while the brake is asked for.)
    pub brake_s: f64,
}

const N: usize = 13;

impl PlantState {
    #[inline]
    fn to_array(self) -> [f64; N] {
        [
            self.x_g,
            self.v_g,
            self.p,
            self.q_v,
            self.q_v_dot,
            self.theta,
            self.omega,
            self.s,
            self.s_dot,
            self.e_motor_j,
            self.e_pump_j,
            self.e_diss_j,
            self.brake_s,
        ]
    }

    /// `self + h * k`.
    #[inline]
    pub(crate) fn add_scaled(&self, k: &Self, h: f64) -> Self {
        Self {
            x_g: self.x_g + h * k.x_g,
            v_g: self.v_g + h * k.v_g,
            p: self.p + h * k.p,
            q_v: self.q_v + h * k.q_v,
            q_v_dot: self.q_v_dot + h * k.q_v_dot,
            theta: self.theta + h * k.theta,
            omega: self.omega + h * k.omega,
            s: self.s + h * k.s,
            s_dot: self.s_dot + h * k.s_dot,
            e_motor_j: self.e_motor_j + h * k.e_motor_j,
            e_pump_j: self.e_pump_j + h * k.e_pump_j,
            e_diss_j: self.e_diss_j + h * k.e_diss_j,
            brake_s: self.brake_s + h * k.brake_s,
        }
    }

    /// The RK4 update `self + h/6 (k1 + 2 k2 + 2 k3 + k4)`.
    #[inline]
    pub(crate) fn rk4_combine(&self, k1: &Self, k2: &Self, k3: &Self, k4: &Self, h: f64) -> Self {
        let h6 = h / 6.0;
        Self {
            x_g: self.x_g + h6 * (k1.x_g + 2.0 * (k2.x_g + k3.x_g) + k4.x_g),
            v_g: self.v_g + h6 * (k1.v_g + 2.0 * (k2.v_g + k3.v_g) + k4.v_g),
            p: self.p + h6 * (k1.p + 2.0 * (k2.p + k3.p) + k4.p),
            q_v: self.q_v + h6 * (k1.q_v + 2.0 * (k2.q_v + k3.q_v) + k4.q_v),
            q_v_dot: self.q_v_dot
                + h6 * (k1.q_v_dot + 2.0 * (k2.q_v_dot + k3.q_v_dot) + k4.q_v_dot),
            theta: self.theta + h6 * (k1.theta + 2.0 * (k2.theta + k3.theta) + k4.theta),
            omega: self.omega + h6 * (k1.omega + 2.0 * (k2.omega + k3.omega) + k4.omega),
            s: self.s + h6 * (k1.s + 2.0 * (k2.s + k3.s) + k4.s),
            s_dot: self.s_dot + h6 * (k1.s_dot + 2.0 * (k2.s_dot + k3.s_dot) + k4.s_dot),
            e_motor_j: self.e_motor_j
                + h6 * (k1.e_motor_j + 2.0 * (k2.e_motor_j + k3.e_motor_j) + k4.e_motor_j),
            e_pump_j: self.e_pump_j
                + h6 * (k1.e_pump_j + 2.0 * (k2.e_pump_j + k3.e_pump_j) + k4.e_pump_j),
            e_diss_j: self.e_diss_j
                + h6 * (k1.e_diss_j + 2.0 * (k2.e_diss_j + k3.e_diss_j) + k4.e_diss_j),
            brake_s: self.brake_s
                + h6 * (k1.brake_s + 2.0 * (k2.brake_s + k3.brake_s) + k4.brake_s),
        }
    }

    /// True if every component is finite.
    pub fn is_finite(&self) -> bool {
        self.to_array().iter().all(|v| v.is_finite())
    }
}
