use super::han::{fal, fhan, fsg, sign};
use super::*;
use proptest::prelude::*;

#[test]
fn sign_of_zero_is_zero() {
    assert_eq!(sign(0.0), 0.0);
    assert_eq!(sign(-0.0), 0.0);
    assert_eq!(sign(1e-300), 1.0);
    assert_eq!(sign(-1e-300), -1.0);
    assert_eq!(sign(f64::NAN), 0.0);
}

#[test]
fn fsg_edges() {
    let d = 0.5;
    assert_eq!(fsg(0.0, d), 1.0);
    assert_eq!(fsg(d, d), 0.5);
    assert_eq!(fsg(-d, d), 0.5);
    assert_eq!(fsg(0.49, d), 1.0);
    assert_eq!(fsg(0.51, d), 0.0);
    assert_eq!(fsg(1e300, d), 0.0);
    assert_eq!(fsg(1e-300, d), 1.0);
}

#[test]
fn fal_edges() {
    let (a, d) = (0.5, 0.01);
    assert_eq!(fal(0.0, a, d), 0.0);
    // Linear zone: slope δ^(α-1) = 10.
    assert!((fal(0.001, a, d) - 0.01).abs() < 1e-15);
    // Continuous at ±δ (both sides give δ^α).
    for e in [d, -d] {
        let expect = sign(e) * d.powf(a);
        assert!((fal(e, a, d) - expect).abs() < 1e-12);
        assert!((fal(e * (1.0 + 1e-9), a, d) - expect).abs() < 1e-9);
        assert!((fal(e * (1.0 - 1e-9), a, d) - expect).abs() < 1e-9);
    }
    // Outside: |e|^α sign(e); odd.
    assert!((fal(4.0, a, d) - 2.0).abs() < 1e-12);
    assert!((fal(-4.0, a, d) + 2.0).abs() < 1e-12);
    assert!((fal(1e300, a, d) - 1e150).abs() < 1e138);
    assert_eq!(fal(f64::INFINITY, a, d), f64::INFINITY);
    assert!(fal(1e-300, a, d) > 0.0);
}

#[test]
fn fhan_edges() {
    let (r, h) = (10.0, 0.01);
    let d = r * h * h;
    assert_eq!(fhan(0.0, 0.0, r, h), 0.0);
    // Far from the origin it is bang-bang: -r sign(x1).
    assert_eq!(fhan(1e6, 0.0, r, h), -r);
    assert_eq!(fhan(-1e6, 0.0, r, h), r);
    assert_eq!(fhan(1e308, 0.0, r, h), -r);
    assert_eq!(fhan(f64::MAX, f64::MAX, r, h), -r);
    // Tiny errors: linear, -x1 / h² (a = x1 inside the zone).
    let x = 1e-12;
    assert!((fhan(x, 0.0, r, h) + x / (h * h)).abs() < 1e-18);
    // Continuous across |y| = d and |a| = d.
    for x1 in [d, -d, 3.0 * d] {
        let (lo, mid, hi) = (
            fhan(x1 * (1.0 - 1e-9), 0.0, r, h),
            fhan(x1, 0.0, r, h),
            fhan(x1 * (1.0 + 1e-9), 0.0, r, h),
        );
        assert!(
            (lo - mid).abs() < 1e-6 * r && (hi - mid).abs() < 1e-6 * r,
            "{lo} {mid} {hi}"
        );
    }
}

/// `fhan` drives a double integrator to the origin in about the minimum time `2 sqrt(|x1| / r)`.
#[test]
fn fhan_is_time_optimal() {
    let (r, h) = (10.0, 0.001);
    let (mut x1, mut x2) = (1.0f64, 0.0f64);
    let mut t = 0.0;
    while (x1.abs() > 1e-6 || x2.abs() > 1e-6) && t < 10.0 {
        let u = fhan(x1, x2, r, h);
        x1 += h * x2;
        x2 += h * u;
        t += h;
    }
    let t_min = 2.0 * (1.0 / r).sqrt();
    assert!(t < t_min * 1.05, "took {t} s, minimum {t_min} s");
    assert!(x1.abs() <= 1e-6);
}

proptest! {
    #[test]
    fn precomputed_fal_matches_eq17(e in -1e6f64..1e6, alpha in prop::sample::select(vec![0.25, 0.5, 0.7]), delta in 1e-6f64..1.0) {
        let a = han::Fal::new(alpha, delta).eval(e);
        let b = fal(e, alpha, delta);
        prop_assert!((a - b).abs() <= 1e-12 * b.abs().max(1e-300), "{} vs {}", a, b);
    }

    #[test]
    fn fhan_is_finite_and_bounded(x1 in -1e12f64..1e12, x2 in -1e12f64..1e12, r in 1e-3f64..1e8, h in 1e-5f64..1.0) {
        let f = fhan(x1, x2, r, h);
        prop_assert!(f.is_finite());
        prop_assert!(f.abs() <= r * (1.0 + 1e-9), "{} > {}", f, r);
    }

    #[test]
    fn fal_is_odd_and_monotone(e in -1e6f64..1e6, alpha in 0.05f64..1.0, delta in 1e-6f64..1.0) {
        prop_assert_eq!(fal(-e, alpha, delta), -fal(e, alpha, delta));
        prop_assert!(fal(e * 1.5, alpha, delta).abs() >= fal(e, alpha, delta).abs());
    }
}

