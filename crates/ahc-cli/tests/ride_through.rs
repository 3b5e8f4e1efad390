//! The controller task through gaps (issue 12): its set-point buffer is exactly what it would
//! publish without inputs, and a drive playing it rides through a stall of the controller
//! better than one holding the last command; the accounts name what happened.

use ahc_config::{ConfigDir, load_controller, load_plant, load_scenario};
use ahc_control::StabilityPolicy;
use ahc_heave::HeaveGenerator;
use ahc_plant::{Plant, PlantInput, PlantState};
use ahc_task::fault::{Fault, FaultKind};
use ahc_task::{
    Command, ControllerTask, HeaveIn, Input, PLAN_TICKS, PlantIn, SafeCause, SetPoint, TICK_S,
    TaskConfig, equilibrium_operating_point,
};

fn cfg() -> ConfigDir {
    ConfigDir::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../config"))
}

/// The sea scenario's plant, heave and the shipped ADRC in a task with the default ride-through.
fn setup() -> (Plant, HeaveGenerator, ControllerTask) {
    let c = cfg();
    let plant = load_plant(&c.plant_file()).unwrap();
    let sc = load_scenario(&c.resolve("scenarios", "sea").unwrap(), TICK_S).unwrap();
    let heave = HeaveGenerator::new(&sc.heave).unwrap();
    (plant.clone(), heave, task(&plant))
}

fn task(plant: &Plant) -> ControllerTask {
    let ctl = load_controller(
        &cfg().resolve("controllers", "adrc").unwrap(),
        StabilityPolicy::Refuse,
    )
    .unwrap()
    .controller;
    ControllerTask::new(
        vec![ctl],
        &equilibrium_operating_point(plant),
        task_config(plant),
        vec![],
    )
}

/// The group's defaults: staleness and ride-through.
fn task_config(plant: &Plant) -> TaskConfig {
    TaskConfig::for_plant(plant, ahc_task::DEFAULT_STALE_TICKS)
        .with_ride_through(ahc_task::DEFAULT_RIDE_THROUGH_TICKS)
}

fn heave_in(k: u64, h: &ahc_heave::Motion) -> Input<HeaveIn> {
    Input::Admitted(HeaveIn {
        seq: k,
        heave: ahc_task::Motion {
            pos_m: h.pos_m,
            vel_m_s: h.vel_m_s,
            acc_m_s2: h.acc_m_s2,
        },
        ..Default::default()
    })
}

fn plant_in(k: u64, plant: &Plant, x: &PlantState) -> Input<PlantIn> {
    Input::Admitted(PlantIn::sensed(k, &plant.outputs(x)))
}

fn step(plant: &Plant, x: &mut PlantState, valve_a: f64, acc: f64) {
    step_braked(plant, x, valve_a, acc, false);
}

fn step_braked(plant: &Plant, x: &mut PlantState, valve_a: f64, acc: f64, brake: bool) {
    let u = PlantInput {
        valve_a,
        heave_acc_m_s2: acc,
        heave_vel_m_s: 0.0,
        heave_m: 0.0,
        brake,
    };
    plant.step(x, &u, TICK_S, 10);
}

/// Two twin tasks in closed loop on the sea: fresh inputs up to `fresh_until`, then the heave
/// missing for `heave_stops` ticks with the plant still fresh. Then one twin's plan is compared
/// with what the other publishes when both its inputs stop.
fn plan_against_twin(fresh_until: u64, heave_stops: u64) {
    let (plant, mut heave, mut a) = setup();
    let mut b = task(&plant);
    let mut x = plant.equilibrium();
    let last = fresh_until + heave_stops - 1;
    let mut published = None;
    for k in 0..=last {
        let t = heave.next_tick();
        let h = if k < fresh_until {
            heave_in(k, &t.measured)
        } else {
            Input::Missing
        };
        let p = plant_in(k, &plant, &x);
        let ca = a.tick(k, h, p);
        assert_eq!(ca.valve_a.to_bits(), b.tick(k, h, p).valve_a.to_bits());
        step(&plant, &mut x, ca.valve_a, t.load_acc_mid_m_s2);
        published = Some(ca);
    }
    let c = published.expect("ticks ran");
    let plan = a.plan(&c);
    for j in 0..PLAN_TICKS {
        let k = last + 1 + j as u64;
        let twin = b.tick(k, Input::Missing, Input::Missing);
        // The current the drive plays, and the set-points the record shows, are the twin's.
        let planned = plan.outputs_at(&c, k);
        assert_eq!(
            twin.valve_a.to_bits(),
            planned.valve_a.to_bits(),
            "tick {k}"
        );
        assert_eq!(
            twin.winch_speed_ref_rad_s.to_bits(),
            planned.winch_speed_ref_rad_s.to_bits(),
            "tick {k}"
        );
        assert_eq!(
            twin.piston_ref_m.to_bits(),
            planned.piston_ref_m.to_bits(),
            "tick {k}"
        );
    }
    // (The plan moved: it is not the last command repeated.)
    let v = plan.valve_a;
    assert!(v.iter().any(|x| (x - v[0]).abs() > 1e-7), "{v:?}");
    let w = plan.winch_speed_ref_rad_s;
    assert!(w.iter().any(|x| (x - w[0]).abs() > 1e-9), "{w:?}");
}

