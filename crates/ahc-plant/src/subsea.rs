//! The rope and the load at depth (issue 30): a rope whose stiffness is EA/L with the length
//! paid out, which weighs and has mass, and a load in water (buoyancy, added mass, quadratic
//! drag). Off (`PlantParams::subsea = None`) the plant is the paper's: a spring of fixed `k_l`
//! and a load in air, and every trace is as before, to the bit.
//!
//! Frame and signs as in the crate docs. `L` is the unstretched rope paid out, sheave to load:
//! `L = L0 − (R/i) θ` (θ positive hauling in). With the spring's tension `T` at the load and the
//! load's earth-frame height `z = x_h − s` (so `z' = v_h − s'`, `z'' = a_h − s''`):
//!
//! * (S1) `k(L) = EA / L`, `c(L) = 2 ζ_r √(k(L) M(L))`: the rope's damping is a fixed fraction
//!   of the critical damping of its mode. A wire rope's damping is mostly friction between its
//!   wires, a hysteresis whose loss per cycle is about a fixed fraction of the strain energy: a
//!   loss factor, not a viscosity, so the damping ratio holds as the mode's frequency falls.
//!   (At the paper's 10 m in air this gives 3.16e3 N·s/m against its `c_l` = 3.2e3.)
//! * (S2) `T = max(0, k dl + c dl')` at the load; at the sheave the rope's own submerged weight
//!   adds: `T_top = T + w L` (w the rope's weight in water, N/m). The drum pulls `T_top`, and a
//!   load cell at the sheave reads it.
//! * (S3) `M(L) z'' = T − W + D`, with `M = m + C_a ρ V + μ L / 3` (the load's mass, its added
//!   mass, and a third of the rope's mass: Rayleigh's lumping of a spring's own mass, good while
//!   the rope is lighter than the load), `W = (m − ρ V) g` its weight in water, and the drag
//!   `D = −½ ρ C_d A |z'| z'` against its motion through still water. Hence
//!   `s'' = a_h − (T − W + D) / M`; in air (ρ = 0) with a massless rope this is the two-mass
//!   form of eq. 11, `s'' = a_h + g − T/m`.
//!
//! * (S4) A seabed at depth `D` below the sheave's mean position (`[seabed]`, with a `[water]`):
//!   the load's penetration `δ = s − x_h − D` (its earth-frame depth past the seabed; `x_h` the
//!   heave at mid-tick, [`crate::PlantInput::heave_m`]) and its rate `δ' = s' − v_h` give the
//!   contact force `F_c = max(0, k_c δ + c_c δ')` for `δ > 0`, up on the load (a soil cannot
//!   pull): `M z'' = T − W + D + F_c`. A rigid footing on an elastic half-space (Lysmer's analog,
//!   as given by Gazetas, "Formulas and charts for impedances of surface and embedded
//!   foundations", J. Geotech. Eng. 117 (1991)): `k_c = 4 G r / (1 − ν)`,
//!   `c_c = 3.4 r² √(ρ_s G) / (1 − ν)` for a footing of equivalent radius `r`; the shipped
//!   values are justified where they are set. The load's added mass is kept on the seabed (it
//!   is not: a load at rest on the bottom has none), a small error at the contact's own mode.
//!
//! Not modelled: the splash zone (the load is in the water from the start), currents, the rope's
//! own drag and added mass, its static stretch under its own weight (w L² / 2EA: 0.4 m at 1 000 m
//! of the shipped steel rope, a constant offset), and the drum's layers (R is fixed).

/// The rope as a material (`[rope]` of `plant.toml`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rope {
    /// Axial stiffness EA, N.
    pub ea_n: f64,
    /// Damping ratio of the rope-load mode, ζ_r (S1).
    pub damping_ratio: f64,
    /// Mass per metre, kg/m (in air; the lumped third of it moves with the load, S3).
    pub mass_kg_per_m: f64,
    /// Weight per metre in water, N/m (S2): mass less buoyancy, times g.
    pub weight_n_per_m: f64,
    /// Rope on the drum, m: the payout can never exceed it.
    pub on_drum_m: f64,
}