/// The tuned ADRC of the project (Han form), outer/middle/inner, as in `config/controllers/adrc.toml`.
pub(crate) fn tuned() -> Cascade<AdrcConfig> {
    let l = |beta: (f64, f64, f64), b0, delta, h1, nlsef_r, td_r, limit| AdrcConfig {
        h: 1e-3,
        td_r,
        td_h0: 1e-3,
        beta01: beta.0,
        beta02: beta.1,
        beta03: beta.2,
        alpha1: 0.5,
        alpha2: 0.25,
        delta,
        b0,
        nlsef_r,
        h1,
        c: 1.0,
        limit,
        compensation: Compensation::Han,
        shaping: Shaping::NONE,
    };
    Cascade {
        outer: l(
            (210.0, 805.152, 4396.78),
            0.3,
            0.003,
            0.2,
            30.0,
            10.0,
            69.534,
        ),
        middle: l(
            (480.0, 54305.8, 2.4355e6),
            1.6e7,
            0.5,
            0.125,
            1e3,
            3e3,
            0.01,
        ),
        inner: l(
            (900.0, 2700.0, 27000.0),
            1e4,
            1e-4,
            1.0 / 60.0,
            100.0,
            1e3,
            0.01,
        ),
    }
}

#[test]
fn bandwidth_gains_reproduce_the_tuned_table() {
    // Inner loop: ω = 300 rad/s with the fal slope corrected.
    let (b1, b2, b3) = bandwidth_gains(300.0, 1e-4, 0.5, 0.25, true);
    assert!((b1 - 900.0).abs() < 1e-9 && (b2 - 2700.0).abs() < 1e-6 && (b3 - 27000.0).abs() < 1e-4);
    let (b1, b2, b3) = bandwidth_gains(70.0, 0.003, 0.5, 0.25, true);
    assert!(
        (b1 - 210.0).abs() < 1e-9 && (b2 - 805.152).abs() < 1e-3 && (b3 - 4396.78).abs() < 1e-2
    );
    // Uncorrected: eq. 18 as printed.
    assert_eq!(
        bandwidth_gains(10.0, 0.1, 0.5, 0.25, false),
        (30.0, 300.0, 1000.0)
    );
}

#[test]
fn tuned_eso_is_stable_with_triple_pole() {
    let c = tuned();
    // A triple pole at 1 - hω: inner ω = 300 → 0.7.
    let rho = c.inner.eso_spectral_radius();
    assert!((rho - 0.7).abs() < 1e-3, "{rho}");
    assert!(c.middle.eso_spectral_radius() < 1.0);
    assert!(c.outer.eso_spectral_radius() < 1.0);
    assert!(Controller::adrc(&c, StabilityPolicy::Refuse).is_ok());
}

#[test]
fn paper_table3_eso_is_unstable() {
    // Table 3 with the values it does not give set to the tuned ones (δ, h0, h1, c).
    let mut c = tuned();
    let set = |l: &mut AdrcConfig, td_r, nlsef_r, b: (f64, f64, f64), b0| {
        l.td_r = td_r;
        l.nlsef_r = nlsef_r;
        (l.beta01, l.beta02, l.beta03) = b;
        l.b0 = b0;
    };
    set(&mut c.inner, 1e7, 5e7, (1e4, 1e7, 1e8 / 3.0), 1e6);
    set(&mut c.middle, 900.0, 1e5, (1e4, 3.75e7, 6.25e10), 780.0);
    set(&mut c.outer, 900.0, 4.5e5, (1e4, 3.75e7, 6.25e10), 7500.0);
    for l in c.as_array() {
        assert!(l.eso_spectral_radius() > 4.0, "{}", l.eso_spectral_radius());
    }
    let err = Controller::adrc(&c, StabilityPolicy::Refuse).unwrap_err();
    assert!(
        matches!(
            err,
            ControlError::EsoUnstable {
                loop_name: "outer",
                ..
            }
        ),
        "{err}"
    );
    assert!(err.to_string().contains("spectral radius"));
    assert!(Controller::adrc(&c, StabilityPolicy::Allow).is_ok());
}

#[test]
fn validation_names_loop_and_field() {
    let mut c = tuned();
    c.middle.b0 = f64::NAN;
    let err = Controller::adrc(&c, StabilityPolicy::Refuse).unwrap_err();
    assert_eq!(err.to_string(), "middle.b0: must be a finite number");
    let mut c = tuned();
    c.inner.limit = -1.0;
    let err = Controller::adrc(&c, StabilityPolicy::Refuse).unwrap_err();
    assert_eq!(err.to_string(), "inner.limit: must be > 0 (got -1)");
    let mut c = tuned();
    c.inner.h = 2e-3;
    assert!(matches!(
        Controller::adrc(&c, StabilityPolicy::Refuse),
        Err(ControlError::PeriodMismatch {
            loop_name: "inner",
            ..
        })
    ));
}