#[test]
fn the_plan_is_what_the_task_publishes_when_its_inputs_stop() {
    plan_against_twin(20_000, 1);
    // The heave already 8 ticks old: the plan runs into the ride-through and ramps to neutral.
    plan_against_twin(20_000, 8);
}

/// How the drive bridges ticks without a command.
#[derive(Clone, Copy, PartialEq, Debug)]
enum Drive {
    /// Holds the last command's current.
    Hold,
    /// Plays the last command's set-point buffer, then holds its last entry.
    Plan,
}

/// 120 s of the sea with the controller stalled for `stall` ticks every 500 (it is not run, as
/// after a late wake-up; the drive bridges): the RMS and peak of the load's motion, m, from 20 s.
fn stalled_sea(stall: u64, drive: Drive) -> (f64, f64) {
    let (plant, mut heave, mut a) = setup();
    let rule = ahc_task::Drive::new(&task_config(&plant), plant.equilibrium_current_a());
    let mut ds = rule.state();
    let mut x = plant.equilibrium();
    let mut last_valve = 0.0;
    let mut motion = LoadMotion::new(&plant, &x, 20.0);
    for k in 0..120_000u64 {
        let t = heave.next_tick();
        let stalled = stall > 0 && k % 500 >= 500 - stall;
        let fresh = (!stalled).then(|| {
            let c = a.tick(k, heave_in(k, &t.measured), plant_in(k, &plant, &x));
            set_point(&c, a.plan(&c))
        });
        // The drive's own sensors, as plant-process has them.
        let sensed = plant_in(k, &plant, &x).admitted();
        let applied = rule.tick(&mut ds, k, fresh, sensed.as_ref());
        let valve = match (drive, fresh) {
            (Drive::Hold, None) => last_valve,
            _ => applied.valve_a,
        };
        last_valve = valve;
        step(&plant, &mut x, valve, t.load_acc_mid_m_s2);
        motion.add(&plant, &x, &t);
    }
    let counters = a.counters();
    assert_eq!(
        counters.accounts.safe_episodes,
        [0; ahc_task::SafeCause::COUNT]
    );
    (motion.rms(), motion.peak)
}

/// The command as the drive keeps it, with the task's plan.
fn set_point(c: &Command, plan: ahc_task::Plan) -> SetPoint {
    SetPoint {
        seq: c.seq,
        valve_a: c.valve_a,
        plan_valve_a: plan.valve_a,
        brake_request: c.brake_request,
    }
}

/// The load's motion in the earth frame (heave − payout change), m, scored from `from_s`.
struct LoadMotion {
    payout0: f64,
    from_s: f64,
    sum2: f64,
    n: u64,
    peak: f64,
}

impl LoadMotion {
    fn new(plant: &Plant, x: &PlantState, from_s: f64) -> Self {
        Self {
            payout0: plant.outputs(x).payout_m,
            from_s,
            sum2: 0.0,
            n: 0,
            peak: 0.0,
        }
    }

    fn add(&mut self, plant: &Plant, x: &PlantState, t: &ahc_heave::HeaveTick) {
        if t.t_s >= self.from_s {
            let load = t.measured.pos_m - (plant.outputs(x).payout_m - self.payout0);
            self.sum2 += load * load;
            self.n += 1;
            self.peak = self.peak.max(load.abs());
        }
    }

    fn rms(&self) -> f64 {
        (self.sum2 / self.n as f64).sqrt()
    }
}

