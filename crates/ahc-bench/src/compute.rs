//! Part 4: the compute of each tick (each controller's three loops, the controller task with and
//! without its set-point buffer, the plant, the feeder's MRU tick with each estimator), and the
//! simulator's and the lockstep group's speed.

use crate::{BenchError, Dist, Options, hist};
use ahc_rt::now_ns;
use serde_json::{Value, json};
use std::time::Instant;

/// Part 4: nanoseconds per tick of each controller and of the plant, simulated seconds per wall
/// second for `ahc sim` and a lockstep group.
pub(crate) fn compute(o: &Options) -> Result<(Vec<Dist>, Value), BenchError> {
    let (cfg, seconds) = (&o.config, o.seconds);
    let plant = ahc_config::load_plant(&cfg.plant_file())?;
    let budget = (seconds / 4.0).max(0.2);
    let mut dists = Vec::new();
    for name in ["adrc", "pid-overshoot"] {
        dists.push(controller_tick(cfg, &plant, name, budget)?);
    }
    for plan in [false, true] {
        dists.push(task_tick(cfg, &plant, plan, budget)?);
    }
    dists.push(plant_tick(&plant, budget));
    for estimator in ["kalman", "oscillators"] {
        dists.push(unit_tick(cfg, estimator, budget)?);
    }
    // ahc sim: 600 s of sea, no trace, with each integrator, alternated (rk4, exact, rk4, exact)
    // so both see the same machine; the better of each pair is kept.
    let (mut rk4, mut exact) = (0.0f64, 0.0f64);
    for _ in 0..2 {
        rk4 = rk4.max(sim_factor(cfg, &plant, ahc_plant::Integrator::default())?);
        exact = exact.max(sim_factor(cfg, &plant, ahc_plant::Integrator::EXACT)?);
    }
    let sim_s = (seconds * 6.0).clamp(6.0, 600.0);
    let lockstep = crate::realtime::lockstep_factor(o, sim_s)?;
    Ok((
        dists,
        json!({ "sim_realtime_factor": rk4, "sim_exact_realtime_factor": exact, "sim_seconds": 600.0, "lockstep_group_realtime_factor": lockstep, "lockstep_seconds": sim_s }),
    ))
}

/// Means of 100-tick batches of `tick`, for `budget` s (a clock read per tick would cost as much
/// as the tick itself).
fn batches(name: String, budget: f64, mut tick: impl FnMut()) -> Dist {
    let mut h = hist();
    let t0 = Instant::now();
    while t0.elapsed().as_secs_f64() < budget {
        let a = now_ns();
        for _ in 0..100 {
            tick();
        }
        h.saturating_record(((now_ns() - a) / 100).max(1));
    }
    Dist {
        name,
        h,
        overruns: None,
    }
}

/// The feeder's tick with the `sea-mru` unit (model, telegram, intake, estimator) on its JONSWAP
/// sea, after 200 s of it so that the wave model runs (identified, warming, taking over) while
/// timed. Each tick is timed on its own (not in batches): its cost is in a few ticks of many (a
/// telegram's, a part of the wave model's work), which a batch's mean would hide.
fn unit_tick(
    cfg: &ahc_config::ConfigDir,
    estimator: &str,
    budget: f64,
) -> Result<Dist, BenchError> {
    let sc = ahc_config::load_scenario(&cfg.resolve("scenarios", "sea-mru")?, 1e-3)?;
    let m = sc.measurement.ok_or(BenchError::Scenario {
        name: "sea-mru",
        reason: "it has no [mru_model]",
    })?;
    let mut rx = m.receiver;
    let k = *rx.estimator.kalman().ok_or(BenchError::Scenario {
        name: "sea-mru",
        reason: "its estimator is not a Kalman filter",
    })?;
    rx.estimator = match estimator {
        "oscillators" => {
            ahc_mru::chain::EstimatorConfig::Oscillators(k, ahc_mru::waves::WavesConfig::DEFAULT)
        }
        _ => ahc_mru::chain::EstimatorConfig::Kalman(k),
    };
    let mut unit = ahc_mru::chain::ModelledUnit::new(m.model, &rx, 1e-3);
    let mut sea = ahc_heave::HeaveGenerator::new(&sc.heave)?;
    let mut h = hist();
    let t0 = Instant::now();
    for k in 0u64.. {
        let s = sea.next_tick().measured;
        let t = k as f64 * 1e-3;
        let a = now_ns();
        std::hint::black_box(unit.tick(t, s.pos_m, s.acc_m_s2));
        if k >= 200_000 {
            h.saturating_record((now_ns() - a).max(1));
            if t0.elapsed().as_secs_f64() >= budget {
                break;
            }
        }
    }
    Ok(Dist {
        name: format!("compute: modelled unit + estimator ({estimator}), per tick"),
        h,
        overruns: None,
    })
}

