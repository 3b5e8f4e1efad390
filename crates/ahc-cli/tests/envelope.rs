//! Issue 15: whatever the retunes and whatever the telegrams, the valve command the controller
//! task publishes stays within the plant's envelope (|I| ≤ I_max) and its slew bound (a step to
//! neutral included: the safe state ramps too). Issue 25: and the winch stays in its own: the
//! drum within n_max + 10 %, the rope never slack (tension ≥ `t_min`) after start-up. Random retune sequences (absurd values included, and
//! controllers that bypass the admission check, to test the task's own clamp) and random telegram
//! streams (corrupt and absurd values at acquisition included) drive `ahc sim`'s loop, which runs
//! the same task as rt-controller.

use ahc_config::{ConfigDir, load_controller, load_plant};
use ahc_control::{Controller, StabilityPolicy};
use ahc_sim::{Drive, Run, Sensing, simulate};
use ahc_task::{Envelope, Scheduled};
use proptest::prelude::*;
use std::sync::Arc;

fn cfg() -> ConfigDir {
    ConfigDir::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../config"))
}

const PARAMS: [&str; 12] = [
    "h1",
    "b0",
    "nlsef_r",
    "td_r",
    "c",
    "limit",
    "kp",
    "ki",
    "kd",
    "tf",
    "ff",
    "eso_bandwidth",
];
const LOOPS: [&str; 3] = ["outer", "middle", "inner"];

fn value() -> impl Strategy<Value = f64> {
    prop_oneof![
        (-12.0f64..12.0).prop_map(|e| 10f64.powf(e)),
        (-12.0f64..12.0).prop_map(|e| -(10f64.powf(e))),
        Just(1e308),
        Just(1e-320),
        Just(0.0),
        Just(f64::NAN),
        (0.0f64..0.1),
    ]
}

/// One telegram: a good heave on the sine, or one of the bad kinds.
fn telegram() -> impl Strategy<Value = u8> {
    prop_oneof![8 => Just(0u8), 1 => Just(1u8), 1 => Just(2u8), 1 => Just(3u8), 1 => Just(4u8)]
}

fn stream(kinds: &[u8], bad_start: bool) -> String {
    let mut text = String::new();
    for (i, kind) in kinds.iter().enumerate() {
        let t = i as f64 * 0.05;
        let good = 0.3 * (2.0 * std::f64::consts::PI * t / 8.0).sin();
        let heave = match (i, bad_start, kind) {
            (0 | 1, true, _) => 49.0,
            (_, _, 1) => 49.0,
            (_, _, 2) => good + 1.5,
            (_, _, 3) => -good,
            _ => good,
        };
        let stamp = ahc_mru::log::format_iso8601_us(1_800_000_000_000_000 + i as i64 * 50_000);
        let line = if *kind == 4 {
            "$PSXN,23,garbage*00\r\n".to_string()
        } else {
            ahc_mru::format_psxn23(0.0, 0.0, 0.0, heave)
        };
        text.push_str(&format!("{stamp} {line}"));
    }
    text
}

/// One drawn retune: target (0 adrc, 1 pid-overshoot), loop, parameter, value, tick, and
/// whether it is let past the admission check.
type Retune = (usize, usize, usize, f64, u64, bool);

fn retune() -> impl Strategy<Value = Retune> {
    (
        0usize..2,
        0usize..3,
        0usize..PARAMS.len(),
        value(),
        100u64..5500,
        any::<bool>(),
    )
}

/// The bank the property tests start from, as shipped.
fn shipped_bank() -> Vec<Controller> {
    let c = cfg();
    ["adrc", "pid-overshoot"]
        .map(|n| {
            load_controller(
                &c.resolve("controllers", n).unwrap(),
                StabilityPolicy::Refuse,
            )
            .unwrap()
            .controller
        })
        .to_vec()
}

