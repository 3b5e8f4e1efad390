//! Irregular sea from a JONSWAP spectrum as a sum of random-phase harmonics.

use crate::{HeaveError, HeaveSample};
use rand::{Rng, SeedableRng};

/// JONSWAP heave spectrum `S(ω) = α g² ω⁻⁵ exp(-5/4 (ω_p/ω)⁴) γ^exp(-(ω-ω_p)²/(2σ²ω_p²))`,
/// with α chosen so that `4 sqrt(m0) = Hs`. Used as the ship's heave spectrum (heave RAO of 1, a fair
/// approximation for waves long against the hull).
#[derive(Debug, Clone, PartialEq)]
pub struct JonswapSpec {
    /// Significant height Hs, m.
    pub hs_m: f64,
    /// Peak period Tp, s.
    pub tp_s: f64,
    /// Peak enhancement γ (3.3 for the mean JONSWAP sea).
    pub gamma: f64,
    /// Spectral width below the peak σ_a (0.07) and above it σ_b (0.09).
    pub sigma_a: f64,
    pub sigma_b: f64,
    /// Seed of the random phases and frequencies (ChaCha8: the same seed gives the same sea on every
    /// machine and version of this crate).
    pub seed: u64,
    /// Number of harmonics.
    pub components: usize,
    /// Band covered, as multiples of ω_p.
    pub band: (f64, f64),
}

impl JonswapSpec {
    pub fn new(hs_m: f64, tp_s: f64, seed: u64) -> Self {
        Self {
            hs_m,
            tp_s,
            gamma: 3.3,
            sigma_a: 0.07,
            sigma_b: 0.09,
            seed,
            components: 64,
            band: (0.5, 3.5),
        }
    }

    /// Unnormalised spectral shape at ω (α = 1, g = 1).
    fn shape(&self, omega: f64) -> f64 {
        let wp = 2.0 * std::f64::consts::PI / self.tp_s;
        let sigma = if omega <= wp {
            self.sigma_a
        } else {
            self.sigma_b
        };
        let r = (-(omega - wp).powi(2) / (2.0 * sigma * sigma * wp * wp)).exp();
        omega.powi(-5) * (-1.25 * (wp / omega).powi(4)).exp() * self.gamma.powf(r)
    }
}

#[derive(Debug, Clone, Copy)]
struct Harmonic {
    amp: f64,
    omega: f64,
    phase: f64,
    /// Current phasor (cos, sin) of `omega t + phase`.
    c: f64,
    s: f64,
    /// Rotation by half a tick.
    rc: f64,
    rs: f64,
}

/// The sea, advanced half a tick at a time by rotating each harmonic's phasor (no `sin` per tick);
/// re-synchronised to the exact phase every [`RESYNC_HALF_TICKS`] half ticks so that rounding cannot
/// drift.
#[derive(Debug, Clone)]
pub(crate) struct JonswapSea {
    harmonics: Vec<Harmonic>,
    half_tick_s: f64,
    n_half: u64,
}

const RESYNC_HALF_TICKS: u64 = 2000;

impl JonswapSea {
    pub(crate) fn new(spec: &JonswapSpec, tick_s: f64) -> Result<Self, HeaveError> {
        let checks = [
            ("hs_m", spec.hs_m),
            ("tp_s", spec.tp_s),
            ("gamma", spec.gamma),
            ("sigma_a", spec.sigma_a),
            ("sigma_b", spec.sigma_b),
            ("band", spec.band.0),
            ("band", spec.band.1),
        ];
        for (name, v) in checks {
            if !(v.is_finite() && v > 0.0) {
                return Err(HeaveError::Jonswap(match name {
                    "hs_m" => "hs_m: must be a finite number > 0",
                    "tp_s" => "tp_s: must be a finite number > 0",
                    "gamma" => "gamma: must be a finite number > 0",
                    "sigma_a" => "sigma_a: must be a finite number > 0",
                    "sigma_b" => "sigma_b: must be a finite number > 0",
                    _ => "band: both ends must be finite numbers > 0",
                }));
            }
        }
        if spec.band.0 >= spec.band.1 {
            return Err(HeaveError::Jonswap(
                "band: the lower end must be below the upper",
            ));
        }
        if spec.components == 0 {
            return Err(HeaveError::Jonswap("components: must be at least 1"));
        }
        let wp = 2.0 * std::f64::consts::PI / spec.tp_s;
        let (lo, hi) = (spec.band.0 * wp, spec.band.1 * wp);
        let dw = (hi - lo) / spec.components as f64;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(spec.seed);
        let mut harmonics: Vec<Harmonic> = (0..spec.components)
            .map(|i| {
                // One frequency drawn inside each bin: the sum does not repeat with period 2π/dw.
                let omega = lo + dw * (i as f64 + rng.random::<f64>());
                let phase = 2.0 * std::f64::consts::PI * rng.random::<f64>();
                let (rs, rc) = (omega * 0.5 * tick_s).sin_cos();
                Harmonic {
                    amp: (2.0 * spec.shape(omega) * dw).sqrt(),
                    omega,
                    phase,
                    c: phase.cos(),
                    s: phase.sin(),
                    rc,
                    rs,
                }
            })
            .collect();
        // Normalise to Hs = 4 sqrt(m0), m0 = Σ a²/2.
        let m0: f64 = harmonics.iter().map(|h| 0.5 * h.amp * h.amp).sum();
        let k = spec.hs_m / (4.0 * m0.sqrt());
        for h in &mut harmonics {
            h.amp *= k;
        }
        Ok(Self {
            harmonics,
            half_tick_s: 0.5 * tick_s,
            n_half: 0,
        })
    }

    fn sample(&self) -> HeaveSample {
        let mut out = HeaveSample::default();
        for h in &self.harmonics {
            out.pos_m += h.amp * h.c;
            out.vel_m_s -= h.amp * h.omega * h.s;
            out.acc_m_s2 -= h.amp * h.omega * h.omega * h.c;
        }
        out
    }

    fn advance_half(&mut self) {
        self.n_half += 1;
        if self.n_half.is_multiple_of(RESYNC_HALF_TICKS) {
            let t = self.n_half as f64 * self.half_tick_s;
            for h in &mut self.harmonics {
                let (s, c) = (h.omega * t + h.phase).sin_cos();
                (h.c, h.s) = (c, s);
            }
        } else {
            for h in &mut self.harmonics {
                (h.c, h.s) = (h.c * h.rc - h.s * h.rs, h.s * h.rc + h.c * h.rs);
            }
        }
    }

    /// The sea at this tick and at its middle; then advances to the next tick.
    pub(crate) fn next_pair(&mut self) -> (HeaveSample, HeaveSample) {
        let now = self.sample();
        self.advance_half();
        let mid = self.sample();
        self.advance_half();
        (now, mid)
    }
}