#[test]
fn the_buffer_rides_through_a_controller_stall_better_than_holding() {
    // (Printed: with --nocapture. Figures in the closing note of issue 12.)
    let (rms0, peak0) = stalled_sea(0, Drive::Hold);
    println!(
        "no stall: load motion rms {:.2} mm, peak {:.2} mm",
        rms0 * 1e3,
        peak0 * 1e3
    );
    for stall in [3, 5, 10, 15, 19] {
        let (rms_h, peak_h) = stalled_sea(stall, Drive::Hold);
        let (rms_p, peak_p) = stalled_sea(stall, Drive::Plan);
        println!(
            "{stall} ticks every 500: hold rms {:.2} mm peak {:.2} mm; buffer rms {:.2} mm peak {:.2} mm",
            rms_h * 1e3,
            peak_h * 1e3,
            rms_p * 1e3,
            peak_p * 1e3
        );
        // Measured before the task caught up on the ticks it missed (issue 27): the same within
        // 0.1 % up to 5 ticks; from 10 ticks on the buffer 1-7 % better (4.63 against 4.69 mm
        // at 10 ticks, 4.91 against 5.27 at 19), both well above the 3.89 mm of no stall: the
        // law's observers took the stall's motion as one tick's. Caught up, a stall costs
        // (almost) nothing either way; the buffer is never worse.
        assert!(
            rms_p <= 1.002 * rms0,
            "{stall}: buffer {rms_p}, no stall {rms0}"
        );
        assert!(
            rms_p <= 1.002 * rms_h,
            "{stall}: buffer {rms_p} hold {rms_h}"
        );
    }
}

#[test]
fn safe_state_episodes_are_counted_by_cause_and_gaps_by_length() {
    let plant = load_plant(&cfg().plant_file()).unwrap();
    let mut t = task(&plant);
    let x = plant.equilibrium();
    let fresh_h = |k: u64| {
        Input::Admitted(HeaveIn {
            seq: k,
            origin: 1,
            ..Default::default()
        })
    };
    let fresh_p = |k: u64, origin: u32| match plant_in(k, &plant, &x) {
        Input::Admitted(p) => Input::Admitted(PlantIn { origin, ..p }),
        other => other,
    };
    let mut k = 0u64;
    let mut ticks = |n: u64, h: Option<Input<HeaveIn>>, p: Option<u32>, origin: u32| {
        for _ in 0..n {
            let h = h.unwrap_or_else(|| fresh_h(k));
            let p = p.map_or(Input::Missing, |_| fresh_p(k, origin));
            t.tick(k, h, p);
            k += 1;
        }
        t.safe_state()
    };
    assert!(!ticks(100, None, Some(2), 2));
    // Bridged: 5 ticks without a heave.
    assert!(!ticks(5, Some(Input::Missing), Some(2), 2));
    assert!(!ticks(100, None, Some(2), 2));
    // A stall past the ride-through, then the same feeder again.
    assert!(ticks(30, Some(Input::Missing), Some(2), 2));
    assert!(!ticks(100, None, Some(2), 2));
    // Heaves that come and are refused, then marked invalid.
    assert!(ticks(30, Some(Input::Refused), Some(2), 2));
    assert!(!ticks(100, None, Some(2), 2));
    assert!(ticks(30, Some(Input::Invalid), Some(2), 2));
    assert!(!ticks(100, None, Some(2), 2));
    // The plant stops for 200 ticks and comes back from another process.
    assert!(ticks(200, None, None, 2));
    assert!(!ticks(100, None, Some(3), 3));

    let n = t.counters();
    let by_cause = |c: SafeCause| n.accounts.safe_episodes[c as usize];
    assert_eq!(by_cause(SafeCause::Stall), 1);
    assert_eq!(by_cause(SafeCause::DeadPeer), 1);
    assert_eq!(by_cause(SafeCause::RefusedInput), 1);
    assert_eq!(by_cause(SafeCause::MruInvalid), 1);
    assert_eq!(by_cause(SafeCause::NonFiniteOutput), 0);
    // Gaps where nothing came: 5, 30 and 200 ticks (bins from 5, 20 and 100).
    assert_eq!(n.accounts.stall_lengths, [0, 0, 0, 1, 0, 1, 0, 1, 0]);
    // 5, then 19 ticks of each of the four longer gaps ridden through before the safe state.
    assert_eq!(n.bridged_ticks, 5 + 4 * 19);
}

/// What the host froze, and in which order the processes ran again.
#[derive(Clone, Copy, PartialEq, Debug)]
enum WakeOrder {
    /// The whole VM; plant-process catches up first: the controller's first sample is fresh.
    PlantFirst,
    /// The whole VM; the controller first: its newest plant sample is from before the freeze
    /// (too old: the safe state for one tick, then the resume).
    ControllerFirst,
    /// Only plant-process's vCPU: the controller ran on without plant samples (ride-through,
    /// then its safe state); on waking, plant-process applies to each tick the command that came
    /// for it, as the drive it stands in for would have.
    PlantOnly,
    /// As `PlantOnly`, but the ticks caught up on integrated with the input applied before the
    /// freeze (what plant-process did before; printed for comparison, not a design).
    PlantOnlyHeld,
}