/// The schedule a draw makes: each retune built on the one before it of its target (as a run
/// file's schedule and `ahc ctl set` build them), kept if `admitted` takes it or it is let past,
/// and switched to a tick later (the task refuses a switch to the active one, harmlessly).
/// `true` with it: some change was let past the check.
fn schedule_of(
    retunes: &[Retune],
    bank: &[Controller],
    admitted: impl Fn(&Controller) -> bool,
) -> (Vec<Scheduled>, bool) {
    let mut current = bank.to_vec();
    let (mut schedule, mut bypassed) = (Vec::new(), false);
    let mut ticks = retunes.to_vec();
    ticks.sort_by_key(|r| r.4);
    ticks.dedup_by_key(|r| r.4 / 2);
    for (target, lp, param, v, tick, bypass) in ticks {
        let path = format!("{}.{}", LOOPS[lp], PARAMS[param]);
        let Ok(new) = current[target].with_param(&path, v) else {
            continue;
        };
        let ok = admitted(&new);
        if bypass || ok {
            bypassed |= !ok;
            current[target] = new.clone();
            schedule.push(Scheduled {
                tick,
                target,
                replacement: Some(new),
            });
            schedule.push(Scheduled {
                tick: tick + 1,
                target,
                replacement: None,
            });
        }
    }
    (schedule, bypassed)
}

/// A run of `bank` under `schedule` on `heave`, sensed as `sensing`, from rest.
fn run_of(
    plant: &ahc_plant::Plant,
    bank: Vec<Controller>,
    schedule: Vec<Scheduled>,
    heave: &ahc_heave::HeaveConfig,
    sensing: Sensing,
) -> Run {
    Run {
        plant: plant.clone(),
        drive: Drive::Bank { bank, schedule },
        heave: heave.clone(),
        eval_start_s: 0.0,
        step_at_s: None,
        integrator: ahc_plant::Integrator::default(),
        sensing,
        stale_ticks: ahc_task::DEFAULT_STALE_TICKS,
        ride_through_ticks: ahc_task::DEFAULT_RIDE_THROUGH_TICKS,
        faults: Vec::new(),
        operations: Vec::new(),
    }
}

proptest! {
    // A fixed seed, as below: the same 40 draws in every run (CI deterministic).
    #![proptest_config(ProptestConfig {
        cases: 40,
        rng_seed: proptest::test_runner::RngSeed::Fixed(15),
        .. ProptestConfig::default()
    })]

    #[test]
    fn the_valve_command_stays_within_the_envelope(
        retunes in prop::collection::vec(retune(), 0..8),
        kinds in prop::collection::vec(telegram(), 120..130),
        bad_start in any::<bool>(),
    ) {
        let c = cfg();
        let plant = load_plant(&c.plant_file()).unwrap();
        let envelope = Envelope::for_plant(plant.params());
        let mut bank = shipped_bank();
        // Admitted retunes, and (bypass) ones the admission check would refuse: the task's
        // clamp must hold for those too.
        let (schedule, _) = schedule_of(&retunes, &bank, |new| envelope.admits(new).is_ok());
        // A wild controller from the start too, sometimes.
        if retunes.first().is_some_and(|r| r.5)
            && let Ok(wild) = bank[0].with_param("inner.limit", 0.09)
        {
            bank[0] = wild;
        }
        let text = stream(&kinds, bad_start);
        let replay = ahc_mru::prepare_replay(&text, ahc_mru::signal::Format::Nmea, 20.0).unwrap();
        let receiver = ahc_mru::chain::ReceiverConfig {
            format: ahc_mru::signal::Format::Nmea,
            limits: ahc_mru::signal::Limits::DEFAULT,
            conditioning: ahc_mru::signal::Conditioning::IDENTITY,
            estimator: ahc_mru::chain::EstimatorConfig::Kalman(ahc_mru::estimate::KalmanConfig::DEFAULT),
        };
        let sc = ahc_config::load_scenario(&c.resolve("scenarios", "mru").unwrap(), 1e-3).unwrap();
        let sensing = Sensing::Replayed { replay: Arc::new(replay), receiver, truth: false };
        let run = run_of(&plant, bank, schedule, &sc.heave, sensing);
        let mut last = plant.equilibrium_current_a();
        let mut worst: Option<String> = None;
        let _ = simulate(&run, 6.0, |row| {
            let v = row.valve_a;
            let in_range = v.abs() <= envelope.valve_a;
            let slewed = (v - last).abs() <= envelope.valve_slew_a * (1.0 + 1e-12);
            if worst.is_none() && !(in_range && slewed) {
                worst = Some(format!("t = {} s: {v} A after {last} A", row.t_s));
            }
            last = v;
        });
        prop_assert!(worst.is_none(), "{}", worst.unwrap_or_default());
    }
}

