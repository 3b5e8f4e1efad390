//! The heave estimate at every tick, *now*: a Kalman filter on heave, heave rate and heave
//! acceleration that fuses the MRU's heave fixes with its vertical acceleration (TSS1) when the
//! telegram carries it, runs its time update between telegrams, and takes the unit's latency into
//! account. The default signal path; `estimator = "lowpass"` selects the older interpolate-late
//! and low-pass path ([`crate::signal::Resampler`]) instead, for comparison.
//!
//! ## Model
//! State `x = [p, v, a]` (m, m/s, m/s², positive up), a white-noise jerk of power spectral
//! density `q` (the Wiener-process-acceleration model, Bar-Shalom, Li & Kirubarajan, *Estimation
//! with Applications to Tracking and Navigation*, 2001, §6.3.3): over `dt`,
//!
//! `F = [[1, dt, dt²/2], [0, 1, dt], [0, 0, 1]]`,
//! `Q = q [[dt⁵/20, dt⁴/8, dt³/6], [dt⁴/8, dt³/3, dt²/2], [dt³/6, dt²/2, dt]]`.
//!
//! Measurements: heave `p + n_p` with variance `σ_p² + (1 cm)²/12` (noise plus the telegram's
//! quantisation), and, where present, acceleration `a + n_a` with variance `σ_a²`; applied one
//! after the other as scalar updates.
//!
//! ## Latency, and why there is no ring of past states
//! A fix that arrives at `t` was measured at `t_m = t − latency_s`. The filter keeps its state at
//! the time of its newest measurement (`t_m`), not at the present: a new fix is a time update
//! from the previous measurement time to its own, then the measurement update. The estimate
//! published at tick `t` is the time update from `t_m` to `t` with no measurement — the state the
//! filter would hold if it ran to `t` without news — so the delayed measurement is applied at the
//! right time and the output has no lag by construction, at no cost but a 3×3 product per tick.
//! Prediction further ahead (`predict_s` of the controller's outer loop) is the same time update
//! carried further.
//!
//! ## Gating the acceleration
//! TSS1 has no checksum, and its acceleration is not range-checked by the validator (which
//! judges the heave). The filter trusts the acceleration (σ 0.01 m/s²), so before this gate one
//! corrupted hex digit of it moved the published heave by 0.38 m (measured, see the tests). An
//! acceleration whose innovation is beyond [`ACC_GATE_SIGMA`] standard deviations of its own
//! spread (`ν² > g² S`, `S = P_aa + σ_a²`) is not applied. A real sea stays well inside: with
//! the default jerk density, 20 Hz telegrams give `√S` ≈ 0.05 m/s², a gate of 0.26 m/s², against
//! a change of acceleration over 50 ms of 0.05 m/s² in a 4 m sea at 8 s. If
//! [`ACC_REOPEN`] are gated in a row, the filter's own acceleration is taken to be what is wrong
//! (a corrupted first fix, or a unit that changed): its variance is set to 1 (m/s²)² and that
//! one is applied, as the validator's overrule does for the heave.
//!
//! ## Quality
//! Invalid before the first fix and after `timeout_s` without one (the next fix starts afresh);
//! degraded while the filter settles after acquisition (`settle_s`), after `degraded_after_s`
//! without a fix, or when the unit flags its value.

use crate::signal::{Fix, Resampled, SignalQuality};

/// Settings of the filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KalmanConfig {
    /// The unit's latency (measurement to arrival), s.
    pub latency_s: f64,
    /// Power spectral density of the jerk, m²/s⁵.
    pub jerk_psd: f64,
    /// Standard deviation of the heave fixes, m (the quantisation is added).
    pub heave_noise_m: f64,
    /// Standard deviation of the acceleration, m/s².
    pub acc_noise_m_s2: f64,
    /// Resolution of the heave in the telegrams, m (TSS1 and `$PSXN,23`: 1 cm).
    pub resolution_m: f64,
    pub degraded_after_s: f64,
    pub timeout_s: f64,
    /// Degraded for this long after (re)acquisition, s.
    pub settle_s: f64,
}

