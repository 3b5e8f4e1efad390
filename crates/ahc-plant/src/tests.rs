use super::*;

fn plant() -> Plant {
    Plant::new(PlantParams::table2()).expect("Table 2 is valid")
}

#[test]
fn derived_checks_of_table2() {
    let p = plant();
    assert!(
        (p.max_rope_speed_m_s() - 0.500).abs() < 0.0005,
        "{}",
        p.max_rope_speed_m_s()
    );
    assert!(
        (p.max_pull_n() - 15_920.0).abs() < 5.0,
        "{}",
        p.max_pull_n()
    );
    let eq = p.equilibrium();
    assert!(
        (eq.x_g - 6.16e-3).abs() < 0.005e-3,
        "static piston {}",
        eq.x_g
    );
    assert!((p.piston_hydraulic_mode_rad_s() - 1479.0).abs() < 1.0);
    assert!((p.params().omega_max_rad_s() - 69.534).abs() < 0.001);
}

#[test]
fn equilibrium_is_static() {
    let p = plant();
    let eq = p.equilibrium();
    let u = PlantInput {
        valve_a: p.equilibrium_current_a(),
        ..Default::default()
    };
    let d = p.derivative(&eq, &u);
    assert!((p.tension(&eq) - 1000.0 * 9.81).abs() < 1e-9);
    assert!(d.v_g.abs() < 1e-9, "piston accel {}", d.v_g);
    assert!(d.p.abs() < 1e-3, "pressure rate {}", d.p);
    assert!(d.omega.abs() < 1e-9, "shaft accel {}", d.omega);
    assert!(d.s_dot.abs() < 1e-12, "load accel {}", d.s_dot);
    // And it stays there for a second of simulation.
    let mut x = eq;
    for _ in 0..1000 {
        p.step(&mut x, &u, 1e-3, 10);
    }
    assert!((x.x_g - eq.x_g).abs() < 1e-12 && (x.s - eq.s).abs() < 1e-12 && x.omega.abs() < 1e-12);
}

#[test]
fn second_order_valve_equilibrium_is_static() {
    let mut params = PlantParams::table2();
    params.valve = ValveModel::SecondOrder {
        omega_n: 628.3,
        zeta: 0.7,
    };
    let p = Plant::new(params).unwrap();
    let eq = p.equilibrium();
    let u = PlantInput {
        valve_a: p.equilibrium_current_a(),
        ..Default::default()
    };
    let d = p.derivative(&eq, &u);
    assert!(d.q_v_dot.abs() < 1e-18 && d.p.abs() < 1e-3);
}

/// A small valve-current bump from the equilibrium, kept clear of the displacement clamp and of a
/// slack rope so that the right-hand side is smooth.
fn bump_run(substeps: u32) -> PlantState {
    let p = plant();
    let mut x = p.equilibrium();
    let u = PlantInput {
        valve_a: p.equilibrium_current_a() + 1e-4,
        ..Default::default()
    };
    for _ in 0..100 {
        p.step(&mut x, &u, 1e-3, substeps);
    }
    x
}

#[test]
fn rk4_converges_at_fourth_order() {
    let reference = bump_run(1280);
    let err = |x: PlantState| {
        // Errors in the states scaled to their magnitudes in this run.
        ((x.x_g - reference.x_g) / 1e-3).abs()
            + ((x.p - reference.p) / 1e5).abs()
            + ((x.omega - reference.omega) / 1.0).abs()
            + ((x.s - reference.s) / 1e-2).abs()
    };
    // Substeps of 1, 0.5 and 0.25 ms. From 8 substeps a tick (0.125 ms) on, the error of this run is
    // at the rounding floor (~1e-10 in these units; measured), so finer steps cannot show the order:
    // the project default of 10 substeps is already there.
    let (e1, e2, e4) = (err(bump_run(1)), err(bump_run(2)), err(bump_run(4)));
    let (r1, r2) = (e1 / e2, e2 / e4);
    assert!((14.0..18.0).contains(&r1), "ratio {r1} ({e1:e} / {e2:e})");
    assert!((14.0..18.0).contains(&r2), "ratio {r2} ({e2:e} / {e4:e})");
    assert!(err(bump_run(10)) < 1e-9);
}