proptest! {
    // A fixed seed: the same 24 sequences in every run, so that CI is deterministic (a new
    // random draw found the ringing case below in CI, not here). Explore with a new seed by
    // hand (`PROPTEST_RNG_SEED=…`, `PROPTEST_CASES=…`).
    #![proptest_config(ProptestConfig {
        cases: 24,
        rng_seed: proptest::test_runner::RngSeed::Fixed(25),
        .. ProptestConfig::default()
    })]

    /// Issue 25: sequences of retunes and switches, admitted (the admission check, as a run
    /// file's schedule and `ahc ctl set` use it) and let past it (bypass: the winch's envelope in
    /// the task must hold for those too), on the paper's sine with ideal sensing: the rope is
    /// never slack (tension ≥ `t_min`) after start-up, and the drum stays within n_max + 10 %
    /// under admitted changes. Under changes let past the check the drum may pass that bound
    /// (a law that rings the drum against the rope swings it by the rope's torque, which the
    /// governor cannot stop: peaks of 1.12 and 1.16 n_max were drawn), and then the overspeed
    /// trip must have acted (`ahc_task::winch::OVERSPEED_MARGIN`). (The
    /// telegram streams of the test above move the simulated load with the *measured* heave,
    /// jumps of 1.5 m included: no winch envelope can keep a rope taut under a load thrown like
    /// that, so they test the valve's envelope only.)
    #[test]
    fn the_winch_stays_within_its_envelope(
        retunes in prop::collection::vec(retune(), 1..8),
    ) {
        let c = cfg();
        let plant = load_plant(&c.plant_file()).unwrap();
        let admission = ahc_task::check::Admission::for_plant(&plant);
        let bank = shipped_bank();
        let (schedule, bypassed) = schedule_of(&retunes, &bank, |new| admission.admit(new).is_ok());
        let sc = ahc_config::load_scenario(&c.resolve("scenarios", "sine").unwrap(), 1e-3).unwrap();
        let run = run_of(&plant, bank, schedule, &sc.heave, Sensing::Ideal);
        let omega_max = 1.1 * plant.params().omega_max_rad_s();
        let t_min = plant.params().tension_min_n;
        let mut worst: Option<String> = None;
        let mut over: Option<f64> = None;
        let s = simulate(&run, 8.0, |row| {
            if over.is_none() && row.winch_speed_rad_s.abs() > omega_max {
                over = Some(row.t_s);
            }
            if worst.is_none() && row.t_s > 0.1 && row.tension_n < t_min {
                worst = Some(format!("t = {} s: tension {} N", row.t_s, row.tension_n));
            }
        });
        prop_assert!(worst.is_none(), "{}", worst.unwrap_or_default());
        let s = s.unwrap();
        let overspeed_trips = s
            .safe_episodes
            .iter()
            .find(|(name, _)| *name == "overspeed")
            .map_or(0, |(_, n)| *n);
        match over {
            // Admitted changes: within the bound.
            Some(t) if !bypassed => prop_assert!(false, "t = {t} s: winch at {} rad/s", s.winch.speed_peak_rad_s),
            // Let past the check: the drum may swing past the bound (rung against the rope),
            // and then the overspeed trip must have acted.
            Some(t) => prop_assert!(overspeed_trips > 0, "t = {t} s: past 1.1 n_max and no overspeed trip"),
            None => {}
        }
    }
}

