use super::*;

const SEAPATH: &str = include_str!("../../../config/data/NBP1406_seap-2014-08-01.nmea");

fn heave(spec: HeaveSpec, scale: Scale, fade: f64, duration: f64) -> HeaveGenerator {
    HeaveGenerator::new(&HeaveConfig {
        spec,
        scale,
        fade_in_s: fade,
        tick_s: 1e-3,
        duration_s: duration,
    })
    .unwrap()
}

#[test]
fn iso_time_stamps() {
    assert_eq!(recorded::iso("1970-01-01T00:00:00Z"), Some(0.0));
    assert_eq!(recorded::iso("2000-03-01T00:00:01.5Z"), Some(951_868_801.5));
    assert_eq!(recorded::iso("2014-13-01T00:00:00Z"), None);
}

#[test]
fn seapath_log_parses_completely() {
    let fmt = RecordingFormat::NmeaPsxn23 {
        untimed_rate_hz: 1.0,
    };
    let rec = Recording::parse(SEAPATH, fmt, false, false, 0.0).unwrap();
    assert_eq!(rec.t_s.len(), 714, "all $PSXN,23 sentences");
    assert_eq!(
        rec.skipped,
        recorded::Skipped::default(),
        "every checksum valid"
    );
    assert!(
        (rec.duration_s() - 713.0).abs() < 0.5,
        "{}",
        rec.duration_s()
    );
    // First sentence: heave 0.78 m positive down → -0.78 m up.
    assert_eq!(rec.heave_m[0], -0.78);
    // Statistics from the data's README: std ≈ 1.1 m, range ≈ -3.5 .. +3.3 m (positive down).
    let n = rec.heave_m.len() as f64;
    let mean = rec.heave_m.iter().sum::<f64>() / n;
    let std = (rec.heave_m.iter().map(|h| (h - mean).powi(2)).sum::<f64>() / n).sqrt();
    assert!(
        mean.abs() < 0.1 && (0.9..1.3).contains(&std),
        "mean {mean} std {std}"
    );
    let (lo, hi) = rec
        .heave_m
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &h| (a.min(h), b.max(h)));
    assert!(
        (-3.6..-3.0).contains(&lo) && (3.2..3.7).contains(&hi),
        "{lo} {hi}"
    );
}

#[test]
fn corrupt_nmea_lines_are_counted_not_used() {
    let text = "$PSXN,23,0.58,-1.09,218.83,0.78*1F\n$PSXN,23,0.58,-1.09,218.83,9.78*1F\n$PSXN,23,0.5\ngarbage\n$GPHDT,218.83,T*05\n";
    let rec = Recording::parse(
        text,
        RecordingFormat::NmeaPsxn23 {
            untimed_rate_hz: 1.0,
        },
        false,
        false,
        0.0,
    );
    assert_eq!(rec, Err(RecordingError::TooFewSamples(1)));
    let text = "$PSXN,23,0.58,-1.09,218.83,0.78*1F\n$PSXN,23,0.58,-1.09,218.83,9.78*1F\n$PSXN,23,0.50,0.19,218.65,0.76*3C\n";
    let rec = Recording::parse(
        text,
        RecordingFormat::NmeaPsxn23 {
            untimed_rate_hz: 2.0,
        },
        false,
        false,
        0.0,
    )
    .unwrap();
    assert_eq!(rec.skipped.bad_checksum, 1);
    assert_eq!(rec.t_s, vec![0.0, 0.5]);
    assert_eq!(rec.heave_m, vec![-0.78, -0.76]);
}

#[test]
fn csv_with_header_and_sign() {
    let text = "time_s,heave_m\n0,0.1\n1,0.2\nbad,line\n2,0.3\n";
    let rec = Recording::parse(text, RecordingFormat::Csv, true, false, 0.0).unwrap();
    assert_eq!(rec.heave_m, vec![-0.1, -0.2, -0.3]);
    assert_eq!(rec.skipped.malformed, 1);
}

