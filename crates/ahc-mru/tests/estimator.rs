//! The heave estimator against a known heave: its lag and its noise, measured through a modelled
//! unit and the same intake as a live one.

use ahc_mru::chain::{EstimatorConfig, ModelledUnit, ReceiverConfig};
use ahc_mru::estimate::KalmanConfig;
use ahc_mru::model::{ModelFormat, MruModel, MruModelConfig};
use ahc_mru::signal::{Conditioning, Format, Limits, ResampleConfig, SignalQuality};

const TICK: f64 = 1e-3;

fn receiver(model: &MruModelConfig, estimator: EstimatorConfig) -> ReceiverConfig {
    ReceiverConfig {
        format: match model.format {
            ModelFormat::Tss1 => Format::Tss1,
            ModelFormat::Nmea => Format::Nmea,
        },
        limits: Limits::DEFAULT,
        conditioning: Conditioning::IDENTITY,
        estimator,
    }
}

fn kalman(model: &MruModelConfig) -> EstimatorConfig {
    EstimatorConfig::Kalman(KalmanConfig {
        latency_s: model.latency_s,
        ..KalmanConfig::DEFAULT
    })
}

fn lowpass() -> EstimatorConfig {
    EstimatorConfig::Lowpass(ResampleConfig {
        tick_s: TICK,
        holdback_s: 0.06,
        cutoff_hz: 2.0,
        lead_s: 0.0,
        degraded_after_s: 0.15,
        timeout_s: 0.5,
    })
}

/// Runs a sine of amplitude `a` and period `period` through the unit for `secs`; returns
/// (estimate, truth) from 5 s on.
fn run_sine(
    model: MruModelConfig,
    est: EstimatorConfig,
    a: f64,
    period: f64,
    secs: f64,
) -> (Vec<f64>, Vec<f64>) {
    let rx = receiver(&model, est);
    let mut unit = ModelledUnit::new(model, &rx, TICK);
    let w = std::f64::consts::TAU / period;
    let (mut est, mut truth) = (Vec::new(), Vec::new());
    for k in 0..(secs / TICK) as usize {
        let t = k as f64 * TICK;
        let s = unit.tick(t, a * (w * t).sin(), -a * w * w * (w * t).sin());
        if t >= 5.0 {
            assert_ne!(s.quality, SignalQuality::Invalid, "t = {t}");
            est.push(s.heave_m);
            truth.push(a * (w * t).sin());
        }
    }
    (est, truth)
}

/// The lag (s, positive: the estimate is late) that best aligns `est` with `truth`, searched over
/// ±300 ms in 1 ms steps, and the RMS error at that lag.
fn fitted_lag(est: &[f64], truth: &[f64]) -> (f64, f64) {
    let mut best = (0i64, f64::INFINITY);
    for lag in -300i64..=300 {
        let mut s = 0.0;
        let mut n = 0;
        for i in 300..est.len() - 300 {
            let e = est[i] - truth[(i as i64 - lag) as usize];
            s += e * e;
            n += 1;
        }
        let rms = (s / n as f64).sqrt();
        if rms < best.1 {
            best = (lag, rms);
        }
    }
    (best.0 as f64 * TICK, best.1)
}

fn rms_err(est: &[f64], truth: &[f64]) -> f64 {
    let s: f64 = est.iter().zip(truth).map(|(e, t)| (e - t).powi(2)).sum();
    (s / est.len() as f64).sqrt()
}

/// The target: at 20 Hz input the estimator's lag on a sine is at most 5 ms, at wave
/// periods from 5 to 15 s, with the typical unit (10 ms latency, 1 cm and 0.01 m/s² of noise);
/// and it is well below the low-pass path's 173 ms.
#[test]
fn kalman_has_no_lag_at_20_hz() {
    for period in [5.0, 8.0, 10.0, 15.0] {
        let m = MruModelConfig::TYPICAL;
        let (e, t) = run_sine(m, kalman(&m), 0.5, period, 60.0);
        let (lag, rms) = fitted_lag(&e, &t);
        let (lp_e, lp_t) = run_sine(m, lowpass(), 0.5, period, 60.0);
        let (lp_lag, _) = fitted_lag(&lp_e, &lp_t);
        println!(
            "T {period} s: kalman lag {:.1} ms, rms at that lag {:.2} mm, rms {:.2} mm; lowpass lag {:.1} ms",
            lag * 1e3,
            rms * 1e3,
            rms_err(&e, &t) * 1e3,
            lp_lag * 1e3
        );
        assert!(lag.abs() <= 0.005, "T {period}: lag {lag}");
        assert!(
            rms_err(&e, &t) < 0.006,
            "T {period}: rms {}",
            rms_err(&e, &t)
        );
        // The low-pass path: its stated 173 ms plus the unit's 10 ms latency.
        assert!((lp_lag - 0.183).abs() < 0.01, "lowpass lag {lp_lag}");
    }
}