impl KalmanConfig {
    /// The defaults: tuned on 20 Hz TSS1 with 1 cm and 0.01 m/s² of noise over the JONSWAP sea
    /// (see the tests); `q` sets how fast the filter believes the acceleration can change.
    pub const DEFAULT: Self = Self {
        latency_s: 0.0,
        jerk_psd: 0.05,
        heave_noise_m: 0.01,
        acc_noise_m_s2: 0.01,
        resolution_m: 0.01,
        degraded_after_s: 0.15,
        timeout_s: 0.5,
        settle_s: 2.0,
    };
}

/// Innovation gate of the acceleration, in standard deviations (module docs).
pub const ACC_GATE_SIGMA: f64 = 5.0;
/// Accelerations gated in a row after which the filter's own is reset (module docs).
pub const ACC_REOPEN: u32 = 3;

type M3 = [[f64; 3]; 3];

/// The filter (module docs).
#[derive(Debug, Clone)]
pub struct Kalman {
    cfg: KalmanConfig,
    x: [f64; 3],
    p: M3,
    /// Time of the state `x`, s (the newest measurement's).
    t_m: f64,
    /// Arrival of the newest fix, s; when the signal was acquired, s.
    newest_s: Option<f64>,
    acquired_s: Option<f64>,
    flagged: bool,
    /// Accelerations gated in a row, and in all.
    gated_run: u32,
    gated: u64,
}

impl Kalman {
    pub fn new(cfg: KalmanConfig) -> Self {
        Self {
            cfg,
            x: [0.0; 3],
            p: [[0.0; 3]; 3],
            t_m: 0.0,
            newest_s: None,
            acquired_s: None,
            flagged: false,
            gated_run: 0,
            gated: 0,
        }
    }

    pub fn config(&self) -> &KalmanConfig {
        &self.cfg
    }

    /// A validated, conditioned fix stamped with its arrival time.
    pub fn push(&mut self, f: Fix) {
        let t = f.t_s - self.cfg.latency_s;
        if self.acquired_s.is_none() {
            self.start(t, &f);
        } else {
            self.time_update((t - self.t_m).max(0.0));
            self.t_m = self.t_m.max(t);
            let r_p = self.cfg.heave_noise_m.powi(2) + self.cfg.resolution_m.powi(2) / 12.0;
            self.update(0, f.heave_m, r_p);
            if let Some(a) = f.acc_m_s2
                && self.cfg.acc_noise_m_s2 > 0.0
            {
                self.update_acc(a);
            }
        }
        self.newest_s = Some(f.t_s);
        self.flagged = f.degraded;
    }

    /// (Re)acquisition: the state at the fix, the rate unknown (1 m/s), the acceleration the
    /// fix's or unknown (1 m/s²).
    fn start(&mut self, t: f64, f: &Fix) {
        let r_p = self.cfg.heave_noise_m.powi(2) + self.cfg.resolution_m.powi(2) / 12.0;
        let (a, var_a) = match f.acc_m_s2 {
            Some(a) if self.cfg.acc_noise_m_s2 > 0.0 => (a, self.cfg.acc_noise_m_s2.powi(2)),
            _ => (0.0, 1.0),
        };
        self.x = [f.heave_m, 0.0, a];
        self.p = [[r_p, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, var_a]];
        self.t_m = t;
        self.acquired_s = Some(f.t_s);
        self.gated_run = 0;
    }

    /// The acceleration measurement `a` [m/s²], through the gate (module docs).
    fn update_acc(&mut self, a: f64) {
        let r = self.cfg.acc_noise_m_s2.powi(2);
        let innov = a - self.x[2];
        if innov * innov > ACC_GATE_SIGMA * ACC_GATE_SIGMA * (self.p[2][2] + r) {
            self.gated += 1;
            self.gated_run += 1;
            if self.gated_run < ACC_REOPEN {
                return;
            }
            self.p[2][2] = self.p[2][2].max(1.0);
        }
        self.gated_run = 0;
        self.update(2, a, r);
    }