#[test]
fn spline_interpolates_and_differentiates() {
    // Samples of sin at 1 Hz; the spline must give it back with its derivatives in the interior.
    let t: Vec<f64> = (0..200).map(f64::from).collect();
    let w = 2.0 * std::f64::consts::PI / 10.0;
    let y: Vec<f64> = t.iter().map(|t| (w * t).sin()).collect();
    let s = CubicSpline::new(t, y);
    let mut cur = 0;
    let mut worst = [0.0f64; 3];
    for k in 20_000..180_000 {
        let tt = k as f64 * 1e-3;
        let v = s.eval(tt, &mut cur);
        worst[0] = worst[0].max((v.pos_m - (w * tt).sin()).abs());
        worst[1] = worst[1].max((v.vel_m_s - w * (w * tt).cos()).abs());
        worst[2] = worst[2].max((v.acc_m_s2 + w * w * (w * tt).sin()).abs());
    }
    // Cubic-spline error bounds for knot spacing h = 1 s and |f⁗| = w⁴ (Hall & Meyer 1976):
    // 5/384 h⁴ |f⁗| for the value, 1/24 h³ |f⁗| for the slope, 3/8 h² |f⁗| for the curvature.
    let w4 = w.powi(4);
    assert!(worst[0] < 5.0 / 384.0 * w4, "{worst:?}");
    assert!(worst[1] < w4 / 24.0, "{worst:?}");
    assert!(worst[2] < 3.0 / 8.0 * w4, "{worst:?}");
    // The cursor also works backwards.
    let a = s.eval(50.25, &mut cur);
    assert!((a.pos_m - (w * 50.25).sin()).abs() < 2e-4);
}

#[test]
fn step_reaches_the_measurement_only() {
    let mut g = heave(
        HeaveSpec::Step {
            amplitude_m: 1.0,
            at_s: 1.0,
        },
        Scale::Factor(1.0),
        0.0,
        3.0,
    );
    let ticks: Vec<HeaveTick> = (0..3000).map(|_| g.next_tick()).collect();
    assert_eq!(ticks[999].measured.pos_m, 0.0);
    assert_eq!(ticks[1000].measured.pos_m, 1.0);
    assert!(ticks.iter().all(|t| t.load_acc_mid_m_s2 == 0.0));
}

#[test]
fn sine_mid_tick_acceleration() {
    let mut g = heave(
        HeaveSpec::Sine {
            amplitude_m: 0.5,
            period_s: 10.0,
        },
        Scale::Factor(1.0),
        0.0,
        20.0,
    );
    let w = 2.0 * std::f64::consts::PI / 10.0;
    for k in 0..20_000 {
        let tick = g.next_tick();
        let t = k as f64 * 1e-3;
        assert!((tick.measured.pos_m - 0.5 * (w * t).sin()).abs() < 1e-12);
        assert!((tick.load_acc_mid_m_s2 + 0.5 * w * w * (w * (t + 5e-4)).sin()).abs() < 1e-12);
    }
}

#[test]
fn jonswap_matches_its_hs_and_is_reproducible() {
    let spec = JonswapSpec::new(2.0, 8.0, 7);
    let mut g = heave(
        HeaveSpec::Jonswap(spec.clone()),
        Scale::Factor(1.0),
        0.0,
        1200.0,
    );
    let x: Vec<HeaveTick> = (0..1_200_000).map(|_| g.next_tick()).collect();
    let n = x.len() as f64;
    let m0 = x.iter().map(|t| t.measured.pos_m.powi(2)).sum::<f64>() / n;
    let hs = 4.0 * m0.sqrt();
    assert!((hs - 2.0).abs() < 0.25, "Hs {hs}");
    // Velocity is the derivative of position (finite difference), phasor recurrence included.
    for k in [1000usize, 500_000, 1_199_000] {
        let fd = (x[k + 1].measured.pos_m - x[k - 1].measured.pos_m) / 2e-3;
        assert!(
            (fd - x[k].measured.vel_m_s).abs() < 1e-5,
            "k {k}: {fd} vs {}",
            x[k].measured.vel_m_s
        );
        let fd = (x[k + 1].measured.vel_m_s - x[k - 1].measured.vel_m_s) / 2e-3;
        assert!((fd - x[k].measured.acc_m_s2).abs() < 1e-5);
    }
    // Same seed, same sea; another seed, another.
    let mut g2 = heave(
        HeaveSpec::Jonswap(spec.clone()),
        Scale::Factor(1.0),
        0.0,
        10.0,
    );
    assert_eq!(g2.next_tick(), x[0]);
    let mut g3 = heave(
        HeaveSpec::Jonswap(JonswapSpec { seed: 8, ..spec }),
        Scale::Factor(1.0),
        0.0,
        10.0,
    );
    assert_ne!(g3.next_tick(), x[0]);
}

