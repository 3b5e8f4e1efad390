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
    /// Energy dissipated in the unit's viscous loss and the rope damper, J.
    pub e_diss_j: f64,
}

const N: usize = 12;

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
        ]
    }

    #[inline]
    fn from_array(a: [f64; N]) -> Self {
        Self {
            x_g: a[0],
            v_g: a[1],
            p: a[2],
            q_v: a[3],
            q_v_dot: a[4],
            theta: a[5],
            omega: a[6],
            s: a[7],
            s_dot: a[8],
            e_motor_j: a[9],
            e_pump_j: a[10],
            e_diss_j: a[11],
        }
    }

    /// `self + h * k`.
    #[inline]
    pub(crate) fn add_scaled(&self, k: &Self, h: f64) -> Self {
        let (mut a, b) = (self.to_array(), k.to_array());
        for (x, d) in a.iter_mut().zip(b) {
            *x += h * d;
        }
        Self::from_array(a)
    }

    /// The RK4 update `self + h/6 (k1 + 2 k2 + 2 k3 + k4)`.
    #[inline]
    pub(crate) fn rk4_combine(&self, k1: &Self, k2: &Self, k3: &Self, k4: &Self, h: f64) -> Self {
        let (mut a, k1, k2, k3, k4) = (
            self.to_array(),
            k1.to_array(),
            k2.to_array(),
            k3.to_array(),
            k4.to_array(),
        );
        for i in 0..N {
            a[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        Self::from_array(a)
    }

    /// True if every component is finite.
    pub fn is_finite(&self) -> bool {
        self.to_array().iter().all(|v| v.is_finite())
    }
}