/// One operator's request as a draw: its tick, its kind (lower, hoist, stop, goto, engage,
/// disengage) and its value (a speed or a wire-out; absurd ones included).
type Request = (u64, u8, f64, f64);

fn request() -> impl Strategy<Value = Request> {
    let wire = prop_oneof![8 => 9.0..13.0, 1 => Just(f64::NAN), 1 => Just(-1.0), 1 => Just(1e6)];
    let speed = prop_oneof![8 => 0.01..0.15, 2 => 0.15..0.3, 1 => Just(0.0), 1 => Just(0.6)];
    (0u64..25_000, 0u8..6, wire, speed)
}

fn command((_, kind, wire, speed): Request) -> ahc_task::operate::OpCommand {
    use ahc_task::operate::OpCommand;
    match kind {
        0 => OpCommand::Lower(speed),
        1 => OpCommand::Hoist(speed),
        2 => OpCommand::Stop,
        3 => OpCommand::Goto(wire, speed),
        4 => OpCommand::Engage,
        _ => OpCommand::Disengage,
    }
}

proptest! {
    // A fixed seed, as above.
    #![proptest_config(ProptestConfig {
        cases: 24,
        rng_seed: proptest::test_runner::RngSeed::Fixed(30),
        .. ProptestConfig::default()
    })]

    /// Issue 30: sequences of the operator's requests (lower, hoist, stop, goto, engage,
    /// disengage at random ticks, absurd speeds and wire-outs included, each checked by the task
    /// as a request from `ahc ctl` is) on `lower-land`'s load with its seabed 1 m under it, in the
    /// paper's sine: landings, lift-offs and landings at speed or disengaged among them.
    /// Whatever they ask, the valve stays within I_max and its slew, the operator's trajectory
    /// within the wire-out range, the tension under T_max; the drum passes n_max + 10 % only
    /// where the overspeed trip acted, and the rope is slack (under T_min past the trip's
    /// ticks) only where a trip acted.
    #[test]
    fn the_operators_requests_never_take_the_winch_out_of_its_envelope(
        requests in prop::collection::vec(request(), 1..10),
    ) {
        let c = cfg();
        let mut case = ahc_case::Case::load(&c, &ahc_case::Options::default(), "lower-land", "adrc-ff").unwrap();
        let mut p = case.plant.params().clone();
        p.subsea.seabed.as_mut().unwrap().depth_m = 11.0;
        case.plant = ahc_plant::Plant::new(p).unwrap();
        let plant = &case.plant;
        let envelope = Envelope::for_plant(plant.params());
        let limits = ahc_task::operate::Operating::for_plant(plant);
        let sc = ahc_config::load_scenario(&c.resolve("scenarios", "sine").unwrap(), 1e-3).unwrap();
        let bank = vec![case.controller.as_ref().unwrap().controller.clone()];
        let mut run = run_of(plant, bank, Vec::new(), &sc.heave, Sensing::Ideal);
        run.operations = requests.iter().map(|r| (r.0, command(*r))).collect();
        let omega_max = 1.1 * plant.params().omega_max_rad_s();
        let (t_min, t_max) = (plant.params().tension_min_n, plant.params().tension_max_n);
        let payout = (limits.wire_min_m - limits.wire_start_m)..=(limits.wire_max_m - limits.wire_start_m);
        let mut last = plant.equilibrium_current_a();
        let (mut worst, mut slack, mut slack_at, mut landed) = (None, 0, None, false);
        let mut over = None;
        let s = simulate(&run, 30.0, |row| {
            let v = row.valve_a;
            let bad = if v.abs() > envelope.valve_a
                || (v - last).abs() > envelope.valve_slew_a * (1.0 + 1e-12)
            {
                Some(format!("valve {v} A after {last} A"))
            } else if !payout.contains(&row.payout_set_m) {
                Some(format!("the operator's payout at {} m", row.payout_set_m))
            } else if row.tension_n > t_max {
                Some(format!("tension {} N", row.tension_n))
            } else {
                None
            };
            if worst.is_none() && let Some(b) = bad {
                worst = Some(format!("t = {} s: {b}", row.t_s));
            }
            landed |= row.tension_set_n > 0.0;
            if over.is_none() && row.winch_speed_rad_s.abs() > omega_max {
                over = Some(row.t_s);
            }
            slack = if row.t_s > 1.0 && row.tension_n < t_min { slack + 1 } else { 0 };
            if slack > ahc_task::winch::TRIP_TICKS {
                slack_at = slack_at.or(Some(row.t_s));
            }
            last = v;
        });
        prop_assert!(worst.is_none(), "{}", worst.unwrap_or_default());
        let s = s.unwrap();
        let episodes = |cause: &str| s.safe_episodes.iter().any(|(name, n)| *name == cause && *n > 0);
        // (Once a trip has braked the drum, a seabed-held load's rope slackens as the sheave
        // goes down: the braked winch's physics, the trip's doing.)
        let tripped = episodes("slack_rope") || episodes("overspeed");
        // A load landed disengaged (nothing takes it for landed) on the operator's goto, the
        // drum held to the tension floor: the drum rings on the stiff short rope against the
        // seabed-held load, which no displacement limit stops (drawn: 1.10 n_max); the
        // overspeed trip must then have acted, as for a law let past the admission check.
        if let Some(t) = over {
            prop_assert!(episodes("overspeed"), "t = {t} s: past 1.1 n_max and no overspeed trip");
        }
        println!("{} requests: landed {landed}, tripped {tripped}", requests.len());
        if let Some(t) = slack_at {
            prop_assert!(tripped, "t = {t} s: slack past the trip's ticks, and no trip");
        }
    }
}