#[test]
fn energy_is_conserved_in_the_bookkeeping() {
    let p = plant();
    let mut x = p.equilibrium();
    let e0 = p.mechanical_energy_j(&x);
    // Haul in for half a second, then pay out: the unit works as a motor, then as a pump.
    let i_eq = p.equilibrium_current_a();
    for k in 0..2000 {
        let valve_a = if k < 300 { i_eq + 2e-4 } else { i_eq - 2e-4 };
        let u = PlantInput {
            valve_a,
            ..Default::default()
        };
        p.step(&mut x, &u, 1e-3, 10);
    }
    assert!(x.e_motor_j > 10.0, "motor energy {}", x.e_motor_j);
    assert!(x.e_pump_j > 10.0, "pump energy {}", x.e_pump_j);
    let hydraulic = x.e_motor_j - x.e_pump_j;
    let mechanical = p.mechanical_energy_j(&x) - e0 + x.e_diss_j;
    let scale = x.e_motor_j + x.e_pump_j;
    assert!(
        (hydraulic - mechanical).abs() < 1e-6 * scale,
        "hydraulic {hydraulic} J, mechanical + losses {mechanical} J"
    );
}

#[test]
fn validation_names_the_field() {
    let mut params = PlantParams::table2();
    params.m_eq_kg = -1.0;
    assert_eq!(
        params.validate(),
        Err(PlantError::NotPositive("m_eq", -1.0))
    );
    let mut params = PlantParams::table2();
    params.beta_e_pa = f64::NAN;
    assert_eq!(params.validate(), Err(PlantError::NonFinite("beta_e")));
    let mut params = PlantParams::table2();
    params.m_eq_kg = 2000.0;
    assert!(matches!(
        params.validate(),
        Err(PlantError::LoadTooHeavy { .. })
    ));
}

#[test]
fn brake_holds_the_drum() {
    let p = plant();
    let mut x = p.equilibrium();
    x.omega = 5.0;
    let u = PlantInput {
        valve_a: 0.01,
        heave_acc_m_s2: 0.0,
        heave_vel_m_s: 0.0,
        heave_m: 0.0,
        brake: true,
    };
    // Not before the brake's delay...
    for _ in 0..100 {
        p.step(&mut x, &u, 1e-3, 10);
    }
    assert!(x.omega != 0.0, "gripped before its delay");
    // ...then it stops the drum and holds it, the valve fully open against it.
    for _ in 0..400 {
        p.step(&mut x, &u, 1e-3, 10);
    }
    let theta0 = x.theta;
    for _ in 0..500 {
        p.step(&mut x, &u, 1e-3, 10);
    }
    assert_eq!(x.omega, 0.0);
    assert_eq!(x.theta, theta0);
}

/// Issue 12: a brake at full speed paying out does not stop the drum in one step. After its delay
/// it decelerates the drum and the load through the rope, slipping while the rope pulls harder
/// than it holds; the rope's tension peak stays below what an instant stop would give
/// (m g + v √(k m)) and near what the brake holds (T_b / rope ratio). The figures are printed.
#[test]
fn a_brake_at_full_speed_decelerates_through_the_rope() {
    let p = plant();
    let prm = p.params().clone();
    let mut x = p.equilibrium();
    let v = p.max_rope_speed_m_s();
    // Paying out (drum turning negative, load moving down) at full speed, rope at its static stretch.
    x.omega = -prm.omega_max_rad_s();
    x.s_dot = v;
    let u = PlantInput {
        valve_a: 0.0,
        heave_acc_m_s2: 0.0,
        heave_vel_m_s: 0.0,
        heave_m: 0.0,
        brake: true,
    };
    let (mut peak, mut stopped_at) = (0.0f64, None);
    for k in 0..2000 {
        p.step(&mut x, &u, 1e-3, 10);
        peak = peak.max(p.tension(&x));
        if stopped_at.is_none() && x.omega == 0.0 {
            stopped_at = Some(k + 1);
        }
    }
    let stopped = stopped_at.expect("the drum never stopped") as f64 * 1e-3;
    let mg = prm.m_eq_kg * prm.g_m_s2;
    let instant = mg + v * (prm.k_l_n_per_m * prm.m_eq_kg).sqrt();
    let holds = prm.brake_torque_nm / p.rope_ratio();
    eprintln!(
        "brake at full speed: drum stopped {:.0} ms after the request ({:.0} ms delay); rope tension peak {:.1} kN (static {:.1} kN, instant stop {:.1} kN, brake slips above {:.1} kN)",
        1e3 * stopped,
        1e3 * prm.brake_delay_s,
        peak / 1e3,
        mg / 1e3,
        instant / 1e3,
        holds / 1e3
    );
    assert!(
        stopped > prm.brake_delay_s + 0.002,
        "stopped in {stopped} s"
    );
    assert!(peak < instant && peak > mg, "peak {peak} N");
    assert!(
        peak < 1.3 * holds,
        "peak {peak} N, the brake holds {holds} N"
    );
    assert_eq!(x.omega, 0.0);
}

