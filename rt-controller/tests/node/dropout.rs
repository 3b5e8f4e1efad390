//! A brief loss of inputs while the winch is moving fast: the controller's safe state brakes the
//! drum for a few ticks, then it resumes. Found in a one-hour soak (a peer stalled by the VM for
//! 3 ticks at 12 rad/s): the resume must not make the winch run away. The controller runs over real
//! iceoryx2 services, the plant in this test (as plant-process would), heave from the sea scenario.

use crate::common;

use ahc_config::load_scenario;
use ahc_ipc::send;
use ahc_msg::{HeaveSample, PlantSample, ValveCommand};
use ahc_plant::PlantInput;
use rt_controller::TickTiming;

#[test]
fn a_dropout_at_speed_does_not_make_the_winch_run_away() {
    let cfg = common::config();
    let (plant, adrc) = (common::plant(), common::controller("adrc"));
    let sc = load_scenario(&cfg.resolve("scenarios", "sea").unwrap(), 1e-3).unwrap();
    let mut heave = ahc_heave::HeaveGenerator::new(&sc.heave).unwrap();
    let (rig, ports) = common::rig("dropout");
    let common::Rig {
        group: _node,
        heave_pub,
        plant_pub,
        cmd_sub,
        tel_sub: _tel_sub,
    } = rig;
    let mut node = common::node(vec![adrc], &plant, ports);
    let mut x = plant.equilibrium();
    let omega_max = plant.params().omega_max_rad_s();
    let (mut dropouts, mut worst_speed, mut worst_load): (u32, f64, f64) = (0, 0.0, 0.0);
    let mut last_cmd: Option<ValveCommand> = None;
    let mut lost_until = 0u64;
    for k in 0..120_000u64 {
        let tick = heave.next_tick();
        let y = plant.outputs(&x);
        // A 3-tick loss of heave each time the drum turns faster than 10 rad/s (at most 20).
        if dropouts < 20
            && k > 30_000
            && k >= lost_until + 5_000
            && y.winch_speed_rad_s.abs() > 10.0
        {
            lost_until = k + 3;
            dropouts += 1;
        }
        let now = ahc_rt::now_ns();
        if k >= lost_until {
            send(
                &heave_pub,
                HeaveSample {
                    seq: k,
                    t_ns: now,
                    heave_m: tick.measured.pos_m,
                    heave_rate_m_s: tick.measured.vel_m_s,
                    heave_acc_m_s2: tick.measured.acc_m_s2,
                    ..Default::default()
                },
            );
        }
        send(
            &plant_pub,
            PlantSample {
                seq: k,
                t_ns: now,
                piston_m: y.piston_m,
                winch_speed_rad_s: y.winch_speed_rad_s,
                payout_m: y.payout_m,
                pressure_pa: y.pressure_pa,
                tension_n: y.tension_n,
                ..Default::default()
            },
        );
        node.tick_realtime(
            k,
            TickTiming {
                wake_ns: ahc_rt::now_ns(),
                ..Default::default()
            },
        );
        while let Ok(Some(c)) = cmd_sub.receive() {
            last_cmd = Some(*c);
        }
        // As plant-process: brake on request (or a missing command), else the valve current.
        let c = last_cmd.filter(|c| c.seq == k);
        let brake = c.is_none_or(|c| c.brake_request != 0);
        let input = PlantInput {
            valve_a: if brake {
                0.0
            } else {
                c.map_or(0.0, |c| c.valve_a)
            },
            heave_acc_m_s2: tick.load_acc_mid_m_s2,
            heave_vel_m_s: 0.0,
            heave_m: 0.0,
            brake,
        };
        plant.step(&mut x, &input, 1e-3, 10);
        let y = plant.outputs(&x);
        worst_speed = worst_speed.max(y.winch_speed_rad_s.abs());
        if k > 30_000 {
            worst_load = worst_load.max((tick.measured.pos_m - y.payout_m).abs());
        }
    }
    assert!(dropouts >= 5, "only {dropouts} dropouts at speed");
    // Within the winch's own speed limit (and a margin for the overshoot of the speed loop), and
    // the load error of a normal sea run plus the dropouts' own (a few cm).
    assert!(
        worst_speed < 1.2 * omega_max,
        "winch speed reached {worst_speed:.1} rad/s (limit {omega_max:.1}) after {dropouts} dropouts"
    );
    assert!(worst_load < 0.15, "load error reached {worst_load:.3} m");
    eprintln!(
        "{dropouts} dropouts at speed: worst winch speed {worst_speed:.1} rad/s, worst load error {worst_load:.3} m"
    );
}
