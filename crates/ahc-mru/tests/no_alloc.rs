//! The signal path allocates nothing per telegram or per tick: decoding (TSS1 and NMEA, good and
//! bad lines), validating, and the resampler's push and sample, counted with a global allocator
//! that counts. (mru-feeder's 1 kHz loop runs `Resampler` and, for a recording, `Validator`.)

use ahc_alloc_count::on_this_thread;
use ahc_mru::signal::{
    Conditioning, Decoded, Decoder, Fix, Format, Limits, ResampleConfig, Resampler, Validator,
    hash_bytes,
};
use std::sync::atomic::Ordering;

#[global_allocator]
static A: ahc_alloc_count::Counting = ahc_alloc_count::Counting;

#[test]
fn signal_path_allocates_nothing() {
    let lines: Vec<Vec<u8>> = (0..2000)
        .map(|i| {
            let h = 0.5 * (i as f64 * 0.05).sin();
            match i % 5 {
                0 => ahc_mru::format_psxn23(0.1, 0.2, 200.0, h).into_bytes(),
                1 => b"$PSXN,20,1,0,0,0*3E".to_vec(),
                2 => b"$PSXN,23,0.58,-1.09,218.83,0.78*00".to_vec(), // bad checksum
                3 => b":00FFFF  0123g-0001  00X0\r\n".to_vec(),      // bad layout
                _ => ahc_mru::format_tss1(&ahc_mru::Tss1 {
                    horizontal_acc_m_s2: 0.0,
                    vertical_acc_m_s2: 0.0,
                    heave_m: h,
                    status: ahc_mru::Tss1Status {
                        aiding: b'F',
                        settled: true,
                    },
                    roll_deg: 0.0,
                    pitch_deg: 0.0,
                })
                .into_bytes(),
            }
        })
        .collect();
    let mut dec = Decoder::new(Format::Auto);
    let mut val = Validator::new(Limits::DEFAULT);
    let mut res = Resampler::new(ResampleConfig {
        tick_s: 1e-3,
        holdback_s: 0.06,
        cutoff_hz: 2.0,
        lead_s: 0.0,
        degraded_after_s: 0.15,
        timeout_s: 0.5,
    });
    let cond = Conditioning::IDENTITY;
    let mut out = 0.0;
    let before = on_this_thread();
    for (i, line) in lines.iter().enumerate() {
        let t = i as f64 * 0.01;
        if let Ok(Decoded::Heave {
            heave_m, degraded, ..
        }) = dec.decode(line)
            && val.check(t, heave_m, hash_bytes(line)).is_ok()
        {
            res.push(Fix {
                t_s: t,
                heave_m: cond.apply(heave_m),
                acc_m_s2: None,
                attitude: Default::default(),
                degraded,
            });
        }
        for j in 0..10 {
            out += res.sample(t + j as f64 * 1e-3).heave_m;
        }
    }
    let allocs = on_this_thread() - before;
    assert!(out.is_finite());
    assert_eq!(
        allocs, 0,
        "{allocs} allocations in 2000 telegrams and 20000 ticks"
    );
}

/// The modelled unit and its chain (model → telegram bytes → intake → Kalman filter), as the sim
/// and the feeder run it every tick, allocate nothing either.
#[test]
fn modelled_unit_and_kalman_allocate_nothing() {
    use ahc_mru::chain::{EstimatorConfig, ModelledUnit, ReceiverConfig};
    use ahc_mru::estimate::KalmanConfig;
    use ahc_mru::model::MruModelConfig;
    let rx = ReceiverConfig {
        format: Format::Tss1,
        limits: Limits::DEFAULT,
        conditioning: Conditioning::IDENTITY,
        estimator: EstimatorConfig::Kalman(KalmanConfig::DEFAULT),
    };
    let model = MruModelConfig {
        drop_prob: 0.05,
        burst_len: 4,
        bias_m: 0.01,
        bit_error_rate: 1e-3,
        ..MruModelConfig::TYPICAL
    };
    let mut unit = ModelledUnit::new(model, &rx, 1e-3);
    let mut out = 0.0;
    let before = on_this_thread();
    for k in 0..20_000 {
        let t = k as f64 * 1e-3;
        out += unit
            .tick(t, 0.5 * (0.6 * t).sin(), -0.18 * (0.6 * t).sin())
            .heave_m;
    }
    let allocs = on_this_thread() - before;
    assert!(out.is_finite());
    // 400 telegrams, about a fifth lost and a fifth with a flipped bit.
    assert!(unit.counters().accepted.load(Ordering::Relaxed) > 200);
    assert_eq!(allocs, 0, "{allocs} allocations in 20000 ticks");
}

