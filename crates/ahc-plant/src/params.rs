use std::f64::consts::PI;

/// Servo-valve model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ValveModel {
    /// Eq. 2: Q = K_v I (the valve is much faster than the loop). The default.
    Proportional,
    /// Eq. 1: Q/I = K_v / (s²/ω_n² + 2ξ s/ω_n + 1).
    SecondOrder {
        /// Natural frequency ω_n, rad/s.
        omega_n: f64,
        /// Damping ratio ξ_n.
        zeta: f64,
    },
}

/// Plant parameters in SI units. Table 2 of the paper plus the values it does not give; see
/// `config/plant.toml` for the justification of each.
#[derive(Debug, Clone, PartialEq)]
pub struct PlantParams {
    /// Maximum displacement of the secondary unit D_max, m³/rev (Table 2: 40 mL/r).
    pub d_max_m3_per_rev: f64,
    /// Maximum motor speed n_max, rev/min (Table 2: 664); the speed set-point limit.
    pub n_max_rpm: f64,
    /// Gearbox reduction ratio i_jt (Table 2: 26.4).
    pub gear_ratio: f64,
    /// Drum radius R, m (Table 2: 0.19).
    pub drum_radius_m: f64,
    /// Constant network pressure p_s, Pa (Table 2: 18 MPa).
    pub p_s_pa: f64,
    /// Inertia reflected to the motor shaft J_er, kg·m².
    pub j_er_kg_m2: f64,
    /// Viscous damping at the motor shaft B_er, N·m·s/rad.
    pub b_er: f64,
    /// Control piston area A_g, m².
    pub a_g_m2: f64,
    /// Piston stroke at full displacement x_gmax, m (eq. 6).
    pub x_gmax_m: f64,
    /// Moving mass of piston and swash plate m_g, kg.
    pub m_g_kg: f64,
    /// Piston viscous damping B_g, N·s/m.
    pub b_g_n_s_per_m: f64,
    /// Centring spring k_g, N/m.
    pub k_g_n_per_m: f64,
    /// Coulomb resistance on the piston F_fg, N (acts against the piston velocity).
    pub f_fg_n: f64,
    /// Total chamber and line volume V_t, m³.
    pub v_t_m3: f64,
    /// Effective bulk modulus β_e, Pa.
    pub beta_e_pa: f64,
    /// Total leakage coefficient C_t (eq. 4), m³/(s·Pa).
    pub c_t: f64,
    /// Valve flow gain K_v, m³/(s·A).
    pub k_v: f64,
    /// Rated servo-valve current I_max, A.
    pub i_max_a: f64,
    /// Servo-valve dynamics.
    pub valve: ValveModel,
    /// Equivalent mass of load and rope m_eq, kg.
    pub m_eq_kg: f64,
    /// Rope stiffness k_l, N/m.
    pub k_l_n_per_m: f64,
    /// Rope damping C_l, N·s/m.
    pub c_l_n_s_per_m: f64,
    /// Unstretched rope length paid out at the start, m (sets only the geometry, not k_l).
    pub rope_length_m: f64,
    /// Gravity g, m/s².
    pub g_m_s2: f64,
    /// Winch brake: time from the request to the pads gripping, s (a spring-applied brake's
    /// solenoid releasing and the springs closing: 0.1-0.3 s).
    pub brake_delay_s: f64,
    /// Braking torque at the motor shaft once engaged, N·m (a finite friction torque: the drum
    /// decelerates, and slips while the rope pulls harder than this holds).
    pub brake_torque_nm: f64,
    /// The winch envelope's tension band, N: below `tension_min_n` the rope counts as slack,
    /// above `tension_max_n` as overloaded (each trips the safe state; `ahc_task::winch`).
    pub tension_min_n: f64,
    pub tension_max_n: f64,
    /// The compensation window, m: the payout the AHC may use either side of the operator's
    /// set-point (the load's rest position here). Past it the task holds the reference at the
    /// window's edge and raises an alarm, never follows (`ahc_task`).
    pub window_m: f64,
    /// The rope and the load at depth (`[rope]`, `[water]`; none for the paper's plant).
    pub subsea: crate::Subsea,
}