/// The load in water (`[water]` of `plant.toml`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Water {
    /// Density of the water, kg/m³.
    pub rho_kg_m3: f64,
    /// The load's displaced volume, m³.
    pub volume_m3: f64,
    /// Added-mass coefficient C_a on the displaced volume.
    pub added_mass_coeff: f64,
    /// Drag coefficient C_d on the area below.
    pub drag_coeff: f64,
    /// The load's area normal to its vertical motion, m².
    pub area_m2: f64,
}

/// The seabed the load may land on (`[seabed]` of `plant.toml`, S4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Seabed {
    /// Its depth below the sheave's mean position, m: the load's distance below the sheave
    /// (`s`, the rope and its stretch) at which it touches with the ship at rest.
    pub depth_m: f64,
    /// Contact stiffness k_c, N/m, and damping c_c, N·s/m (S4).
    pub stiffness_n_per_m: f64,
    pub damping_n_s_per_m: f64,
}

/// The rope, the water and the seabed; the rope and the water may be given alone, a seabed
/// only with the water.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Subsea {
    /// `None`: the paper's spring `k_l`, `c_l`, massless.
    pub rope: Option<Rope>,
    /// `None`: the load in air.
    pub water: Option<Water>,
    /// `None`: nothing to land on.
    pub seabed: Option<Seabed>,
}

/// The shortest rope the stiffness is taken at, m: `EA / L` is not let grow without bound if a
/// run hauls the load up to the sheave.
pub const MIN_ROPE_M: f64 = 1.0;

/// What the rope and the load are at a rope length, derived once per derivative call.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct AtLength {
    /// k(L), N/m, and c(L), N·s/m (S1).
    pub k: f64,
    pub c: f64,
    /// The rope's weight in water between the sheave and the load, N (S2).
    pub rope_weight_n: f64,
    /// 1 / M(L), 1/kg (S3).
    pub inv_mass: f64,
    /// The load's weight in water W, N.
    pub load_weight_n: f64,
}

impl Subsea {
    /// The rope and the load with `length_m` of rope out, for a load of `m_kg` in gravity `g`.
    /// Without a `[rope]` the paper's `k_l`, `c_l` hold at every length.
    #[inline]
    pub(crate) fn at(&self, length_m: f64, m_kg: f64, g: f64, k_l: f64, c_l: f64) -> AtLength {
        let l = length_m.max(MIN_ROPE_M);
        let (added, displaced) = self.water.map_or((0.0, 0.0), |w| {
            (
                w.added_mass_coeff * w.rho_kg_m3 * w.volume_m3,
                w.rho_kg_m3 * w.volume_m3,
            )
        });
        let rope_mass = self.rope.map_or(0.0, |r| r.mass_kg_per_m * l / 3.0);
        let mass = m_kg + added + rope_mass;
        let (k, c, rope_weight_n) = match self.rope {
            Some(r) => {
                let k = r.ea_n / l;
                (
                    k,
                    2.0 * r.damping_ratio * (k * mass).sqrt(),
                    r.weight_n_per_m * l,
                )
            }
            None => (k_l, c_l, 0.0),
        };
        AtLength {
            k,
            c,
            rope_weight_n,
            inv_mass: 1.0 / mass,
            load_weight_n: (m_kg - displaced) * g,
        }
    }

    /// The seabed's push on the load, N, up (S4): the load at `s` m below the sheave moving
    /// down at `s_dot` m/s (ship frame), the sheave at `heave_m` m moving up at `heave_vel` m/s.
    #[inline]
    pub(crate) fn contact_n(&self, s: f64, s_dot: f64, heave_m: f64, heave_vel: f64) -> f64 {
        let Some(b) = self.seabed else {
            return 0.0;
        };
        let delta = s - heave_m - b.depth_m;
        if delta <= 0.0 {
            return 0.0;
        }
        (b.stiffness_n_per_m * delta + b.damping_n_s_per_m * (s_dot - heave_vel)).max(0.0)
    }

    /// The drag on the load moving at `z_dot` m/s (earth frame, up), N, up (S3).
    #[inline]
    pub(crate) fn drag_n(&self, z_dot: f64) -> f64 {
        self.water.map_or(0.0, |w| {
            -0.5 * w.rho_kg_m3 * w.drag_coeff * w.area_m2 * z_dot.abs() * z_dot
        })
    }
}