/// Without acceleration (NMEA) the filter still has no lag by construction, but is noisier.
#[test]
fn kalman_without_acceleration() {
    let m = MruModelConfig {
        format: ModelFormat::Nmea,
        ..MruModelConfig::TYPICAL
    };
    let (e, t) = run_sine(m, kalman(&m), 0.5, 8.0, 60.0);
    let (lag, _) = fitted_lag(&e, &t);
    println!(
        "nmea 20 Hz: lag {:.1} ms, rms {:.2} mm",
        lag * 1e3,
        rms_err(&e, &t) * 1e3
    );
    assert!(lag.abs() <= 0.010, "lag {lag}");
    assert!(rms_err(&e, &t) < 0.015);
}

/// The same seed gives the same telegrams; another seed other ones.
/// `ticks` of a 0.3 m, 9 s heave through `m`: each telegram's arrival time (its bits) and bytes.
fn telegrams_of(m: &mut MruModel, ticks: u64) -> Vec<(u64, Vec<u8>)> {
    let mut out = Vec::new();
    for k in 0..ticks {
        let t = k as f64 * TICK;
        m.observe(t, TICK, 0.3 * (0.7 * t).sin(), -0.147 * (0.7 * t).sin());
        while let Some(tg) = m.arrived(t) {
            out.push((tg.arrival_s.to_bits(), tg.bytes().to_vec()));
        }
    }
    out
}

#[test]
fn model_is_deterministic_for_a_seed() {
    let bytes = |seed: u64| {
        let mut m = MruModel::new(MruModelConfig {
            seed,
            drop_prob: 0.1,
            burst_len: 3,
            bias_m: 0.02,
            ..MruModelConfig::TYPICAL
        });
        telegrams_of(&mut m, 5000)
    };
    let a = bytes(7);
    assert_eq!(a, bytes(7));
    assert_ne!(a, bytes(8));
    // 100 telegrams in 5 s at 20 Hz, about 10 % starting a burst of 3 lost.
    assert!(a.len() > 40 && a.len() < 95, "{}", a.len());
    // Each is a valid TSS1 telegram, arriving 10 ms after its tick.
    for (t, b) in &a {
        assert!(
            ahc_mru::parse_tss1(b).is_ok(),
            "{}",
            String::from_utf8_lossy(b)
        );
        let ms = f64::from_bits(*t) * 1e3;
        assert!(
            (ms - ms.round()).abs() < 1e-6 && (ms.round() as i64 - 10) % 50 == 0,
            "{ms}"
        );
    }
}

/// A noisy line flips bits of the telegrams and nothing else: against a clean line of the same
/// seed the noise, the losses and the arrival times are the same, the bytes differ in exactly the
/// bits the model counts, and about `bit_error_rate` of all bits.
#[test]
fn bit_errors_flip_only_the_bits_they_count() {
    let telegrams = |ber: f64| {
        let mut m = MruModel::new(MruModelConfig {
            drop_prob: 0.05,
            bit_error_rate: ber,
            ..MruModelConfig::TYPICAL
        });
        (telegrams_of(&mut m, 200_000), m.flipped_bits)
    };
    let ((clean, none), (noisy, flipped)) = (telegrams(0.0), telegrams(1e-3));
    assert_eq!(none, 0);
    assert_eq!(clean.len(), noisy.len());
    let (mut differ, mut bits) = (0u64, 0u64);
    for ((ta, a), (tb, b)) in clean.iter().zip(&noisy) {
        assert_eq!((ta, a.len()), (tb, b.len()));
        let d: u32 = a.iter().zip(b).map(|(x, y)| (x ^ y).count_ones()).sum();
        differ += u64::from(d);
        bits += 8 * a.len() as u64;
    }
    assert_eq!(differ, flipped);
    // Binomial: 1e-3 of about 800 000 bits, 800 ± 28; within 5σ.
    let expect = 1e-3 * bits as f64;
    assert!(
        (flipped as f64 - expect).abs() < 5.0 * expect.sqrt(),
        "{flipped} flipped of {bits} bits"
    );
}
