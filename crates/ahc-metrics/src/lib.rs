//! Metrics of a heave-compensation run. Streaming where possible (the live monitor uses the same
//! accumulator as the offline simulator), no allocation per sample.

/// Compensation figures over the evaluation window.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Compensation {
    /// ζ = 1 - RMS(load position) / RMS(heave): the headline compensation rate (1 = perfect).
    pub zeta: f64,
    /// Δmax = max |load position| (eq. 22: heave minus compensation), m.
    pub delta_max_m: f64,
    pub rms_load_m: f64,
    pub rms_heave_m: f64,
    /// max |heave| over the window, m.
    pub heave_peak_m: f64,
    /// Eq. 21 read literally, `1 - sqrt(mean((x - x̂)² / x²))`: it divides by the heave at every zero
    /// crossing, so it is dominated by a few samples near zero. Secondary and flagged; samples with
    /// heave exactly zero are left out of it.
    pub zeta_eq21_literal: f64,
    /// Samples in the evaluation window.
    pub samples: u64,
}

/// Accumulates [`Compensation`] sample by sample from `eval_start_s` on.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CompensationAccumulator {
    eval_start_s: f64,
    n: u64,
    sum_load2: f64,
    sum_heave2: f64,
    max_abs_load: f64,
    max_abs_heave: f64,
    sum_ratio2: f64,
    n_ratio: u64,
}

impl CompensationAccumulator {
    pub fn new(eval_start_s: f64) -> Self {
        Self {
            eval_start_s,
            ..Default::default()
        }
    }

    /// `heave_m`: ship heave (the disturbance x); `load_m`: load position (x - x̂), both m.
    #[inline]
    pub fn push(&mut self, t_s: f64, heave_m: f64, load_m: f64) {
        if t_s < self.eval_start_s {
            return;
        }
        self.n += 1;
        self.sum_load2 += load_m * load_m;
        self.sum_heave2 += heave_m * heave_m;
        self.max_abs_load = self.max_abs_load.max(load_m.abs());
        self.max_abs_heave = self.max_abs_heave.max(heave_m.abs());
        if heave_m != 0.0 {
            self.n_ratio += 1;
            self.sum_ratio2 += (load_m / heave_m).powi(2);
        }
    }

    pub fn finish(&self) -> Compensation {
        let n = self.n.max(1) as f64;
        let rms_load_m = (self.sum_load2 / n).sqrt();
        let rms_heave_m = (self.sum_heave2 / n).sqrt();
        Compensation {
            zeta: if rms_heave_m > 0.0 {
                1.0 - rms_load_m / rms_heave_m
            } else {
                f64::NAN
            },
            delta_max_m: self.max_abs_load,
            rms_load_m,
            rms_heave_m,
            heave_peak_m: self.max_abs_heave,
            zeta_eq21_literal: if self.n_ratio > 0 {
                1.0 - (self.sum_ratio2 / self.n_ratio as f64).sqrt()
            } else {
                f64::NAN
            },
            samples: self.n,
        }
    }
}

/// Step-response figures as MATLAB's `stepinfo` computes them (its defaults, except a 5 % settling
/// band as the paper uses): rise time 10-90 %, peak time, overshoot, settling time. Times are from
/// the step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepInfo {
    pub rise_time_s: f64,
    pub peak_time_s: f64,
    /// Overshoot as a fraction of the step (0.0118 = 1.18 %).
    pub overshoot: f64,
    pub settling_time_s: f64,
    /// The response's final value (its last sample, as `stepinfo` takes it).
    pub final_value: f64,
}