/// 120 s of the sea in which the whole group freezes for `freeze` ticks every 10 s (a host pause
/// of the VM, as the hour's soak saw: 20-100 ms every few minutes): neither process runs, then
/// plant-process catches up on the ticks it missed with the drive's rule (`ahc_task::drive`:
/// the buffer, its end held, the brake) and the controller runs again (`order`). The RMS and
/// peak of the load's motion from 20 s, m, and the task's accounts.
fn frozen_group(freeze: u64, order: WakeOrder) -> (f64, f64, ahc_task::Accounts) {
    let (plant, mut heave, mut a) = setup();
    let rule = ahc_task::Drive::new(&task_config(&plant), plant.equilibrium_current_a());
    let mut ds = rule.state();
    let mut x = plant.equilibrium();
    let mut motion = LoadMotion::new(&plant, &x, 20.0);
    let mut held = (0.0, false);
    // Each freeze starts at a different phase of the sea's cycle.
    let frozen = |k: u64| freeze > 0 && k >= 20_000 && (k - 20_000) % 10_007 < freeze;
    let plant_only = matches!(order, WakeOrder::PlantOnly | WakeOrder::PlantOnlyHeld);
    for k in 0..120_000u64 {
        let t = heave.next_tick();
        let fresh = (plant_only || !frozen(k)).then(|| {
            let p = match order {
                WakeOrder::ControllerFirst if k > 0 && frozen(k - 1) => Input::Missing,
                WakeOrder::PlantOnly | WakeOrder::PlantOnlyHeld if frozen(k) => Input::Missing,
                _ => plant_in(k, &plant, &x),
            };
            let c = a.tick(k, heave_in(k, &t.measured), p);
            set_point(&c, a.plan(&c))
        });
        let sensed = plant_in(k, &plant, &x).admitted();
        let d = rule.tick(&mut ds, k, fresh, sensed.as_ref());
        let (valve, brake) = match order {
            WakeOrder::PlantOnlyHeld if frozen(k) => held,
            _ => (d.valve_a, d.brake_set),
        };
        held = (valve, brake);
        step_braked(&plant, &mut x, valve, t.load_acc_mid_m_s2, brake);
        motion.add(&plant, &x, &t);
    }
    (motion.rms(), motion.peak, a.counters().accounts)
}

#[test]
fn the_group_comes_back_from_a_host_freeze() {
    // (Printed: with --nocapture.) Before the task resumed after its own long gaps, a freeze
    // with fresh samples after it (PlantFirst) gave peaks of 29.6, 61.8 and 180 mm at 50, 80
    // and 120 ms: the loops carried on from states that old.
    let (rms0, peak0, _) = frozen_group(0, WakeOrder::PlantFirst);
    println!(
        "no freeze: rms {:.2} mm peak {:.2} mm",
        rms0 * 1e3,
        peak0 * 1e3
    );
    for freeze in [10, 30, 50, 80, 120] {
        for order in [
            WakeOrder::PlantFirst,
            WakeOrder::ControllerFirst,
            WakeOrder::PlantOnly,
            WakeOrder::PlantOnlyHeld,
        ] {
            let (rms, peak, acc) = frozen_group(freeze, order);
            println!(
                "{freeze} ms freeze, {order:?}: rms {:.2} mm peak {:.2} mm, {:?} episodes, gaps {:?}",
                rms * 1e3,
                peak * 1e3,
                acc.safe_episodes,
                acc.stall_lengths
            );
            if order == WakeOrder::PlantOnlyHeld {
                continue;
            }
            // Measured: peaks 16.57-21.32 mm, RMS 3.89-4.42 mm. (With the safe state's halt loop
            // from its first tick, issue 25's first try, RMS 4.69 mm and peaks 25.6 mm: the drum
            // stopped for the freeze instead of running on. So the safe state holds the
            // displacement inside the winch's bounds until the brake grips, and halts then.)
            assert!(peak < 1.5 * peak0 && rms < 1.2 * rms0, "{freeze} {order:?}");
            // Ten freezes; each past the ride-through is one stall episode, and a gap.
            let stalls: u32 = if freeze >= 20 { 10 } else { 0 };
            assert_eq!(acc.safe_episodes[SafeCause::Stall as usize], stalls);
            assert_eq!(acc.safe_episodes.iter().sum::<u32>(), stalls);
            assert_eq!(
                acc.stall_lengths.iter().sum::<u32>(),
                10,
                "{freeze} {order:?}"
            );
        }
    }
}

