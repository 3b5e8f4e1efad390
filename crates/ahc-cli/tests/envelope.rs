//! Issue 15: whatever the retunes and whatever the telegrams, the valve command the controller
//! task publishes stays within the plant's envelope (|I| ≤ I_max) and its slew bound (a step to
//! neutral included: the safe state ramps too). Random retune sequences (absurd values included, and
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

proptest! {
    #![proptest_config(ProptestConfig { cases: 40, .. ProptestConfig::default() })]

    #[test]
    fn the_valve_command_stays_within_the_envelope(
        retunes in prop::collection::vec(
            (0usize..2, 0usize..3, 0usize..PARAMS.len(), value(), 100u64..5500, any::<bool>()),
            0..8,
        ),
        kinds in prop::collection::vec(telegram(), 120..130),
        bad_start in any::<bool>(),
    ) {
        let c = cfg();
        let plant = load_plant(&c.plant_file()).unwrap();
        let envelope = Envelope::for_plant(plant.params());
        let load = |n: &str| {
            load_controller(&c.resolve("controllers", n).unwrap(), StabilityPolicy::Refuse)
                .unwrap()
                .controller
        };
        let mut bank: Vec<Controller> = vec![load("adrc"), load("pid-overshoot")];
        let mut current = bank.clone();
        let mut schedule = Vec::new();
        let mut ticks: Vec<_> = retunes.clone();
        ticks.sort_by_key(|r| r.4);
        ticks.dedup_by_key(|r| r.4 / 2);
        for (target, lp, param, v, tick, bypass) in ticks {
            let path = format!("{}.{}", LOOPS[lp], PARAMS[param]);
            let Ok(new) = current[target].with_param(&path, v) else {
                continue;
            };
            // Admitted retunes, and (bypass) ones the admission check would refuse: the task's
            // clamp must hold for those too.
            if envelope.admits(&new).is_ok() || bypass {
                current[target] = new.clone();
                schedule.push(Scheduled { tick, target, replacement: Some(new) });
                // Run what was retuned: switch to it a tick later (the task refuses a switch to
                // the active one, harmlessly).
                schedule.push(Scheduled { tick: tick + 1, target, replacement: None });
            }
        }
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
        let run = Run {
            plant: plant.clone(),
            drive: Drive::Bank { bank, schedule },
            heave: sc.heave.clone(),
            eval_start_s: 0.0,
            step_at_s: None,
            integrator: ahc_plant::Integrator::default(),
            sensing: Sensing::Replayed { replay: Arc::new(replay), receiver, truth: false },
            stale_ticks: ahc_task::DEFAULT_STALE_TICKS,
            ride_through_ticks: ahc_task::DEFAULT_RIDE_THROUGH_TICKS,
        };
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
    let run = Run {
        plant: plant.clone(),
        drive: Drive::Bank {
            bank: vec![wild],
            schedule: vec![],
        },
        heave: sc.heave.clone(),
        eval_start_s: 0.0,
        step_at_s: None,
        integrator: ahc_plant::Integrator::default(),
        sensing: Sensing::Ideal,
        stale_ticks: ahc_task::DEFAULT_STALE_TICKS,
        ride_through_ticks: ahc_task::DEFAULT_RIDE_THROUGH_TICKS,
    };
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