/// `t` and `y` sampled together; `y` is taken as `y0` (its value at the step) before `t_step_s`.
/// Returns `None` when the response does not move or never crosses 90 %.
pub fn step_info(t: &[f64], y: &[f64], t_step_s: f64, settle_band: f64) -> Option<StepInfo> {
    let start = t.partition_point(|&x| x < t_step_s);
    if start >= t.len() || t.len() != y.len() {
        return None;
    }
    let (ts, ys) = (&t[start..], &y[start..]);
    let y0 = ys[0];
    let yf = *ys.last()?;
    let span = yf - y0;
    if span == 0.0 || !span.is_finite() {
        return None;
    }
    // Normalised response: 0 at the start, 1 at the final value.
    let norm = |v: f64| (v - y0) / span;
    let cross = |level: f64| -> Option<f64> {
        let i = ys.iter().position(|&v| norm(v) >= level)?;
        if i == 0 {
            return Some(ts[0]);
        }
        // Linear interpolation between the samples around the crossing.
        let (a, b) = (norm(ys[i - 1]), norm(ys[i]));
        Some(ts[i - 1] + (level - a) / (b - a) * (ts[i] - ts[i - 1]))
    };
    let rise_time_s = cross(0.9)? - cross(0.1)?;
    let (i_peak, peak) = ys
        .iter()
        .enumerate()
        .map(|(i, &v)| (i, norm(v)))
        .fold((0, f64::MIN), |acc, x| if x.1 > acc.1 { x } else { acc });
    let settle_from = ys
        .iter()
        .rposition(|&v| (norm(v) - 1.0).abs() > settle_band);
    let settling_time_s = match settle_from {
        Some(i) if i + 1 < ts.len() => ts[i + 1] - t_step_s,
        Some(_) => f64::NAN,
        None => 0.0,
    };
    Some(StepInfo {
        rise_time_s,
        peak_time_s: ts[i_peak] - t_step_s,
        overshoot: (peak - 1.0).max(0.0),
        settling_time_s,
        final_value: yf,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zeta_and_delta_max() {
        let mut acc = CompensationAccumulator::new(1.0);
        for k in 0..20_000 {
            let t = k as f64 * 1e-3;
            let heave = (t).sin();
            // The load keeps 10 % of the heave, plus a start-up transient before 1 s that must not count.
            let load = if t < 1.0 { 5.0 } else { 0.1 * heave };
            acc.push(t, heave, load);
        }
        let m = acc.finish();
        assert!((m.zeta - 0.9).abs() < 1e-12, "{}", m.zeta);
        assert!((m.delta_max_m - 0.1).abs() < 1e-6);
        assert!((m.zeta_eq21_literal - 0.9).abs() < 1e-9);
        assert_eq!(m.samples, 19_000);
    }

    #[test]
    fn eq21_literal_blows_up_near_zero_crossings() {
        let mut acc = CompensationAccumulator::new(0.0);
        for k in 0..10_000 {
            let t = k as f64 * 1e-3;
            // A constant 1 mm load error: harmless, but eq. 21 divides it by sin(t)².
            acc.push(t, (t).sin(), 1e-3);
        }
        let m = acc.finish();
        assert!(m.zeta > 0.99);
        assert!(
            m.zeta_eq21_literal < m.zeta - 0.05,
            "{}",
            m.zeta_eq21_literal
        );
    }

    /// A first-order lag with τ = 1 s: rise time τ ln 9, no overshoot, 5 % settling 3τ.
    #[test]
    fn step_info_of_a_first_order_lag() {
        let t: Vec<f64> = (0..20_000).map(|k| k as f64 * 1e-3).collect();
        let y: Vec<f64> = t
            .iter()
            .map(|&t| {
                if t < 1.0 {
                    0.0
                } else {
                    1.0 - (-(t - 1.0)).exp()
                }
            })
            .collect();
        let s = step_info(&t, &y, 1.0, 0.05).unwrap();
        assert!(
            (s.rise_time_s - 9f64.ln()).abs() < 2e-3,
            "{}",
            s.rise_time_s
        );
        assert!(
            (s.settling_time_s - 20f64.ln()).abs() < 2e-3,
            "{}",
            s.settling_time_s
        );
        assert_eq!(s.overshoot, 0.0);
    }

    /// A damped oscillator with ζ = 0.5: overshoot exp(-πζ/√(1-ζ²)) = 16.3 %, peak at π/ω_d.
    #[test]
    fn step_info_of_an_underdamped_response() {
        let (z, wn) = (0.5f64, 2.0f64);
        let wd = wn * (1.0 - z * z).sqrt();
        let t: Vec<f64> = (0..30_000).map(|k| k as f64 * 1e-3).collect();
        let y: Vec<f64> = t
            .iter()
            .map(|&t| {
                1.0 - (-z * wn * t).exp()
                    * ((wd * t).cos() + z / (1.0 - z * z).sqrt() * (wd * t).sin())
            })
            .collect();
        let s = step_info(&t, &y, 0.0, 0.05).unwrap();
        let os = (-std::f64::consts::PI * z / (1.0 - z * z).sqrt()).exp();
        assert!((s.overshoot - os).abs() < 1e-4, "{}", s.overshoot);
        assert!((s.peak_time_s - std::f64::consts::PI / wd).abs() < 2e-3);
        assert!(step_info(&t, &vec![0.0; t.len()], 0.0, 0.05).is_none());
    }
}

/// How well a heave estimate follows the true heave: RMS error, and the lag that best aligns the
/// two (positive: the estimate is late) with the RMS error at that lag.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EstimateStats {
    pub rms_error_m: f64,
    pub max_error_m: f64,
    pub lag_s: f64,
    pub rms_error_at_lag_m: f64,
    pub samples: u64,
}

/// Lags searched by [`EstimateAccumulator`], in ticks: from `-LEAD` (early) to `LAG` (late).
const LEAD: usize = 100;
const LAG: usize = 400;
const SPAN: usize = LEAD + LAG + 1;

/// Accumulates [`EstimateStats`] tick by tick from `eval_start_s` on; the lag is searched over
/// −100 ms … +400 ms in one-tick steps (fixed memory, no allocation per sample).
#[derive(Debug, Clone)]
pub struct EstimateAccumulator {
    eval_start_s: f64,
    tick_s: f64,
    truth: Box<[f64; SPAN]>,
    est: Box<[f64; SPAN]>,
    /// Samples pushed in the window so far.
    n: usize,
    sum_err2: Box<[f64; SPAN]>,
    counted: u64,
    sum2: f64,
    max_err: f64,
}

impl EstimateAccumulator {
    pub fn new(eval_start_s: f64, tick_s: f64) -> Self {
        Self {
            eval_start_s,
            tick_s,
            truth: Box::new([0.0; SPAN]),
            est: Box::new([0.0; SPAN]),
            n: 0,
            sum_err2: Box::new([0.0; SPAN]),
            counted: 0,
            sum2: 0.0,
            max_err: 0.0,
        }
    }

    /// One tick: the true heave and its estimate, m.
    pub fn push(&mut self, t_s: f64, truth_m: f64, estimate_m: f64) {
        if t_s < self.eval_start_s {
            return;
        }
        let e = estimate_m - truth_m;
        self.sum2 += e * e;
        self.max_err = self.max_err.max(e.abs());
        let i = self.n % SPAN;
        self.truth[i] = truth_m;
        self.est[i] = estimate_m;
        self.n += 1;
        if self.n < SPAN {
            return;
        }
        // The estimate LEAD ticks back (c = now - LEAD) against the truth at every lag around it:
        // lag = j - LEAD ticks compares it with the truth at c - lag = now - j (all in the ring).
        let now = self.n - 1;
        let e_i = self.est[(now - LEAD) % SPAN];
        for (j, s) in self.sum_err2.iter_mut().enumerate() {
            let d = e_i - self.truth[(now - j) % SPAN];
            *s += d * d;
        }
        self.counted += 1;
    }

    pub fn finish(&self) -> EstimateStats {
        let n = (self.n as f64).max(1.0);
        let c = (self.counted as f64).max(1.0);
        let (j, best) =
            self.sum_err2
                .iter()
                .enumerate()
                .fold(
                    (LEAD, f64::INFINITY),
                    |b, (j, &s)| if s < b.1 { (j, s) } else { b },
                );
        EstimateStats {
            rms_error_m: (self.sum2 / n).sqrt(),
            max_error_m: self.max_err,
            lag_s: (j as f64 - LEAD as f64) * self.tick_s,
            rms_error_at_lag_m: (best / c).sqrt(),
            samples: self.n as u64,
        }
    }
}