fn pid(kp: f64, ki: f64, limit: f64) -> PidConfig {
    PidConfig {
        h: 1e-3,
        kp,
        ki,
        kd: 0.0,
        tf: 0.01,
        limit,
        shaping: Shaping::NONE,
    }
}

#[test]
fn pid_anti_windup_stops_integrating_in_saturation() {
    let p = Pid::new(pid(1.0, 10.0, 1.0)).unwrap();
    let mut st = PidState::default();
    for _ in 0..10_000 {
        assert_eq!(p.process(&mut st, Reference::at(5.0), 0.0), 1.0);
    }
    // The integrator has not run away: once the error reverses the output leaves saturation at once.
    assert!(st.integral < 0.01, "{}", st.integral);
    assert!(p.process(&mut st, Reference::at(-0.5), 0.0) < 0.0);
}

#[test]
fn pid_negative_gain_is_refused() {
    assert_eq!(
        Pid::new(pid(-1.0, 0.0, 1.0)),
        Err(ParamError::Negative("kp", -1.0))
    );
}

/// Priming at a resting operating point makes the first tick output the value being held. (With a
/// moving reference the TD, which assumes a constant reference, starts a transient of its own; the
/// closed-loop bump of a swap is measured where swaps are made.)
#[test]
fn prime_continues_from_the_held_output() {
    let p = Prime {
        r: 0.003,
        r_dot: 0.0,
        r_ddot: 0.0,
        y: 0.003,
        y_dot: 0.0,
        u: 0.004,
    };
    let c = tuned();
    let adrc = Adrc::new(c.inner).unwrap();
    let mut st = AdrcState::default();
    adrc.prime(&mut st, &p);
    let u = adrc.process(&mut st, Reference::at(p.r), p.y);
    assert!((u - p.u).abs() < 1e-12, "adrc {u}");
    let pid_loop = Pid::new(pid(5.0, 3.0, 0.01)).unwrap();
    let mut st = PidState::default();
    pid_loop.prime(&mut st, &p);
    let u = pid_loop.process(&mut st, Reference::at(p.r), p.y);
    assert!((u - p.u).abs() < 1e-12, "pid {u}");
}

#[test]
fn last_output_is_what_was_primed() {
    let c = Controller::adrc(&tuned(), StabilityPolicy::Refuse).unwrap();
    let mut st = ControllerState::default();
    let op = OperatingPoint {
        outputs: ControlOutputs {
            valve_a: 0.001,
            winch_speed_ref_rad_s: -3.0,
            piston_ref_m: 0.006,
        },
        ..Default::default()
    };
    c.prime(&mut st, &op);
    assert_eq!(c.last_output(&st), op.outputs);
}

#[test]
fn retune_validates_like_a_file() {
    let c = Controller::adrc(&tuned(), StabilityPolicy::Refuse).unwrap();
    let t = c.with_param("outer.h1", 0.15).unwrap();
    let Controller::Adrc(a) = &t else { panic!() };
    assert_eq!(a.outer.config().h1, 0.15);
    assert_eq!(
        c.with_param("inner.b0", f64::NAN).unwrap_err().to_string(),
        "inner.b0: must be a finite number"
    );
    assert!(
        c.with_param("middle.limit", -1.0)
            .unwrap_err()
            .to_string()
            .contains("middle.limit: must be > 0")
    );
    let e = c
        .with_param("inner.eso_bandwidth", 3000.0)
        .unwrap_err()
        .to_string();
    assert!(e.contains("inner: the discrete ESO is unstable"), "{e}");
    assert!(
        c.with_param("inner.kp", 1.0)
            .unwrap_err()
            .to_string()
            .contains("not a parameter of a adrc loop")
    );
    assert!(matches!(
        c.with_param("top.h1", 1.0),
        Err(RetuneError::Path(_))
    ));
    let p = Controller::pid(&Cascade {
        outer: pid(700.0, 0.0, 69.5),
        middle: pid(1e-4, 5e-4, 0.01),
        inner: pid(5.0, 0.0, 0.01),
    })
    .unwrap();
    assert!(p.with_param("outer.ki", 800.0).is_ok());
    assert!(
        p.with_param("outer.ki", -1.0)
            .unwrap_err()
            .to_string()
            .contains("outer.ki: must be >= 0")
    );
}

/// A TD primed on a moving reference stays undisturbed: eq. 13 gives (almost) zero at the lag
/// the prime puts it at.
#[test]
fn td_primed_on_a_moving_reference_does_not_brake() {
    let c = tuned();
    let a = Adrc::new(c.outer).unwrap();
    let mut st = AdrcState::default();
    let v = 0.314;
    a.prime(
        &mut st,
        &Prime {
            r: 0.2,
            r_dot: v,
            r_ddot: 0.0,
            y: 0.2,
            y_dot: v,
            u: 10.0,
        },
    );
    let fh = fhan(st.r1 - 0.2, st.r2, c.outer.td_r, c.outer.td_h0);
    assert!(fh.abs() < 1e-6 * c.outer.td_r, "fhan {fh}");
}