/// One controller's three loops on a slow sine of inputs.
fn controller_tick(
    cfg: &ahc_config::ConfigDir,
    plant: &ahc_plant::Plant,
    name: &str,
    budget: f64,
) -> Result<Dist, BenchError> {
    let c = ahc_config::load_controller(
        &cfg.resolve("controllers", name)?,
        ahc_control::StabilityPolicy::Refuse,
    )?
    .controller;
    let mut st = ahc_control::ControllerState::default();
    c.prime(&mut st, &ahc_sim::equilibrium_operating_point(plant));
    let mut k = 0u64;
    Ok(batches(
        format!("compute: {name} (3 loops)"),
        budget,
        || {
            let x = (k as f64 * 1e-3).sin() * 1e-3;
            k += 1;
            std::hint::black_box(c.process(
                &mut st,
                std::hint::black_box(&ahc_control::ControlInputs {
                    heave_m: x,
                    heave_rate_m_s: 0.0,
                    heave_acc_m_s2: 0.0,
                    payout_m: x,
                    winch_speed_rad_s: x,
                    piston_m: 0.006 + x,
                    tension_n: 9810.0,
                }),
            ));
        },
    ))
}

/// The controller task's tick with the ADRC (admission of the two samples, staleness, envelope),
/// with or without the set-point buffer rt-controller publishes in real time, for `budget` s.
fn task_tick(
    cfg: &ahc_config::ConfigDir,
    plant: &ahc_plant::Plant,
    plan: bool,
    budget: f64,
) -> Result<Dist, BenchError> {
    let c = ahc_config::load_controller(
        &cfg.resolve("controllers", "adrc")?,
        ahc_control::StabilityPolicy::Refuse,
    )?
    .controller;
    let start = ahc_task::equilibrium_operating_point(plant);
    let tc = ahc_task::TaskConfig::for_plant(plant, ahc_task::DEFAULT_STALE_TICKS)
        .with_ride_through(ahc_task::DEFAULT_RIDE_THROUGH_TICKS);
    let mut task = ahc_task::ControllerTask::new(vec![c], &start, tc, vec![]);
    // The static rope tension: the winch envelope sees a hanging load, not a slack rope.
    let tension_n = plant.outputs(&plant.equilibrium()).tension_n;
    let (mut h, t0, mut k) = (hist(), Instant::now(), 0u64);
    while t0.elapsed().as_secs_f64() < budget {
        let a = now_ns();
        for _ in 0..100 {
            let x = (k as f64 * 1e-3).sin() * 1e-3;
            let heave = ahc_task::HeaveIn {
                seq: k,
                heave: ahc_task::Motion {
                    pos_m: x,
                    ..Default::default()
                },
                ..Default::default()
            };
            let p = ahc_task::PlantIn {
                seq: k,
                payout_m: x,
                winch_speed_rad_s: x,
                piston_m: start.inputs.piston_m + x,
                tension_n,
                ..Default::default()
            };
            let cmd = task.tick(
                k,
                ahc_task::Input::Admitted(heave),
                ahc_task::Input::Admitted(p),
            );
            if plan {
                std::hint::black_box(task.plan(&cmd));
            }
            std::hint::black_box(cmd);
            k += 1;
        }
        h.saturating_record(((now_ns() - a) / 100).max(1));
    }
    Ok(Dist {
        name: if plan {
            format!("compute: adrc task tick + plan ({})", ahc_task::PLAN_TICKS)
        } else {
            "compute: adrc task tick".into()
        },
        h,
        overruns: None,
    })
}

/// The plant at its equilibrium current, RK4 at 10 substeps.
fn plant_tick(plant: &ahc_plant::Plant, budget: f64) -> Dist {
    let mut x = plant.equilibrium();
    let u = ahc_plant::PlantInput {
        valve_a: plant.equilibrium_current_a(),
        ..Default::default()
    };
    batches("compute: plant tick (10 RK4)".into(), budget, || {
        plant.step(&mut x, std::hint::black_box(&u), 1e-3, 10)
    })
}

/// `ahc sim`'s speed on 600 s of the JONSWAP sea under the ADRC, no trace: simulated seconds per
/// wall second.
fn sim_factor(
    cfg: &ahc_config::ConfigDir,
    plant: &ahc_plant::Plant,
    integrator: ahc_plant::Integrator,
) -> Result<f64, BenchError> {
    let sea = ahc_config::load_scenario(&cfg.resolve("scenarios", "sea")?, 1e-3)?;
    let ctl = ahc_config::load_controller(
        &cfg.resolve("controllers", "adrc")?,
        ahc_control::StabilityPolicy::Refuse,
    )?
    .controller;
    let mut heave = sea.heave.clone();
    heave.duration_s = 600.0;
    let run = ahc_sim::Run {
        plant: plant.clone(),
        drive: ahc_sim::Drive::Closed(ctl),
        heave,
        eval_start_s: sea.eval_start_s,
        step_at_s: None,
        integrator,
        sensing: ahc_sim::Sensing::Ideal,
        stale_ticks: ahc_task::DEFAULT_STALE_TICKS,
        ride_through_ticks: ahc_task::DEFAULT_RIDE_THROUGH_TICKS,
        faults: Vec::new(),
        operations: Vec::new(),
    };
    let t0 = Instant::now();
    ahc_sim::simulate(&run, 600.0, |_| {})?;
    Ok(600.0 / t0.elapsed().as_secs_f64())
}
