//! A controller that wakes late at tick k can find the plant's sample of k + 1 already
//! published. It takes the sample of k for tick k and keeps k + 1 for its own tick (issue 27):
//! taken at k it was a tick from the future, and at k + 1 nothing new came, so the task
//! counted two late ticks and its observers saw the winch stand still for one.

use crate::common;

use ahc_ipc::send;
use ahc_msg::{HeaveSample, PlantSample};
use rt_controller::TickTiming;

#[test]
fn a_sample_of_a_later_tick_waits_for_its_tick() {
    let (plant, adrc) = (common::plant(), common::controller("adrc"));
    let (rig, ports) = common::rig("ahead");
    let common::Rig {
        group: _node,
        heave_pub,
        plant_pub,
        ..
    } = rig;
    let mut node = common::node(vec![adrc], &plant, ports);
    let eq = plant.outputs(&plant.equilibrium());
    let heave = |k: u64| HeaveSample {
        seq: k,
        t_ns: ahc_rt::now_ns(),
        ..Default::default()
    };
    let sample = |k: u64| PlantSample {
        seq: k,
        t_ns: ahc_rt::now_ns(),
        piston_m: eq.piston_m,
        payout_m: -1e-4 * k as f64,
        tension_n: eq.tension_n,
        ..Default::default()
    };
    let tick = |node: &mut rt_controller::ControllerNode, k: u64| {
        node.tick_realtime(
            k,
            TickTiming {
                wake_ns: ahc_rt::now_ns(),
                ..Default::default()
            },
        )
    };
    for k in 0..10 {
        send(&heave_pub, heave(k));
        send(&plant_pub, sample(k));
        tick(&mut node, k);
    }
    // Tick 10 runs late: the plant has published 10 and 11 by then.
    send(&heave_pub, heave(10));
    send(&plant_pub, sample(10));
    send(&plant_pub, sample(11));
    tick(&mut node, 10);
    // Tick 11 on time: only the heave is new.
    send(&heave_pub, heave(11));
    tick(&mut node, 11);
    let c = node.task.counters();
    assert_eq!(c.stale_inputs, 0, "{c:?}");
    assert_eq!(c.bridged_ticks, 0, "{c:?}");
}