/// A recording replayed through the chain (the feeder's and the simulator's file source) allocates
/// nothing per tick: the replay is decoded at load.
#[test]
fn replayed_unit_allocates_nothing() {
    use ahc_mru::chain::{EstimatorConfig, ReceiverConfig, ReplayedUnit};
    use ahc_mru::estimate::KalmanConfig;
    let text: String = (0..400)
        .map(|i| {
            let t = i as f64 * 0.05;
            let stamp = ahc_mru::log::format_iso8601_us(1_800_000_000_000_000 + i * 50_000);
            format!(
                "{stamp} {}",
                ahc_mru::format_psxn23(0.0, 0.0, 0.0, 0.4 * (0.7 * t).sin())
            )
        })
        .collect();
    let replay = ahc_mru::prepare_replay(&text, Format::Nmea, 20.0).unwrap();
    let rx = ReceiverConfig {
        format: Format::Nmea,
        limits: Limits::DEFAULT,
        conditioning: Conditioning::IDENTITY,
        estimator: EstimatorConfig::Kalman(KalmanConfig::DEFAULT),
    };
    let counters = std::sync::Arc::new(ahc_mru::intake::Counters::new());
    let mut unit = ReplayedUnit::new(std::sync::Arc::new(replay), &rx, counters.clone());
    let mut out = 0.0;
    let before = on_this_thread();
    for k in 0..20_000 {
        out += unit.tick(k as f64 * 1e-3).heave_m;
    }
    let allocs = on_this_thread() - before;
    assert!(out.is_finite());
    assert!(counters.accepted.load(Ordering::Relaxed) > 350);
    assert_eq!(allocs, 0, "{allocs} allocations in 20000 ticks");
}

/// The wave model beside the Kalman filter (`estimator = "oscillators"`) allocates nothing either,
/// through its identifications, warm-ups and take-overs (shortened here so that 200 s hold
/// several).
#[test]
fn the_wave_model_allocates_nothing() {
    use ahc_mru::chain::{EstimatorConfig, ModelledUnit, ReceiverConfig};
    use ahc_mru::estimate::KalmanConfig;
    use ahc_mru::model::MruModelConfig;
    use ahc_mru::waves::WavesConfig;
    let waves = WavesConfig {
        first_window_s: 30.0,
        reidentify_s: 20.0,
        ..WavesConfig::DEFAULT
    };
    let rx = ReceiverConfig {
        format: Format::Tss1,
        limits: Limits::DEFAULT,
        conditioning: Conditioning::IDENTITY,
        estimator: EstimatorConfig::Oscillators(KalmanConfig::DEFAULT, waves),
    };
    let mut unit = ModelledUnit::new(MruModelConfig::TYPICAL, &rx, 1e-3);
    let mut out = 0.0;
    let before = on_this_thread();
    for k in 0..200_000 {
        let t = k as f64 * 1e-3;
        let (a, b) = ((0.7 * t).sin(), (1.1 * t + 1.0).sin());
        out += unit
            .tick(t, 0.3 * a + 0.1 * b, -0.147 * a - 0.121 * b)
            .heave_m;
    }
    let allocs = on_this_thread() - before;
    assert!(out.is_finite());
    let (since, identified) = unit.estimator().waves().unwrap().identified();
    assert!(since.is_some() && identified >= 4, "{since:?} {identified}");
    assert_eq!(allocs, 0, "{allocs} allocations in 200 000 ticks");
}