/// What a run's actuator did: the largest change of the winch-speed set-point from one tick to
/// the next, rad/s, the valve's peak |current|, A, and ζ from the scenario's scoring start.
#[derive(Debug, Clone, Copy)]
struct Actuator {
    set_point_step: f64,
    valve_peak: f64,
    zeta: f64,
}

/// 60 s of the sea through `ahc_sim` (the controller task, the drive and the plant, as the group
/// runs them), with gaps of 1-5 ticks at pseudo-random ticks (a seeded LCG, one gap every ≈ 150 ms
/// on average) played as faults: the controller stalled (the drive bridging with its buffer), the
/// heave sample or the plant sample dropped (the task bridging), or both samples, as `kinds`
/// says. The set-point's largest change is per tick: a tick the controller missed is recorded
/// with its buffer's entry, as the monitor records it.
fn gaps_on_the_sea(kinds: &[Gap]) -> Actuator {
    let mut faults = Vec::new();
    let (mut rng, mut next) = (0x2545_f491_4f6c_dd1du64, 1_001u64);
    for k in 1_001..60_000u64 {
        if kinds.is_empty() || k < next {
            continue;
        }
        rng = rng.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
        if (rng >> 33) % 150 != 0 {
            continue;
        }
        let len = 1 + (rng >> 40) % 5;
        let at = |kind| Fault::once(kind, k, len);
        match kinds[((rng >> 50) % kinds.len() as u64) as usize] {
            Gap::Controller => faults.push(at(FaultKind::StallController)),
            Gap::Heave => faults.push(at(FaultKind::DropHeave)),
            Gap::Plant => faults.push(at(FaultKind::DropPlant)),
            Gap::Inputs => faults.extend([at(FaultKind::DropHeave), at(FaultKind::DropPlant)]),
        }
        next = k + len;
    }
    // The valve's peak after the first second (the start's transient is the same in every run).
    let mut valve_peak = 0.0f64;
    let s = faulted_rows("sea", 60.0, faults, |row| {
        if row.t_s >= 1.0 {
            valve_peak = valve_peak.max(row.valve_a.abs());
        }
    });
    assert!(
        s.safe_episodes.iter().all(|e| e.1 == 0),
        "{:?}",
        s.safe_episodes
    );
    Actuator {
        set_point_step: s.winch.set_point_steps.max,
        valve_peak,
        zeta: s.compensation.zeta,
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Gap {
    Controller,
    Heave,
    Plant,
    /// Both samples missing, the controller running.
    Inputs,
}

/// Issue 27, items 1-2: gaps of 1-5 ticks of the controller, the heave sample, the plant
/// sample or both, at random ticks, leave the actuator as smooth as a run without them: the
/// largest per-tick set-point change and the valve's peak within 1.5×, ζ within 0.05 points.
/// Before the task caught up on the ticks it missed, the controller's gaps gave a set-point
/// step of 48.7 rad/s against 0.077 (×633) and a valve peak ×35 (measured on this test, then a
/// loop of its own); with the missed ticks recorded with the last command held instead of the
/// buffer's entry, a step ×4.6 (now that the gaps are `[[fault]]`s played by `ahc_sim`).
#[test]
fn short_gaps_leave_the_actuator_smooth() {
    let clean = gaps_on_the_sea(&[]);
    println!("no gaps: {clean:?}");
    for kinds in [
        &[Gap::Controller][..],
        &[Gap::Heave],
        &[Gap::Plant],
        &[Gap::Inputs],
        &[Gap::Controller, Gap::Heave, Gap::Plant],
    ] {
        let a = gaps_on_the_sea(kinds);
        println!(
            "{kinds:?}: {a:?}: set-point step ×{:.2}, valve peak ×{:.2}, ζ {:+.4} points",
            a.set_point_step / clean.set_point_step,
            a.valve_peak / clean.valve_peak,
            100.0 * (a.zeta - clean.zeta)
        );
        assert!(
            a.set_point_step <= 1.5 * clean.set_point_step,
            "{kinds:?}: {a:?}"
        );
        assert!(a.valve_peak <= 1.5 * clean.valve_peak, "{kinds:?}: {a:?}");
        assert!((a.zeta - clean.zeta).abs() <= 0.0005, "{kinds:?}: {a:?}");
    }
}

/// 120 s of the sea through `ahc_sim` (the controller task and the drive, as the group runs
/// them) with `faults` played on them.
fn sea_with(faults: Vec<Fault>) -> ahc_sim::Summary {
    faulted("sea", 120.0, faults)
}

/// `duration_s` of `scenario` under the ADRC through `ahc_sim` with `faults`.
fn faulted(scenario: &str, duration_s: f64, faults: Vec<Fault>) -> ahc_sim::Summary {
    faulted_rows(scenario, duration_s, faults, |_| {})
}

/// [`faulted`], each trace row handed to `sink`.
fn faulted_rows(
    scenario: &str,
    duration_s: f64,
    faults: Vec<Fault>,
    sink: impl FnMut(&ahc_record::TraceRow),
) -> ahc_sim::Summary {
    let c = cfg();
    let plant = load_plant(&c.plant_file()).unwrap();
    let sc = load_scenario(&c.resolve("scenarios", scenario).unwrap(), TICK_S).unwrap();
    let ctl = load_controller(
        &c.resolve("controllers", "adrc").unwrap(),
        StabilityPolicy::Refuse,
    )
    .unwrap();
    let run = ahc_sim::Run {
        plant,
        drive: ahc_sim::Drive::Closed(ctl.controller),
        heave: sc.heave.clone(),
        eval_start_s: sc.eval_start_s,
        step_at_s: None,
        integrator: ahc_plant::Integrator::default(),
        sensing: ahc_sim::Sensing::Ideal,
        stale_ticks: ahc_task::DEFAULT_STALE_TICKS,
        ride_through_ticks: ahc_task::DEFAULT_RIDE_THROUGH_TICKS,
        faults,
        operations: Vec::new(),
    };
    ahc_sim::simulate(&run, duration_s, sink).unwrap()
}

/// Issue 27: a loss past the short-loss window stops the drum gently and brakes it still (the
/// drive's safe stop 1), whether or not the controller has its plant samples. The paper's run
/// (Seapath, ADRC), the plant's samples or the heave lost at 20 s, figures over 19.9-26 s.
/// Measured: 200 ms, tension 9.68-9.97 kN and the valve at most 0.11 mA (the heave's loss the
/// same); 3 s, 9.52-10.09 kN and 0.18 mA. Before (this test on dde9253), the brake was set with
/// the request and gripped the drum at 13 rad/s: 200 ms of the plant's samples lost gave
/// 7.11-15.12 kN and 3.06 mA.
#[test]
fn a_loss_past_the_window_stops_the_drum_gently() {
    for (kind, ms) in [
        (FaultKind::DropPlant, 200),
        (FaultKind::DropHeave, 200),
        (FaultKind::DropPlant, 3000),
    ] {
        let (mut lo, mut hi, mut valve) = (f64::MAX, f64::MIN, 0.0f64);
        let s = faulted_rows("seapath", 30.0, vec![Fault::once(kind, 20_000, ms)], |r| {
            if (19.9..26.0).contains(&r.t_s) {
                (lo, hi) = (lo.min(r.tension_n), hi.max(r.tension_n));
                valve = valve.max(r.valve_a.abs());
            }
        });
        eprintln!(
            "{kind:?} {ms} ms: tension {lo:.0}-{hi:.0} N, valve peak {:.3} mA",
            valve * 1e3
        );
        assert!(s.safe_state_ticks > ms / 2, "{kind:?} {ms}: a safe state");
        assert!(hi - lo < 1000.0, "{kind:?} {ms}: tension {lo}-{hi} N");
        assert!(valve < 0.3e-3, "{kind:?} {ms}: valve {valve} A");
    }
}

/// Issue 27 item 4: a loss past the ride-through that ends before the brake grips (0.15 s) costs
/// what the loss costs. Stalls of the controller, losses of either sample and of the commands,
/// 25-100 ms every 2 s on the sea (50 safe-state episodes each): measured ζ −0.02 to −0.04
/// points, Δmax ≤ 1.03× and the valve's peak ≤ 0.31 mA (0.036 mA without) against no loss.
/// Before, each resume blended the reference in over 3 s as after a braked stop, so the load
/// was held off its reference most of the time: −1.62 to −1.64 points for all nine (a 25 ms
/// stall as dear as a 100 ms one); and a loss of the commands the drive braked for went
/// unnoticed by the controller, whose loops wound up against the braked drum: 100 ms of it
/// every 2 s cost 7.9 points and kicked the valve to 9.7 mA.
#[test]
fn a_short_loss_costs_a_short_loss() {
    let clean = sea_with(Vec::new());
    let (z0, d0) = (clean.compensation.zeta, clean.compensation.delta_max_m);
    for kind in [
        FaultKind::StallController,
        FaultKind::DropHeave,
        FaultKind::DropPlant,
        FaultKind::DropCommand,
    ] {
        for ms in [25, 50, 100] {
            let s = sea_with(vec![Fault::every(kind, 20_000, ms, 2_000)]);
            let (z, d) = (s.compensation.zeta, s.compensation.delta_max_m);
            println!(
                "{} {ms} ms every 2 s: ζ {:+.3} points, Δmax ×{:.3}, valve peak {:.3} mA against {:.3}, {:?}",
                kind.name(),
                100.0 * (z - z0),
                d / d0,
                1e3 * s.valve_peak_a,
                1e3 * clean.valve_peak_a,
                s.safe_episodes
            );
            // Each loss is one episode (past the ride-through), so each is a resume.
            let episodes: u32 = s.safe_episodes.iter().map(|e| e.1).sum();
            assert_eq!(episodes, 50, "{kind:?} {ms}: {:?}", s.safe_episodes);
            assert!(z0 - z <= 0.002, "{kind:?} {ms} ms: ζ {z} against {z0}");
            assert!(d <= 1.1 * d0, "{kind:?} {ms} ms: Δmax {d} against {d0}");
            assert!(
                s.valve_peak_a <= 0.5e-3,
                "{kind:?} {ms} ms: {}",
                s.valve_peak_a
            );
        }
    }
}

/// A controller that runs only a tick or two in every 9-21 for 2 s of the Seapath sea (a host
/// that preempts its vCPU back to back, as the realtime default run met once in ten: a
/// 67 rad/s step of the set-point): each tick it runs ends a bridge of 5-19 ticks on
/// extrapolated samples. Measured: ζ as without (98.41 %), set-point steps ≤ 8.2 rad/s, valve
/// ≤ 1.40 mA. When the drum's acceleration was extrapolated from the last two samples alone
/// (one tick apart here, the hydraulic mode's ringing in it), 15.7 and 30.8 rad/s and 2.7 mA.
#[test]
fn back_to_back_stalls_leave_the_set_point_smooth() {
    for (stall, every) in [(5, 9), (10, 13), (15, 17), (19, 21)] {
        let f = Fault {
            until: 42_000,
            ..Fault::every(FaultKind::StallController, 40_000, stall, every)
        };
        let s = faulted("seapath", 60.0, vec![f]);
        let step = s.winch.set_point_steps.max;
        println!(
            "{stall} of every {every} ticks: ζ {:.2} %, set-point step {step:.3} rad/s, valve peak {:.3} mA",
            100.0 * s.compensation.zeta,
            1e3 * s.valve_peak_a
        );
        assert!(
            s.compensation.zeta > 0.9835,
            "{stall}/{every}: {:?}",
            s.compensation
        );
        assert!(
            step < 10.0 && s.valve_peak_a < 1.6e-3,
            "{stall}/{every}: {step} {}",
            s.valve_peak_a
        );
    }
}

/// Issue 27: a resume primes the loops on the measured motion, so it waits for fresh samples. In
/// the realtime default run plant-process stalled; the controller, in its safe state, got a
/// plant sample 17 ticks old (published late, its time stamp fresh) and resumed on it: the
/// sample extrapolated over 17 ticks stepped the speed set-point by 75 rad/s to n_max. Here: the
/// plant lost for 25 ticks on the sea (the safe state at 20), then its sample of 17 ticks ago
/// comes: the task stays safe; the next, fresh, resumes it without a step of the set-point.
#[test]
fn a_resume_waits_for_fresh_samples() {
    let (plant, mut heave, mut a) = setup();
    let mut x = plant.equilibrium();
    let (lost, back) = (10_000u64, 10_025u64);
    let mut old = None;
    let mut last = None;
    for k in 0..back + 2 {
        let t = heave.next_tick();
        let p = match k {
            _ if k == lost + 8 => {
                old = plant_in(k, &plant, &x).admitted();
                Input::Missing
            }
            _ if (lost..back).contains(&k) => Input::Missing,
            _ if k == back => Input::Admitted(old.expect("kept")),
            _ => plant_in(k, &plant, &x),
        };
        let c = a.tick(k, heave_in(k, &t.measured), p);
        match k {
            _ if k == lost + 20 => {
                assert!(c.brake_request.is_some(), "safe after the ride-through")
            }
            _ if k == back => assert!(
                c.brake_request.is_some(),
                "resumed on a sample 17 ticks old"
            ),
            _ if k == back + 1 => {
                assert!(c.brake_request.is_none(), "fresh samples: resumed");
                let held: &Command = last.as_ref().expect("the tick before");
                let step = (c.winch_speed_ref_rad_s - held.winch_speed_ref_rad_s).abs();
                assert!(step < 0.5, "set-point step at the resume: {step} rad/s");
            }
            _ => {}
        }
        last = Some(c);
        step(&plant, &mut x, c.valve_a, t.load_acc_mid_m_s2);
    }
}

/// Issue 27: the ride-through runs out while the controller itself is stalled (the realtime
/// default run met it: plant-process's samples 17 ms old, the controller running one tick in
/// three to five). Its buffer took the safe state at the tick the ride-through ran out; the task
/// takes it there too and resumes on the fresh samples when it runs, primed where the winch is,
/// instead of running its loops on from the states of before the stall: the plant's samples
/// lost for 22 ticks with the controller stalled over the last 8 of them gave a set-point step
/// of 12.9 rad/s and a valve peak of 0.20 mA (the loss alone: 0.062 and 0.017), and no episode
/// counted, measured here before the mend.
#[test]
fn a_ride_through_that_runs_out_while_the_controller_stalls_resumes_smoothly() {
    let actuator = |faults: Vec<Fault>| {
        let mut valve_peak = 0.0f64;
        let s = faulted_rows("seapath", 40.0, faults, |row| {
            if row.t_s >= 1.0 {
                valve_peak = valve_peak.max(row.valve_a.abs());
            }
        });
        (s.winch.set_point_steps.max, valve_peak, s.safe_episodes)
    };
    for (lost, kind, stalled) in [
        (22, FaultKind::DropPlant, 8),
        (25, FaultKind::DropHeave, 12),
        (21, FaultKind::DropPlant, 3),
    ] {
        let loss = Fault::once(kind, 30_000, lost);
        let (step0, valve0, _) = actuator(vec![loss]);
        let stall = Fault::once(FaultKind::StallController, 30_000 + lost - stalled, stalled);
        let (step, valve, episodes) = actuator(vec![loss, stall]);
        println!(
            "{} {lost} ticks, the controller stalled over the last {stalled}: set-point step {step:.3} rad/s (×{:.2} the loss alone), valve peak {:.4} mA (×{:.2}), {episodes:?}",
            kind.name(),
            step / step0,
            1e3 * valve,
            valve / valve0
        );
        let n: u32 = episodes.iter().map(|e| e.1).sum();
        assert_eq!(n, 1, "the loss is one episode: {episodes:?}");
        assert!(
            step <= 1.5 * step0 && valve <= 1.5 * valve0,
            "{step} {valve}"
        );
    }
}

/// Issue 26: plant-process killed at 20 s and started again 0.5 s later (`restart-plant`), as
/// `ahc sim` and lockstep both play it. While it is down the winch gets no current and its
/// spring-applied brake grips after its delay (0.15 s): the drum is held and the load rides the
/// ship; the rope stays taut. The controller, without plant samples, takes its safe state within
/// its ride-through; the process that starts again has a fresh drive, and the controller resumes
/// on its samples. Measured: the drum held from 20.19 s, the load 5.7 cm off, tension
/// 5.3-13.9 kN (static 9.8 kN), ζ from 30 s 96.64 % against 97.29 % without the restart.
#[test]
fn a_restarted_plant_process_leaves_the_winch_braked_then_resumes() {
    let restart = Fault::once(FaultKind::RestartPlant, 20_000, 500);
    let (mut dead_valve, mut held_speed, mut min_tension) = (0.0f64, 0.0f64, f64::INFINITY);
    let s = faulted_rows("sea", 40.0, vec![restart], |row| {
        let k = (row.t_s * 1000.0).round() as u64;
        if (20_000..20_500).contains(&k) {
            dead_valve = dead_valve.max(row.valve_a.abs());
        }
        // The brake's delay (0.15 s) and the drum's stop after it grips.
        if (20_250..20_500).contains(&k) {
            held_speed = held_speed.max(row.winch_speed_rad_s.abs());
        }
        min_tension = min_tension.min(row.tension_n);
    });
    let clean = faulted("sea", 40.0, Vec::new());
    eprintln!(
        "restart-plant 0.5 s: valve while down {dead_valve:.1e} A, drum speed once braked {held_speed:.3} rad/s, tension min {min_tension:.0} N, zeta {:.2} % against {:.2} %",
        100.0 * s.compensation.zeta,
        100.0 * clean.compensation.zeta
    );
    assert_eq!(dead_valve, 0.0);
    assert!(held_speed < 0.1, "{held_speed}");
    assert!(min_tension > 0.1 * 9810.0, "{min_tension}");
    assert!(s.safe_state_ticks > 0);
    assert!(
        s.compensation.zeta > clean.compensation.zeta - 0.01,
        "{} against {}",
        s.compensation.zeta,
        clean.compensation.zeta
    );
}