#[test]
fn target_max_rescales_exactly_and_fade_starts_at_rest() {
    let spec = HeaveSpec::Jonswap(JonswapSpec::new(2.0, 8.0, 1));
    let mut g = heave(spec, Scale::TargetMax(0.374), 20.0, 300.0);
    let x: Vec<HeaveTick> = (0..300_000).map(|_| g.next_tick()).collect();
    let peak = x.iter().map(|t| t.measured.pos_m.abs()).fold(0.0, f64::max);
    assert!((peak - 0.374).abs() < 1e-12, "{peak}");
    assert_eq!(x[0].measured.pos_m, 0.0);
    assert_eq!(x[0].measured.vel_m_s, 0.0);
    assert!(x[0].measured.acc_m_s2.abs() < 1e-12);
}

#[test]
fn recording_must_cover_the_run() {
    let fmt = RecordingFormat::NmeaPsxn23 {
        untimed_rate_hz: 1.0,
    };
    let rec = Recording::parse(SEAPATH, fmt, false, true, 0.0).unwrap();
    let err = HeaveGenerator::new(&HeaveConfig {
        spec: HeaveSpec::Recorded(rec),
        scale: Scale::Factor(1.0),
        fade_in_s: 0.0,
        tick_s: 1e-3,
        duration_s: 800.0,
    })
    .unwrap_err();
    assert!(matches!(err, HeaveError::RecordingTooShort { .. }), "{err}");
}

/// A heave no vessel has is refused with its first time past free fall (issue 25, item 4): a
/// 1 m, 1 s sine (39.5 m/s² at its crests, past 9.81 first at t ≈ 0.041 s, where sin = 0.25),
/// and a recording with a 5 m spike; the paper's sine and the Seapath log are not.
#[test]
fn a_heave_no_vessel_has_is_refused_at_its_time() {
    let cfg = |spec| HeaveConfig {
        spec,
        scale: Scale::Factor(1.0),
        fade_in_s: 0.0,
        tick_s: 1e-3,
        duration_s: 20.0,
    };
    let wild = HeaveGenerator::new(&cfg(HeaveSpec::Sine {
        amplitude_m: 1.0,
        period_s: 1.0,
    }));
    let Err(HeaveError::Implausible { t_s, acc_m_s2 }) = wild else {
        panic!("{wild:?}")
    };
    let expect =
        (MAX_VESSEL_ACC_M_S2 / (std::f64::consts::TAU.powi(2))).asin() / std::f64::consts::TAU;
    assert!((t_s - expect).abs() <= 1.5e-3, "{t_s} against {expect}");
    assert!(acc_m_s2.abs() > MAX_VESSEL_ACC_M_S2);
    let t: Vec<f64> = (0..=210).map(|i| i as f64 * 0.1).collect();
    let mut h: Vec<f64> = t
        .iter()
        .map(|t| 0.5 * (std::f64::consts::TAU * t / 10.0).sin())
        .collect();
    h[120] = 5.0;
    let spike = HeaveGenerator::new(&cfg(HeaveSpec::Recorded(Recording {
        t_s: t,
        heave_m: h,
        skipped: recorded::Skipped::default(),
    })));
    let Err(HeaveError::Implausible { t_s, .. }) = spike else {
        panic!("{spike:?}")
    };
    // (The spline rings ahead of the spike: past g from 11.55 s.)
    assert!((11.0..12.1).contains(&t_s), "{t_s}");
    assert!(
        HeaveGenerator::new(&cfg(HeaveSpec::Sine {
            amplitude_m: 0.5,
            period_s: 10.0,
        }))
        .is_ok()
    );
    let fmt = RecordingFormat::NmeaPsxn23 {
        untimed_rate_hz: 1.0,
    };
    let rec = Recording::parse(SEAPATH, fmt, false, false, 0.0).unwrap();
    let d = rec.duration_s();
    assert!(
        HeaveGenerator::new(&HeaveConfig {
            duration_s: d - 1.0,
            ..cfg(HeaveSpec::Recorded(rec))
        })
        .is_ok()
    );
}