/// The state built from a sensor view reads that view again (the equilibrium's exactly, and a
/// state moving mid-run to rounding), and is at the equilibrium when the view is.
#[test]
fn state_from_outputs_reads_its_outputs() {
    let p = plant();
    let eq = p.equilibrium();
    assert_eq!(p.state_from_outputs(&p.outputs(&eq)), eq);
    let mut x = eq;
    let u = PlantInput {
        valve_a: 0.02,
        heave_acc_m_s2: 0.3,
        heave_vel_m_s: 0.0,
        heave_m: 0.0,
        brake: false,
    };
    for _ in 0..300 {
        p.step(&mut x, &u, 1e-3, 10);
    }
    let (y, z) = (
        p.outputs(&x),
        p.outputs(&p.state_from_outputs(&p.outputs(&x))),
    );
    assert!(y.winch_speed_rad_s.abs() > 1.0, "moving: {y:?}");
    for (a, b) in [
        (y.piston_m, z.piston_m),
        (y.winch_speed_rad_s, z.winch_speed_rad_s),
        (y.payout_m, z.payout_m),
        (y.pressure_pa, z.pressure_pa),
        (y.tension_n, z.tension_n),
    ] {
        assert!(
            (a - b).abs() <= 1e-9 * a.abs().max(1.0),
            "{y:?} against {z:?}"
        );
    }
}

/// Issue 30: the rope and the load at depth.
mod subsea {
    use crate::{Plant, PlantInput, PlantParams, Rope, Subsea, Water};

    fn deep(length_m: f64) -> Plant {
        let mut p = PlantParams::table2();
        p.rope_length_m = length_m;
        p.subsea = Subsea {
            rope: Some(Rope {
                ea_n: 1e7,
                damping_ratio: 0.05,
                mass_kg_per_m: 1.07,
                weight_n_per_m: 9.1,
                on_drum_m: 1200.0,
            }),
            water: Some(Water {
                rho_kg_m3: 1025.0,
                volume_m3: 0.127,
                added_mass_coeff: 0.69,
                drag_coeff: 1.05,
                area_m2: 0.253,
            }),
            seabed: None,
        };
        Plant::new(p).unwrap()
    }

    /// At its equilibrium at any depth the winch holds still: the rope's weight at the drum,
    /// the block's weight in water on the spring.
    #[test]
    fn the_equilibrium_at_depth_holds_still() {
        for l in [10.0, 100.0, 600.0] {
            let plant = deep(l);
            let mut x = plant.equilibrium();
            let x0 = x;
            let u = PlantInput {
                valve_a: plant.equilibrium_current_a(),
                ..PlantInput::default()
            };
            for _ in 0..1000 {
                plant.step(&mut x, &u, 1e-3, 10);
            }
            assert!(
                (x.s - x0.s).abs() < 1e-9 && x.omega.abs() < 1e-9,
                "{l} m: {x:?}"
            );
            let w = (1000.0 - 1025.0 * 0.127) * 9.81;
            let t = plant.outputs(&x).tension_n;
            assert!((t - w - 9.1 * l).abs() < 1e-6, "{l} m: {t} N");
        }
    }

