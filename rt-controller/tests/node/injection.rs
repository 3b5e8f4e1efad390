//! Bad samples injected on the controller's input topics (heave, plant) over real iceoryx2
//! services: NaN, ±Inf, absurd values, stale and future time stamps. None reaches the valve: the
//! command stays finite and within ±I_max, each refusal is counted by kind in the telemetry, a
//! run of refused samples brings the safe state within the stale limit, and good samples end it.

use crate::common;

use ahc_ipc::send;
use ahc_msg::{HeaveSample, PlantSample, Plausible, Telemetry};
use rt_controller::{ControllerNode, TickTiming};

#[test]
fn bad_inputs_never_reach_the_valve_and_are_counted() {
    let (plant, adrc) = (common::plant(), common::controller("adrc"));
    let (rig, ports) = common::rig("inject");
    let common::Rig {
        group: _node,
        heave_pub,
        plant_pub,
        cmd_sub,
        tel_sub,
    } = rig;
    let p = plant.params();
    let i_max = p.i_max_a;
    let mut node = common::node(vec![adrc], &plant, ports).with_plausible(Plausible::for_plant(
        p.x_gmax_m,
        p.omega_max_rad_s(),
        i_max,
    ));
    let eq = plant.outputs(&plant.equilibrium());
    let good_heave = |k: u64, now: u64| HeaveSample {
        seq: k,
        t_ns: now,
        heave_m: 0.1 * (k as f64 * 1e-3).sin(),
        ..Default::default()
    };
    let good_plant = |k: u64, now: u64| PlantSample {
        seq: k,
        t_ns: now,
        piston_m: eq.piston_m,
        payout_m: 0.0,
        tension_n: eq.tension_n,
        ..Default::default()
    };
    let mut last_tel = Telemetry::default();
    let mut worst_valve: f64 = 0.0;
    let mut run = |node: &mut ControllerNode,
                   tel: &mut Telemetry,
                   k: u64,
                   h: HeaveSample,
                   pl: PlantSample| {
        send(&heave_pub, h);
        send(&plant_pub, pl);
        node.tick_realtime(
            k,
            TickTiming {
                wake_ns: ahc_rt::now_ns(),
                ..Default::default()
            },
        );
        while let Ok(Some(c)) = cmd_sub.receive() {
            assert!(c.valve_a.is_finite(), "tick {k}: valve {}", c.valve_a);
            worst_valve = worst_valve.max(c.valve_a.abs());
        }
        while let Ok(Some(t)) = tel_sub.receive() {
            *tel = *t;
        }
        node.safe_state()
    };
    let mut k = 0;
    for _ in 0..200 {
        let now = ahc_rt::now_ns();
        run(
            &mut node,
            &mut last_tel,
            k,
            good_heave(k, now),
            good_plant(k, now),
        );
        k += 1;
    }
    assert!(!node.safe_state());
    // Each injection lasts 10 ticks: past the 3-tick stale limit, so the safe state must come,
    // and the good samples after it must end it.
    type Inject = (&'static str, fn(&mut HeaveSample, &mut PlantSample, u64));
    let injections: [Inject; 12] = [
        ("heave NaN", |h, _, _| h.heave_m = f64::NAN),
        ("heave +Inf", |h, _, _| h.heave_rate_m_s = f64::INFINITY),
        ("heave -Inf", |h, _, _| h.heave_acc_m_s2 = f64::NEG_INFINITY),
        ("heave absurd", |h, _, _| h.heave_m = 1e4),
        ("heave stale stamp", |h, _, now| h.t_ns = now - 50_000_000),
        ("heave future stamp", |h, _, now| h.t_ns = now + 50_000_000),
        ("plant NaN", |_, p, _| p.piston_m = f64::NAN),
        ("plant +Inf", |_, p, _| p.winch_speed_rad_s = f64::INFINITY),
        ("plant -Inf", |_, p, _| p.payout_m = f64::NEG_INFINITY),
        ("plant absurd", |_, p, _| p.winch_speed_rad_s = 1e5),
        ("plant stale stamp", |_, p, now| p.t_ns = now - 50_000_000),
        ("plant future stamp", |_, p, now| p.t_ns = now + 50_000_000),
    ];
    for (what, inject) in injections {
        let before = last_tel;
        let mut safe_at = None;
        for i in 0..10 {
            let now = ahc_rt::now_ns();
            let (mut h, mut pl) = (good_heave(k, now), good_plant(k, now));
            inject(&mut h, &mut pl, now);
            let safe = run(&mut node, &mut last_tel, k, h, pl);
            if safe && safe_at.is_none() {
                safe_at = Some(i);
            }
            k += 1;
        }
        // Refused from the first tick: the last good sample is 1, 2, 3 ticks old: safe at age 3.
        assert_eq!(
            safe_at,
            Some(2),
            "{what}: safe state at injected tick {safe_at:?}"
        );
        let counted = |t: &Telemetry| (t.rejected_nonfinite, t.rejected_absurd, t.rejected_time);
        let (n0, a0, t0) = counted(&before);
        let (n1, a1, t1) = counted(&last_tel);
        let expected = match what {
            w if w.ends_with("NaN") || w.ends_with("Inf") => (n0 + 10, a0, t0),
            w if w.ends_with("absurd") => (n0, a0 + 10, t0),
            _ => (n0, a0, t0 + 10),
        };
        assert_eq!((n1, a1, t1), expected, "{what}: counts");
        for _ in 0..20 {
            let now = ahc_rt::now_ns();
            run(
                &mut node,
                &mut last_tel,
                k,
                good_heave(k, now),
                good_plant(k, now),
            );
            k += 1;
        }
        assert!(
            !node.safe_state(),
            "{what}: good samples must end the safe state"
        );
    }
    assert!(worst_valve <= i_max, "valve reached {worst_valve} A");
}