    /// Accelerations the gate has refused since the start (module docs).
    pub fn acc_gated(&self) -> u64 {
        self.gated
    }

    /// `x ← F x`, `P ← F P Fᵀ + Q` over `dt` (module docs).
    fn time_update(&mut self, dt: f64) {
        if dt <= 0.0 {
            return;
        }
        let f = transition(dt);
        self.x = mul_v(&f, &self.x);
        let fp = mul(&f, &self.p);
        let mut p = mul_t(&fp, &f);
        let q = self.cfg.jerk_psd;
        let (d2, d3) = (dt * dt, dt * dt * dt);
        let qm = [
            [d3 * d2 / 20.0, d2 * d2 / 8.0, d3 / 6.0],
            [d2 * d2 / 8.0, d3 / 3.0, d2 / 2.0],
            [d3 / 6.0, d2 / 2.0, dt],
        ];
        for (pr, qr) in p.iter_mut().zip(qm) {
            for (pij, qij) in pr.iter_mut().zip(qr) {
                *pij += q * qij;
            }
        }
        self.p = p;
    }

    /// Scalar measurement `z` of state component `i` with variance `r`.
    fn update(&mut self, i: usize, z: f64, r: f64) {
        let s = self.p[i][i] + r;
        let k = [self.p[0][i] / s, self.p[1][i] / s, self.p[2][i] / s];
        let innov = z - self.x[i];
        let row = self.p[i];
        for ((xj, pj), kj) in self.x.iter_mut().zip(self.p.iter_mut()).zip(k) {
            *xj += kj * innov;
            for (pjl, rl) in pj.iter_mut().zip(row) {
                *pjl -= kj * rl;
            }
        }
        // Keep P symmetric against rounding.
        for j in 0..3 {
            for l in 0..j {
                let m = 0.5 * (self.p[j][l] + self.p[l][j]);
                self.p[j][l] = m;
                self.p[l][j] = m;
            }
        }
    }

    /// The estimate at `t_s` (the present; any time at or after the newest measurement).
    pub fn sample(&mut self, t_s: f64) -> Resampled {
        let Some(newest) = self.newest_s else {
            return invalid(0.0, f64::INFINITY);
        };
        let age_s = t_s - newest;
        if age_s > self.cfg.timeout_s {
            self.acquired_s = None;
            return invalid(self.x[0], age_s);
        }
        let x = mul_v(&transition((t_s - self.t_m).max(0.0)), &self.x);
        let settling = self
            .acquired_s
            .is_some_and(|t0| t_s - t0 < self.cfg.settle_s);
        let quality = if settling || self.flagged || age_s > self.cfg.degraded_after_s {
            SignalQuality::Degraded
        } else {
            SignalQuality::Good
        };
        Resampled {
            heave_m: x[0],
            rate_m_s: x[1],
            acc_m_s2: x[2],
            quality,
            age_s,
        }
    }

    /// The standard deviation of the heave estimate now, m (the filter's own belief).
    pub fn heave_sigma_m(&self) -> f64 {
        self.p[0][0].max(0.0).sqrt()
    }
}

fn invalid(heave_m: f64, age_s: f64) -> Resampled {
    Resampled {
        heave_m,
        rate_m_s: 0.0,
        acc_m_s2: 0.0,
        quality: SignalQuality::Invalid,
        age_s,
    }
}

fn transition(dt: f64) -> M3 {
    [[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]]
}

fn mul(a: &M3, b: &M3) -> M3 {
    core::array::from_fn(|i| core::array::from_fn(|j| (0..3).map(|k| a[i][k] * b[k][j]).sum()))
}

/// `a bᵀ`.
fn mul_t(a: &M3, b: &M3) -> M3 {
    core::array::from_fn(|i| core::array::from_fn(|j| (0..3).map(|k| a[i][k] * b[j][k]).sum()))
}

fn mul_v(a: &M3, x: &[f64; 3]) -> [f64; 3] {
    core::array::from_fn(|i| (0..3).map(|k| a[i][k] * x[k]).sum())
}
