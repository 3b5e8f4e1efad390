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

/// The sea, advanced half a tick at a time by rotating each harmonic's phasor (no `sin` per tick);
/// re-synchronised to the exact phase every [`RESYNC_HALF_TICKS`] half ticks so that rounding cannot
/// drift. Stored as one array per quantity so the sums vectorise.
#[derive(Debug, Clone)]
pub(crate) struct JonswapSea {
    /// Amplitude a, a ω and a ω² per harmonic.
    amp: Vec<f64>,
    amp_w: Vec<f64>,
    amp_w2: Vec<f64>,
    omega: Vec<f64>,
    phase: Vec<f64>,
    /// Current phasor (cos, sin) of `omega t + phase`.
    c: Vec<f64>,
    s: Vec<f64>,
    /// Rotation by half a tick.
    rc: Vec<f64>,
    rs: Vec<f64>,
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
        let refuse = |field, reason| Err(HeaveError::Jonswap { field, reason });
        for (field, v) in checks {
            if !(v.is_finite() && v > 0.0) {
                return refuse(
                    field,
                    if field == "band" {
                        "both ends must be finite numbers > 0"
                    } else {
                        "must be a finite number > 0"
                    },
                );
            }
        }
        if spec.band.0 >= spec.band.1 {
            return refuse("band", "the lower end must be below the upper");
        }
        if spec.components == 0 {
            return refuse("components", "must be at least 1");
        }
        let wp = 2.0 * std::f64::consts::PI / spec.tp_s;
        let (lo, hi) = (spec.band.0 * wp, spec.band.1 * wp);
        let dw = (hi - lo) / spec.components as f64;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(spec.seed);
        let n = spec.components;
        let (mut omega, mut phase, mut amp) = (
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        );
        for i in 0..n {
            // One frequency drawn inside each bin: the sum does not repeat with period 2π/dw.
            let w = lo + dw * (i as f64 + rng.random::<f64>());
            omega.push(w);
            phase.push(2.0 * std::f64::consts::PI * rng.random::<f64>());
            amp.push((2.0 * spec.shape(w) * dw).sqrt());
        }
        // Normalise to Hs = 4 sqrt(m0), m0 = Σ a²/2.
        let m0: f64 = amp.iter().map(|a| 0.5 * a * a).sum();
        let k = spec.hs_m / (4.0 * m0.sqrt());
        amp.iter_mut().for_each(|a| *a *= k);
        let half = 0.5 * tick_s;
        Ok(Self {
            amp_w: amp.iter().zip(&omega).map(|(a, w)| a * w).collect(),
            amp_w2: amp.iter().zip(&omega).map(|(a, w)| a * w * w).collect(),
            c: phase.iter().map(|p| p.cos()).collect(),
            s: phase.iter().map(|p| p.sin()).collect(),
            rc: omega.iter().map(|w| (w * half).cos()).collect(),
            rs: omega.iter().map(|w| (w * half).sin()).collect(),
            amp,
            omega,
            phase,
            half_tick_s: half,
            n_half: 0,
        })
    }

    fn advance_half(&mut self) {
        self.n_half += 1;
        if self.n_half.is_multiple_of(RESYNC_HALF_TICKS) {
            let t = self.n_half as f64 * self.half_tick_s;
            for i in 0..self.c.len() {
                let (s, c) = (self.omega[i] * t + self.phase[i]).sin_cos();
                (self.c[i], self.s[i]) = (c, s);
            }
        } else {
            for (((c, s), rc), rs) in self
                .c
                .iter_mut()
                .zip(self.s.iter_mut())
                .zip(&self.rc)
                .zip(&self.rs)
            {
                (*c, *s) = (*c * rc - *s * rs, *s * rc + *c * rs);
            }
        }
    }

    /// Calls `f(k, position)` for ticks `0..n` from the current state, position only, rotating a
    /// full tick at a time (the rescale pass of `target_max_m`). Leaves `self` untouched.
    pub(crate) fn positions(&self, n: u64, mut f: impl FnMut(u64, f64)) {
        let mut c = self.c.clone();
        let mut s = self.s.clone();
        let rc2: Vec<f64> = self
            .rc
            .iter()
            .zip(&self.rs)
            .map(|(c, s)| c * c - s * s)
            .collect();
        let rs2: Vec<f64> = self
            .rc
            .iter()
            .zip(&self.rs)
            .map(|(c, s)| 2.0 * c * s)
            .collect();
        for k in 0..n {
            f(k, self.amp.iter().zip(&c).map(|(a, c)| a * c).sum());
            let next = 2 * (k + 1);
            if next.is_multiple_of(RESYNC_HALF_TICKS) {
                let t = next as f64 * self.half_tick_s;
                for i in 0..c.len() {
                    (s[i], c[i]) = (self.omega[i] * t + self.phase[i]).sin_cos();
                }
            } else {
                for i in 0..c.len() {
                    (c[i], s[i]) = (c[i] * rc2[i] - s[i] * rs2[i], s[i] * rc2[i] + c[i] * rs2[i]);
                }
            }
        }
    }

    /// The sum over harmonics, in four interleaved partial sums: a single running sum is a chain of
    /// dependent additions (≈ 4 cycles each) that would dominate the tick.
    fn sample(&self) -> HeaveSample {
        let (mut p, mut v, mut a) = ([0.0f64; 4], [0.0f64; 4], [0.0f64; 4]);
        let chunks = self
            .amp
            .chunks_exact(4)
            .zip(self.amp_w.chunks_exact(4))
            .zip(self.amp_w2.chunks_exact(4))
            .zip(self.c.chunks_exact(4).zip(self.s.chunks_exact(4)));
        for (((am, aw), aw2), (c, s)) in chunks {
            for l in 0..4 {
                p[l] += am[l] * c[l];
                v[l] -= aw[l] * s[l];
                a[l] -= aw2[l] * c[l];
            }
        }
        let sum = |x: [f64; 4]| (x[0] + x[1]) + (x[2] + x[3]);
        let mut out = HeaveSample {
            pos_m: sum(p),
            vel_m_s: sum(v),
            acc_m_s2: sum(a),
        };
        for i in self.c.len() / 4 * 4..self.c.len() {
            out.pos_m += self.amp[i] * self.c[i];
            out.vel_m_s -= self.amp_w[i] * self.s[i];
            out.acc_m_s2 -= self.amp_w2[i] * self.c[i];
        }
        out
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