/// A controller that would bang the valve between ±9 I_max (a PID with the largest gain its domain
/// allows and a limit nine times the valve's, let in past the admission check) is held to the
/// envelope by the task: the command reaches I_max and moves at the slew bound, never beyond.
#[test]
fn a_wild_controller_is_held_to_the_envelope() {
    let c = cfg();
    let plant = load_plant(&c.plant_file()).unwrap();
    let envelope = Envelope::for_plant(plant.params());
    let pid = load_controller(
        &c.resolve("controllers", "pid-overshoot").unwrap(),
        StabilityPolicy::Refuse,
    )
    .unwrap()
    .controller;
    let wild = pid
        .with_param("inner.limit", 0.09)
        .and_then(|p| p.with_param("inner.kp", 1e9))
        .unwrap();
    assert!(envelope.admits(&wild).is_err());
    let sc = ahc_config::load_scenario(&c.resolve("scenarios", "sine").unwrap(), 1e-3).unwrap();
    let run = run_of(&plant, vec![wild], vec![], &sc.heave, Sensing::Ideal);
    let mut last = plant.equilibrium_current_a();
    let (mut at_limit, mut at_slew) = (0, 0);
    let _ = simulate(&run, 5.0, |row| {
        let v = row.valve_a;
        assert!(v.abs() <= envelope.valve_a, "t = {}: {v} A", row.t_s);
        let step = (v - last).abs();
        assert!(
            step <= envelope.valve_slew_a * (1.0 + 1e-12),
            "t = {}: {step} A in a tick",
            row.t_s
        );
        at_limit += usize::from(v.abs() == envelope.valve_a);
        at_slew += usize::from((step - envelope.valve_slew_a).abs() < 1e-15);
        last = v;
    });
    assert!(
        at_limit > 0 && at_slew > 0,
        "limit {at_limit}, slew {at_slew} ticks"
    );
}

