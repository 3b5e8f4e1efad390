//! Simulated seconds per wall second of `ahc sim`'s loop: 600 s of JONSWAP sea, closed loop, RK4 at
//! 0.1 ms, no trace written. Printed beside the floor of the scheme measured in the same run (the
//! bare plant RK4 loop, no controller, no heave) and the cost of each part of a tick.
//! Run: `cargo bench -p ahc-cli --bench sim_speed`. Medians of repeated runs; this is a shared VM.

use ahc_config::{ConfigDir, load_controller, load_plant, load_scenario};
use ahc_control::{ControlInputs, ControllerState, StabilityPolicy};
use ahc_heave::HeaveGenerator;
use ahc_plant::PlantInput;
use ahc_sim::{Drive, Run, equilibrium_operating_point, simulate};
use std::hint::black_box;
use std::time::Instant;

const SIM_S: f64 = 600.0;
const REPS: usize = 5;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let cfg = ConfigDir::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../config"));
    let plant = load_plant(&cfg.plant_file()).unwrap();
    let mut sea = load_scenario(&cfg.resolve("scenarios", "sea").unwrap(), 1e-3).unwrap();
    sea.heave.duration_s = SIM_S;
    let ticks = (SIM_S * 1000.0) as u64;
    println!(
        "sim_speed: {SIM_S} s of sea per run, {REPS} runs each, medians (simulated s per wall s)"
    );

    // Floor: the plant's RK4 alone, 10 substeps per tick.
    let floor = median(
        (0..REPS)
            .map(|_| {
                let mut x = plant.equilibrium();
                let u = PlantInput {
                    valve_a: plant.equilibrium_current_a(),
                    ..Default::default()
                };
                let t0 = Instant::now();
                for _ in 0..ticks {
                    plant.step(&mut x, black_box(&u), 1e-3, 10);
                }
                black_box(x);
                SIM_S / t0.elapsed().as_secs_f64()
            })
            .collect(),
    );
    println!(
        "  plant RK4 alone (10 x 0.1 ms):      {floor:>8.0}x   ({:.0} ns/tick)",
        1e6 / floor
    );

    // The heave source alone (including the rescale pass of target_max_m).
    let heave = median(
        (0..REPS)
            .map(|_| {
                let t0 = Instant::now();
                let mut g = HeaveGenerator::new(&sea.heave).unwrap();
                for _ in 0..ticks {
                    black_box(g.next_tick());
                }
                SIM_S / t0.elapsed().as_secs_f64()
            })
            .collect(),
    );
    println!(
        "  JONSWAP heave alone (with rescale): {heave:>8.0}x   ({:.0} ns/tick)",
        1e6 / heave
    );

    for name in ["adrc", "pid-overshoot"] {
        let c = load_controller(
            &cfg.resolve("controllers", name).unwrap(),
            StabilityPolicy::Refuse,
        )
        .unwrap()
        .controller;
        let ctl = median(
            (0..REPS)
                .map(|_| {
                    let mut st = ControllerState::default();
                    c.prime(&mut st, &equilibrium_operating_point(&plant));
                    let t0 = Instant::now();
                    for k in 0..ticks {
                        let x = (k as f64 * 1e-3).sin() * 1e-3;
                        black_box(c.process(
                            &mut st,
                            black_box(&ControlInputs {
                                heave_m: x,
                                payout_m: x,
                                winch_speed_rad_s: x,
                                piston_m: 0.006 + x,
                                ..Default::default()
                            }),
                        ));
                    }
                    SIM_S / t0.elapsed().as_secs_f64()
                })
                .collect(),
        );
        println!(
            "  {name:>13} controller alone:     {ctl:>8.0}x   ({:.0} ns/tick)",
            1e6 / ctl
        );
        let run = Run {
            plant: plant.clone(),
            drive: Drive::Closed(c.clone()),
            heave: sea.heave.clone(),
            eval_start_s: sea.eval_start_s,
            step_at_s: None,
            substeps: 10,
            sensing: ahc_sim::Sensing::Ideal,
            stale_ticks: ahc_task::DEFAULT_STALE_TICKS,
            ride_through_ticks: ahc_task::DEFAULT_RIDE_THROUGH_TICKS,
        };
        let full = median(
            (0..REPS)
                .map(|_| {
                    let t0 = Instant::now();
                    let s = simulate(&run, SIM_S, |r| {
                        black_box(r);
                    })
                    .unwrap();
                    black_box(s);
                    SIM_S / t0.elapsed().as_secs_f64()
                })
                .collect(),
        );
        println!(
            "  closed loop, sea, {name:>13}:     {full:>8.0}x   ({:.0} ns/tick; {:.2} of the RK4 floor)",
            1e6 / full,
            full / floor
        );
    }
}