    /// The rope-load mode falls as √(EA / (L M)): the drum held, the load released 10 mm off
    /// its rest rings at that frequency (zero crossings over 20 s): 30.2 rad/s at 10 m, 9.5 at
    /// 100 m, 3.8 at 600 m (the wave band is 0.5-1.5 rad/s).
    #[test]
    fn the_rope_mode_falls_with_the_length_out() {
        for l in [10.0, 100.0, 600.0] {
            // (Undamped, so that it rings the whole 20 s.)
            let mut plant_p = deep(l).params().clone();
            if let (Some(r), Some(w)) = (&mut plant_p.subsea.rope, &mut plant_p.subsea.water) {
                r.damping_ratio = 0.0;
                w.drag_coeff = 0.0;
            }
            plant_p.brake_delay_s = 0.0;
            plant_p.brake_torque_nm = 1e9;
            let plant = Plant::new(plant_p).unwrap();
            let mut x = plant.equilibrium();
            x.s += 0.01;
            let rest = plant.equilibrium().s;
            let u = PlantInput {
                brake: true,
                ..PlantInput::default()
            };
            let (mut crossings, mut above, mut first, mut last) = (0, true, 0.0, 0.0);
            for k in 0..20_000 {
                plant.step(&mut x, &u, 1e-3, 10);
                if (x.s > rest) != above {
                    above = !above;
                    crossings += 1;
                    last = k as f64 * 1e-3;
                    if crossings == 1 {
                        first = last;
                    }
                }
            }
            let m = 1000.0 + 0.69 * 1025.0 * 0.127 + 1.07 * l / 3.0;
            let expected = (1e7 / l / m).sqrt();
            let measured = std::f64::consts::PI * f64::from(crossings - 1) / (last - first);
            assert!(
                (measured / expected - 1.0).abs() < 0.02,
                "{l} m: {measured:.3} rad/s, expected {expected:.3}"
            );
        }
    }

    /// 1 000 m of this steel rope weighs 9.1 kN in water: with the block's 8.5 kN the static pull
    /// is past the 15.9 kN the winch holds at full displacement, and the plant is refused.
    #[test]
    fn a_depth_the_winch_cannot_hold_is_refused() {
        let mut p = deep(10.0).params().clone();
        p.rope_length_m = 1000.0;
        let e = Plant::new(p).unwrap_err();
        assert!(matches!(e, crate::PlantError::LoadTooHeavy { .. }), "{e}");
    }

    /// S4: the drum held, the ship at rest, a seabed 0.2 m under the load at rest: the drum
    /// paid out 0.5 m lets the load down on it, where it rests with the soil carrying what the
    /// rope no longer does (its penetration `F_c / k_c`), still; a seabed in air, or above the
    /// rope out at the start, is refused.
    #[test]
    fn a_load_let_down_on_the_seabed_rests_on_it() {
        let mut p = deep(10.0).params().clone();
        let rest_s = Plant::new(p.clone()).unwrap().equilibrium().s;
        p.subsea.seabed = Some(crate::Seabed {
            depth_m: rest_s + 0.2,
            stiffness_n_per_m: 4.5e6,
            damping_n_s_per_m: 3.2e4,
        });
        p.brake_delay_s = 0.0;
        p.brake_torque_nm = 1e9;
        let plant = Plant::new(p.clone()).unwrap();
        let mut x = plant.equilibrium();
        // 0.5 m more rope out, the drum held there.
        x.theta -= 0.5 / plant.rope_ratio();
        let u = PlantInput {
            brake: true,
            ..PlantInput::default()
        };
        for _ in 0..5_000 {
            plant.step(&mut x, &u, 1e-3, 10);
        }
        let contact = plant.seabed_n(&x, 0.0, 0.0);
        let y = plant.outputs(&x);
        let w = (1000.0 - 1025.0 * 0.127) * 9.81;
        let rope_w = 9.1 * plant.rope_length_m(&x);
        assert!(x.s_dot.abs() < 1e-6, "{x:?}");
        assert!(contact > 0.0 && y.tension_n < w + rope_w, "{contact} {y:?}");
        assert!(
            (contact + (y.tension_n - rope_w) - w).abs() < 1.0,
            "the soil's {contact:.1} N and the rope's {:.1} N against the weight {w:.1} N",
            y.tension_n - rope_w
        );
        let pen = x.s - (rest_s + 0.2);
        assert!((pen - contact / 4.5e6).abs() < 1e-6, "{pen}");
        // The heave's position moves the seabed under the sheave: 0.1 m up lifts it off.
        assert_eq!(plant.seabed_n(&x, 0.1, 0.0), 0.0);
        let mut air = p.clone();
        air.subsea.water = None;
        assert!(matches!(
            Plant::new(air).unwrap_err(),
            crate::PlantError::Seabed {
                in_water: false,
                ..
            }
        ));
        let mut above = p;
        above.subsea.seabed.as_mut().unwrap().depth_m = 9.0;
        assert_eq!(Plant::new(above).unwrap_err().field(), "seabed.depth");
    }
}