/// Issue 25 item 4: a heave that drifts away (a unit's slow drift to 40 m at 2 m/s over UDP was
/// followed: the winch at n_max for 20 s, 9.8 m paid out, no alarm) is followed only to the
/// compensation window's edge (±4 m), held there, and raises one alarm; the drift back inside
/// releases it.
#[test]
fn a_drifting_heave_is_held_at_the_compensation_window() {
    use ahc_task::{ControllerTask, HeaveIn, Input, PlantIn, TICK_S, TaskConfig};
    let c = cfg();
    let plant = load_plant(&c.plant_file()).unwrap();
    let adrc = load_controller(
        &c.resolve("controllers", "adrc").unwrap(),
        StabilityPolicy::Refuse,
    )
    .unwrap()
    .controller;
    let start = ahc_task::equilibrium_operating_point(&plant);
    let cfg = TaskConfig::for_plant(&plant, ahc_task::DEFAULT_STALE_TICKS);
    let window = cfg.window_m;
    // A switch between two copies of the law every 10 s, most of them at the edge: the window's
    // ticks are counted once a tick, a change's included.
    let switches = (1..40u64)
        .map(|i| ahc_task::Scheduled {
            tick: i * 10_000,
            target: (i % 2) as usize,
            replacement: None,
        })
        .collect();
    let mut task = ControllerTask::new(vec![adrc.clone(), adrc], &start, cfg, switches);
    let mut x = plant.equilibrium();
    let payout0 = plant.outputs(&x).payout_m;
    let (mut peak, mut at_40, mut beyond) = (0.0f64, 0.0, 0u64);
    // Up at 0.2 m/s (within the winch's 0.5 m/s) to 40 m over 200 s, then back down to 0.
    let n = 400_000u64;
    for k in 0..n {
        let t = k as f64 * TICK_S;
        let (h, v) = if t < 200.0 {
            (0.2 * t, 0.2)
        } else {
            (40.0 - 0.2 * (t - 200.0), -0.2)
        };
        beyond += u64::from(h.abs() > window);
        let y = plant.outputs(&x);
        let heave = HeaveIn {
            seq: k,
            heave: ahc_task::Motion {
                pos_m: h,
                vel_m_s: v,
                acc_m_s2: 0.0,
            },
            ..Default::default()
        };
        let p = PlantIn::sensed(k, &y);
        let cmd = task.tick(k, Input::Admitted(heave), Input::Admitted(p));
        let u = ahc_plant::PlantInput {
            valve_a: cmd.valve_a,
            heave_acc_m_s2: 0.0,
            heave_vel_m_s: 0.0,
            heave_m: 0.0,
            brake: cmd.brake_request.is_some(),
        };
        plant.step(&mut x, &u, TICK_S, 10);
        let payout = plant.outputs(&x).payout_m - payout0;
        peak = peak.max(payout);
        if k == 200_000 {
            at_40 = payout;
        }
    }
    let counters = task.counters();
    println!(
        "window {window} m: payout peak {peak:.3} m, {at_40:.3} m with the heave at 40 m; {} ticks at the edge, {} alarm(s)",
        counters.window_ticks, counters.window_alarms
    );
    // The reference stops dead at the edge from 0.2 m/s: the loops overshoot it by 2 cm.
    assert!(peak <= window + 0.03, "{peak}");
    assert!((at_40 - window).abs() < 0.01, "{at_40}");
    assert_eq!(counters.window_alarms, 1);
    // 4 m → 40 m → 4 m at 0.2 m/s: 360 s at the edge, each tick once.
    assert_eq!(counters.window_ticks, beyond);
    assert!((beyond as f64 * TICK_S - 360.0).abs() < 1.0, "{beyond}");
    assert_eq!(counters.changes, 39);
    assert_eq!(
        counters.accounts.safe_episodes,
        [0; ahc_task::SafeCause::COUNT]
    );
}