/// A plant parameter that is out of its domain, named by its field ([`PlantError::field`]: the
/// key of `plant.toml`, kept as data so that a loader can report it without parsing text).
#[derive(Debug, Clone, PartialEq)]
pub enum PlantError {
    NonFinite(&'static str),
    NotPositive(&'static str, f64),
    Negative(&'static str, f64),
    /// The static load is more than the winch can hold (`m_eq`), N.
    LoadTooHeavy {
        needed_n: f64,
        max_n: f64,
    },
    /// The static tension m g is not inside the tension band (`t_min` < m g < `t_max`), N.
    TensionBand {
        min_n: f64,
        static_n: f64,
        max_n: f64,
    },
    /// More rope paid out at the start than the drum holds, m.
    RopeOnDrum {
        on_drum_m: f64,
        out_m: f64,
    },
    /// A seabed without water to lie under, or not below the rope paid out at the start, m.
    Seabed {
        depth_m: f64,
        out_m: f64,
        in_water: bool,
    },
}

impl PlantError {
    /// The parameter refused.
    pub fn field(&self) -> &'static str {
        match self {
            PlantError::NonFinite(f)
            | PlantError::NotPositive(f, _)
            | PlantError::Negative(f, _) => f,
            PlantError::LoadTooHeavy { .. } => "m_eq",
            PlantError::TensionBand { .. } => "t_min",
            PlantError::RopeOnDrum { .. } => "rope.on_drum",
            PlantError::Seabed { .. } => "seabed.depth",
        }
    }

    /// Why, without the field's name.
    pub fn reason(&self) -> String {
        match self {
            PlantError::NonFinite(_) => "must be a finite number".into(),
            PlantError::NotPositive(_, v) => format!("must be > 0 (got {v})"),
            PlantError::Negative(_, v) => format!("must be >= 0 (got {v})"),
            PlantError::LoadTooHeavy { needed_n, max_n } => format!(
                "the static load needs {needed_n:.0} N but the winch pulls at most {max_n:.0} N at full displacement"
            ),
            PlantError::RopeOnDrum { on_drum_m, out_m } => format!(
                "the drum holds {on_drum_m} m of rope, less than the {out_m} m paid out at the start (rope_length)"
            ),
            PlantError::Seabed {
                in_water: false, ..
            } => "a seabed needs a [water] for the load to be lowered through".into(),
            PlantError::Seabed { depth_m, out_m, .. } => format!(
                "the seabed at {depth_m} m must lie below the {out_m} m of rope out at the start (rope_length)"
            ),
            PlantError::TensionBand {
                min_n,
                static_n,
                max_n,
            } => format!(
                "the tension band [t_min, t_max] = [{min_n:.0}, {max_n:.0}] N must contain the static tension {static_n:.0} N (m g, in water with the rope's weight)"
            ),
        }
    }
}

impl std::fmt::Display for PlantError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.field(), self.reason())
    }
}

impl std::error::Error for PlantError {}

impl PlantParams {
    /// Table 2 of the paper with the project's values for what it leaves out (as `config/plant.toml`).
    pub fn table2() -> Self {
        Self {
            d_max_m3_per_rev: 40e-6,
            n_max_rpm: 664.0,
            gear_ratio: 26.4,
            drum_radius_m: 0.19,
            p_s_pa: 18e6,
            j_er_kg_m2: 0.012,
            b_er: 0.03,
            a_g_m2: 5e-4,
            x_gmax_m: 0.010,
            m_g_kg: 4.0,
            b_g_n_s_per_m: 1500.0,
            k_g_n_per_m: 2e4,
            f_fg_n: 0.0,
            v_t_m3: 8e-5,
            beta_e_pa: 7e8,
            c_t: 2e-13,
            k_v: 0.01,
            i_max_a: 0.010,
            valve: ValveModel::Proportional,
            m_eq_kg: 1000.0,
            k_l_n_per_m: 1e6,
            c_l_n_s_per_m: 3.2e3,
            rope_length_m: 10.0,
            g_m_s2: 9.81,
            brake_delay_s: 0.15,
            brake_torque_nm: 150.0,
            tension_min_n: 981.0,
            tension_max_n: 30e3,
            window_m: 4.0,
            subsea: crate::Subsea::default(),
        }
    }

    /// D_max in m³/rad.
    pub fn d_max_m3_per_rad(&self) -> f64 {
        self.d_max_m3_per_rev / (2.0 * PI)
    }

    /// n_max in rad/s (69.534 rad/s for Table 2).
    pub fn omega_max_rad_s(&self) -> f64 {
        self.n_max_rpm * 2.0 * PI / 60.0
    }

