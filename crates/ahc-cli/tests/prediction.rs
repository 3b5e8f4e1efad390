//! Issue 16: the heave predicted ahead (the outer loop's `predict_s`: the Taylor extrapolation of
//! the Kalman estimate's heave, rate and acceleration, `ahc_control::Reference::predicted`) against
//! the true heave at that time, on a multi-sine and on the JONSWAP sea, measured through the
//! `sea-mru` unit (20 Hz TSS1 with acceleration, 10 ms latency, 1 cm and 0.01 m/s² noise). Each
//! horizon's error is compared with not predicting at all (the estimate now, taken for the
//! heave then); the figures are printed.

use ahc_config::{ConfigDir, load_scenario};
use ahc_control::Reference;
use ahc_heave::HeaveGenerator;
use ahc_mru::chain::ModelledUnit;

const HORIZONS_S: [f64; 4] = [0.005, 0.02, 0.05, 0.2];

fn cfg() -> ConfigDir {
    ConfigDir::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../config"))
}

/// RMS error of the prediction and of persistence at each horizon, from 30 s on, m.
fn errors(truth: &[(f64, f64)], unit: &mut ModelledUnit, tick_s: f64) -> Vec<(f64, f64)> {
    let est: Vec<Reference> = truth
        .iter()
        .enumerate()
        .map(|(k, &(pos, acc))| {
            let s = unit.tick(k as f64 * tick_s, pos, acc);
            Reference {
                r: s.heave_m,
                r_dot: s.rate_m_s,
                r_ddot: s.acc_m_s2,
            }
        })
        .collect();
    let from = (30.0 / tick_s) as usize;
    HORIZONS_S
        .iter()
        .map(|&h| {
            let n = (h / tick_s).round() as usize;
            let (mut pred, mut persist, mut count) = (0.0, 0.0, 0.0);
            for k in from..truth.len() - n {
                let later = truth[k + n].0;
                pred += (est[k].predicted(h).r - later).powi(2);
                persist += (est[k].r - later).powi(2);
                count += 1.0;
            }
            ((pred / count).sqrt(), (persist / count).sqrt())
        })
        .collect()
}

fn check(name: &str, truth: &[(f64, f64)]) {
    let c = cfg();
    let sc = load_scenario(&c.resolve("scenarios", "sea-mru").unwrap(), 1e-3).unwrap();
    let m = sc.measurement.unwrap();
    let mut unit = ModelledUnit::new(m.model, &m.receiver, 1e-3);
    let e = errors(truth, &mut unit, 1e-3);
    for (h, (pred, persist)) in HORIZONS_S.iter().zip(&e) {
        eprintln!(
            "{name}: {:3.0} ms ahead: predicted {:.2} mm rms, not predicting {:.2} mm",
            1e3 * h,
            1e3 * pred,
            1e3 * persist
        );
    }
    // Prediction beats not predicting from 20 ms on (at 5 ms both are the estimate's own noise),
    // and its error grows with the horizon.
    for (pred, persist) in &e[1..] {
        assert!(pred < persist, "{name}: {e:?}");
    }
    assert!(
        e.windows(2).all(|w| w[0].0 <= w[1].0 * 1.05),
        "{name}: {e:?}"
    );
    // Within the 5-20 ms the loop needs, the predicted heave is as good as the estimate (≈3 mm).
    assert!(e[0].0 < 0.005 && e[1].0 < 0.006, "{name}: {e:?}");
}

#[test]
fn prediction_error_on_a_multisine() {
    let parts = [(0.2, 9.0, 0.0), (0.1, 6.5, 1.0), (0.05, 12.0, 2.0)];
    let w = |p: f64| 2.0 * std::f64::consts::PI / p;
    let truth: Vec<(f64, f64)> = (0..120_000)
        .map(|k| {
            let t = k as f64 * 1e-3;
            parts.iter().fold((0.0, 0.0), |(x, a), &(amp, p, ph)| {
                let s = (w(p) * t + ph).sin();
                (x + amp * s, a - amp * w(p) * w(p) * s)
            })
        })
        .collect();
    check("multi-sine", &truth);
}

#[test]
fn prediction_error_on_the_jonswap_sea() {
    let c = cfg();
    let sc = load_scenario(&c.resolve("scenarios", "sea").unwrap(), 1e-3).unwrap();
    let mut g = HeaveGenerator::new(&sc.heave).unwrap();
    let truth: Vec<(f64, f64)> = (0..120_000)
        .map(|_| {
            let t = g.next_tick();
            (t.measured.pos_m, t.measured.acc_m_s2)
        })
        .collect();
    check("JONSWAP sea", &truth);
}