/// Issue 25, the first row: five changes that each passed the old admission check (retunes of
/// pid-overshoot to 1e9 gains, switches to it and back to the ADRC at 4.9-5.4 s) ran the drum to
/// 195 rad/s in `ahc sim` (2.8 n_max) with the rope slack. The run file is now refused at load,
/// naming the entry; and let past the check, the same sequence keeps the winch in its envelope.
#[test]
fn the_first_rows_sequence_is_refused_and_held_if_let_past_the_check() {
    let dir = std::env::temp_dir().join(format!("ahc-row1-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/../../config");
    let file = dir.join("row1.toml");
    let steps = [
        (4.9, "set = \"pid-overshoot.outer.ki\"\nvalue = 1e9"),
        (5.0, "switch = \"pid-overshoot\""),
        (5.1, "set = \"pid-overshoot.inner.kp\"\nvalue = 1e9"),
        (5.2, "set = \"pid-overshoot.middle.kp\"\nvalue = 1e9"),
        (5.3, "set = \"pid-overshoot.outer.kd\"\nvalue = 1e4"),
        (5.4, "switch = \"adrc\""),
    ];
    let mut text = format!(
        "base = \"{config}/default.toml\"\nscenario = \"{config}/scenarios/seapath.toml\"\nplant = \"{config}/plant.toml\"\ncontroller = \"{config}/controllers/adrc.toml\"\ncontrollers = [\"{config}/controllers/adrc.toml\", \"{config}/controllers/pid-overshoot.toml\"]\nmode = \"lockstep\"\nduration_s = 40.0\n"
    );
    for (at, what) in steps {
        text.push_str(&format!("[[schedule]]\nat_s = {at}\n{what}\n"));
    }
    std::fs::write(&file, text).unwrap();
    let err = ahc_config::load_run(&file, 1e-3).unwrap_err().to_string();
    assert!(
        err.contains("schedule[0].set") && err.contains("tripped the winch's envelope"),
        "{err}"
    );

    // Let past the check: the same changes built by hand, in `ahc sim`'s loop.
    let c = cfg();
    let plant = load_plant(&c.plant_file()).unwrap();
    let load = |n: &str| {
        load_controller(
            &c.resolve("controllers", n).unwrap(),
            StabilityPolicy::Refuse,
        )
        .unwrap()
        .controller
    };
    let bank = vec![load("adrc"), load("pid-overshoot")];
    let mut pid = bank[1].clone();
    let mut schedule = Vec::new();
    let tick = |s: f64| (s * 1e3).round() as u64;
    for (at, path, value) in [
        (4.9, "outer.ki", 1e9),
        (5.1, "inner.kp", 1e9),
        (5.2, "middle.kp", 1e9),
        (5.3, "outer.kd", 1e4),
    ] {
        pid = pid.with_param(path, value).unwrap();
        schedule.push(Scheduled {
            tick: tick(at),
            target: 1,
            replacement: Some(pid.clone()),
        });
        if at == 4.9 {
            schedule.push(Scheduled {
                tick: tick(5.0),
                target: 1,
                replacement: None,
            });
        }
    }
    schedule.push(Scheduled {
        tick: tick(5.4),
        target: 0,
        replacement: None,
    });
    let sc = ahc_config::load_scenario(&c.resolve("scenarios", "seapath").unwrap(), 1e-3).unwrap();
    let run = Run {
        plant: plant.clone(),
        drive: Drive::Bank { bank, schedule },
        heave: sc.heave.clone(),
        eval_start_s: sc.eval_start_s,
        step_at_s: None,
        integrator: ahc_plant::Integrator::default(),
        sensing: Sensing::Ideal,
        stale_ticks: ahc_task::DEFAULT_STALE_TICKS,
        ride_through_ticks: ahc_task::DEFAULT_RIDE_THROUGH_TICKS,
        faults: Vec::new(),
        operations: Vec::new(),
    };
    let s = simulate(&run, 40.0, |_| {}).unwrap();
    let w = s.winch;
    let trips: Vec<_> = s.safe_episodes.iter().filter(|e| e.1 > 0).collect();
    println!(
        "row 1 let past the check: peak {:.1} rad/s ({:.3} n_max), tension {:.0}-{:.0} N, {} slack ticks, episodes {trips:?}, zeta {:.2} %",
        w.speed_peak_rad_s,
        w.speed_peak_rad_s / w.n_max_rad_s,
        w.tension_min_n,
        w.tension_max_n,
        w.slack_ticks,
        100.0 * s.compensation.zeta
    );
    assert!(w.speed_peak_rad_s <= 1.1 * w.n_max_rad_s, "{w:?}");
    assert_eq!(w.slack_ticks, 0, "{w:?}");
}