    /// Checks every field's domain, naming the first offending one.
    pub fn validate(&self) -> Result<(), PlantError> {
        let positive: [(&'static str, f64); 21] = [
            ("d_max", self.d_max_m3_per_rev),
            ("n_max", self.n_max_rpm),
            ("i_jt", self.gear_ratio),
            ("r", self.drum_radius_m),
            ("p_s", self.p_s_pa),
            ("j_er", self.j_er_kg_m2),
            ("a_g", self.a_g_m2),
            ("x_gmax", self.x_gmax_m),
            ("m_g", self.m_g_kg),
            ("v_t", self.v_t_m3),
            ("beta_e", self.beta_e_pa),
            ("k_v", self.k_v),
            ("i_max", self.i_max_a),
            ("m_eq", self.m_eq_kg),
            ("k_l", self.k_l_n_per_m),
            ("rope_length", self.rope_length_m),
            ("g", self.g_m_s2),
            ("k_g", self.k_g_n_per_m),
            ("b_g", self.b_g_n_s_per_m),
            ("t_max", self.tension_max_n),
            ("window", self.window_m),
        ];
        let non_negative: [(&'static str, f64); 7] = [
            ("b_er", self.b_er),
            ("f_fg", self.f_fg_n),
            ("c_t", self.c_t),
            ("c_l", self.c_l_n_s_per_m),
            ("brake_delay", self.brake_delay_s),
            ("brake_torque", self.brake_torque_nm),
            ("t_min", self.tension_min_n),
        ];
        for (name, v) in positive.iter().chain(non_negative.iter()) {
            if !v.is_finite() {
                return Err(PlantError::NonFinite(name));
            }
        }
        for (name, v) in positive {
            if v <= 0.0 {
                return Err(PlantError::NotPositive(name, v));
            }
        }
        for (name, v) in non_negative {
            if v < 0.0 {
                return Err(PlantError::Negative(name, v));
            }
        }
        if let ValveModel::SecondOrder { omega_n, zeta } = self.valve {
            for (name, v) in [("valve.omega_n", omega_n), ("valve.zeta", zeta)] {
                if !v.is_finite() {
                    return Err(PlantError::NonFinite(name));
                }
                if v <= 0.0 {
                    return Err(PlantError::NotPositive(name, v));
                }
            }
        }
        self.validate_subsea()?;
        let needed_n = self.static_tension_n();
        if !(self.tension_min_n < needed_n && needed_n < self.tension_max_n) {
            return Err(PlantError::TensionBand {
                min_n: self.tension_min_n,
                static_n: needed_n,
                max_n: self.tension_max_n,
            });
        }
        let max_n = self.p_s_pa * self.d_max_m3_per_rad() * self.gear_ratio / self.drum_radius_m;
        if needed_n >= max_n {
            return Err(PlantError::LoadTooHeavy { needed_n, max_n });
        }
        Ok(())
    }

    /// The static tension at the sheave at the start (`rope_length` out), N: `m g`, or with
    /// `[water]` and `[rope]` the load's weight in water and the rope's (`subsea` S2).
    pub fn static_tension_n(&self) -> f64 {
        let displaced = self.subsea.water.map_or(0.0, |w| w.rho_kg_m3 * w.volume_m3);
        let rope = self
            .subsea
            .rope
            .map_or(0.0, |r| r.weight_n_per_m * self.rope_length_m);
        (self.m_eq_kg - displaced) * self.g_m_s2 + rope
    }

    fn validate_subsea(&self) -> Result<(), PlantError> {
        let mut fields: Vec<(&'static str, f64, bool)> = Vec::new();
        if let Some(r) = self.subsea.rope {
            fields.extend([
                ("rope.ea", r.ea_n, true),
                ("rope.damping_ratio", r.damping_ratio, false),
                ("rope.mass_per_m", r.mass_kg_per_m, false),
                ("rope.on_drum", r.on_drum_m, true),
            ]);
            if !r.weight_n_per_m.is_finite() {
                return Err(PlantError::NonFinite("rope.weight_per_m"));
            }
            if r.on_drum_m <= self.rope_length_m {
                return Err(PlantError::RopeOnDrum {
                    on_drum_m: r.on_drum_m,
                    out_m: self.rope_length_m,
                });
            }
        }
        if let Some(w) = self.subsea.water {
            fields.extend([
                ("water.rho", w.rho_kg_m3, true),
                ("water.volume", w.volume_m3, false),
                ("water.added_mass", w.added_mass_coeff, false),
                ("water.drag", w.drag_coeff, false),
                ("water.area", w.area_m2, false),
            ]);
        }
        if let Some(b) = self.subsea.seabed {
            fields.extend([
                ("seabed.depth", b.depth_m, true),
                ("seabed.stiffness", b.stiffness_n_per_m, true),
                ("seabed.damping", b.damping_n_s_per_m, false),
            ]);
            if self.subsea.water.is_none() || b.depth_m <= self.rope_length_m {
                return Err(PlantError::Seabed {
                    depth_m: b.depth_m,
                    out_m: self.rope_length_m,
                    in_water: self.subsea.water.is_some(),
                });
            }
        }
        for (name, v, strictly) in fields {
            if !v.is_finite() {
                return Err(PlantError::NonFinite(name));
            }
            if strictly && v <= 0.0 {
                return Err(PlantError::NotPositive(name, v));
            }
            if v < 0.0 {
                return Err(PlantError::Negative(name, v));
            }
        }
        Ok(())
    }
}
