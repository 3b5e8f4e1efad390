//! Simulated seconds per wall second of `ahc sim`'s loop: 600 s of JONSWAP sea, closed loop, with
//! RK4 at 0.1 ms (the reference) and with the exact step, no trace written. Printed beside the
//! floor of each integrator measured in the same run (the bare plant loop, no controller, no
//! heave) and the cost of each part of a tick.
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

    // Floors: the plant alone, each integrator, alternated.
    let integrators = [
        ("rk4", ahc_plant::Integrator::default()),
        ("exact", ahc_plant::Integrator::EXACT),
    ];
    let mut floors = [0.0; 2];
    for (i, (name, integrator)) in integrators.iter().enumerate() {
        floors[i] = median(
            (0..REPS)
                .map(|_| {
                    let mut stepper = ahc_plant::Stepper::new(&plant, *integrator, 1e-3);
                    let mut x = plant.equilibrium();
                    let u = PlantInput {
                        valve_a: plant.equilibrium_current_a(),
                        ..Default::default()
                    };
                    let t0 = Instant::now();
                    for _ in 0..ticks {
                        stepper.step(&plant, &mut x, black_box(&u));
                    }
                    black_box(x);
                    SIM_S / t0.elapsed().as_secs_f64()
                })
                .collect(),
        );
        println!(
            "  plant alone, {name:>5}:               {:>8.0}x   ({:.0} ns/tick)",
            floors[i],
            1e6 / floors[i]
        );
    }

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
                                tension_n: 9810.0,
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
        for (i, (iname, integrator)) in integrators.iter().enumerate() {
            let run = Run {
                plant: plant.clone(),
                drive: Drive::Closed(c.clone()),
                heave: sea.heave.clone(),
                eval_start_s: sea.eval_start_s,
                step_at_s: None,
                integrator: *integrator,
                sensing: ahc_sim::Sensing::Ideal,
                stale_ticks: ahc_task::DEFAULT_STALE_TICKS,
                ride_through_ticks: ahc_task::DEFAULT_RIDE_THROUGH_TICKS,
                faults: Vec::new(),
                operations: Vec::new(),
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
                "  closed loop, sea, {name:>13}, {iname:>5}: {full:>8.0}x   ({:.0} ns/tick; {:.2} of its floor)",
                1e6 / full,
                full / floors[i]
            );
        }
    }
}
