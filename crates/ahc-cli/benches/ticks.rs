//! Criterion micro-benchmarks of one controller tick (three loops) and one plant tick (10 RK4
//! substeps of 0.1 ms). `cargo bench -p ahc-cli --bench ticks`.

use ahc_config::{ConfigDir, load_controller, load_plant};
use ahc_control::{ControlInputs, ControllerState, StabilityPolicy};
use ahc_plant::PlantInput;
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn ticks(c: &mut Criterion) {
    let cfg = ConfigDir::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../config"));
    let plant = load_plant(&cfg.plant_file()).unwrap();
    for name in ["adrc", "pid-no-overshoot", "pid-overshoot"] {
        let ctl = load_controller(
            &cfg.resolve("controllers", name).unwrap(),
            StabilityPolicy::Refuse,
        )
        .unwrap()
        .controller;
        let mut st = ControllerState::default();
        ctl.prime(&mut st, &ahc_sim::equilibrium_operating_point(&plant));
        let mut k = 0u64;
        c.bench_function(&format!("controller tick: {name}"), |b| {
            b.iter(|| {
                k += 1;
                let x = (k % 1000) as f64 * 1e-6;
                black_box(ctl.process(
                    &mut st,
                    black_box(&ControlInputs {
                        heave_m: x,
                        payout_m: x,
                        winch_speed_rad_s: x,
                        piston_m: 0.006 + x,
                        tension_n: 9810.0,
                        ..Default::default()
                    }),
                ))
            })
        });
    }
    let mut x = plant.equilibrium();
    let u = PlantInput {
        valve_a: plant.equilibrium_current_a(),
        ..Default::default()
    };
    c.bench_function("plant tick: 10 x RK4 at 0.1 ms", |b| {
        b.iter(|| plant.step(&mut x, black_box(&u), 1e-3, 10))
    });
}

criterion_group!(benches, ticks);
criterion_main!(benches);
