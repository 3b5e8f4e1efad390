//! The controller's tick (receive, compute, publish, apply a controller change) makes no allocation
//! of its own after start-up, including when it enters the safe state, resumes, and takes 1000
//! switches and retunes in a row. Counted with a global allocator that counts; the test itself plays
//! mru-feeder, plant-process and the control thread over real iceoryx2 services.
//!
//! What it cannot show is zero allocations in all: iceoryx2 0.10 heap-allocates one small `Rc`
//! (the sample's shared state, `ChunkMutSharedState::new`) on every loan, so each `send` of a sample
//! allocates one block and frees it again before returning (upstream issue #101, open). The test
//! pins that down exactly: allocations == samples sent, all of one size, nothing left live, so any
//! allocation our code adds fails it.

mod common;

use ahc_ipc::send;
use ahc_msg::{HeaveSample, PlantSample, Requester};
use rt_controller::{Change, ControllerNode, TickTiming, mailbox};

#[global_allocator]
static A: ahc_alloc_count::Counting = ahc_alloc_count::Counting;

#[test]
fn controller_tick_allocates_nothing_of_its_own() {
    let plant = common::plant();
    let (adrc, pid) = (
        common::controller("adrc"),
        common::controller("pid-overshoot"),
    );
    let (rig, ports) = common::rig("noalloc");
    let common::Rig {
        group: _node,
        heave_pub,
        plant_pub,
        cmd_sub,
        tel_sub,
    } = rig;
    let (mb, mut end) = mailbox();
    let mut node = common::node(vec![adrc.clone(), pid.clone()], &plant, ports).with_mailbox(mb);
    let eq = plant.outputs(&plant.equilibrium());
    let feed = |k: u64, with_plant: bool| {
        let x = (k as f64 * 1e-3).sin() * 0.01;
        send(
            &heave_pub,
            HeaveSample {
                seq: k,
                t_ns: ahc_rt::now_ns(),
                heave_m: x,
                ..Default::default()
            },
        );
        if with_plant {
            let p = PlantSample {
                seq: k,
                t_ns: ahc_rt::now_ns(),
                piston_m: eq.piston_m,
                payout_m: x * 0.9,
                tension_n: eq.tension_n,
                ..Default::default()
            };
            send(&plant_pub, p);
        }
    };
    let drain = || {
        let (mut c, mut last) = (0, None);
        while let Ok(Some(s)) = cmd_sub.receive() {
            c += 1;
            last = Some(*s);
        }
        while let Ok(Some(_)) = tel_sub.receive() {}
        (c, last)
    };
    let tick = |node: &mut ControllerNode, k: u64| {
        let (a0, f0) = (ahc_alloc_count::allocations(), ahc_alloc_count::frees());
        ahc_alloc_count::reset_sizes();
        node.tick_realtime(
            k,
            TickTiming {
                wake_ns: ahc_rt::now_ns(),
                ..Default::default()
            },
        );
        assert!(
            ahc_alloc_count::sizes().count_ones() <= 1,
            "tick {k}: allocations of more than one size"
        );
        (
            ahc_alloc_count::allocations() - a0,
            ahc_alloc_count::frees() - f0,
        )
    };
    // Warm-up: the first ticks may set up lazily (connections, buffers).
    for k in 0..100 {
        feed(k, true);
        node.tick_realtime(k, TickTiming::default());
        drain();
    }

    // 1000 ticks; ticks 500..510 lose the plant samples: safe state, then resume.
    let (mut counted, mut freed, mut commands, mut braked) = (0, 0, 0, false);
    for k in 100..1100 {
        feed(k, !(500..510).contains(&k));
        let (a, f) = tick(&mut node, k);
        (counted, freed) = (counted + a, freed + f);
        let (n, last) = drain();
        commands += n;
        braked |= last.is_some_and(|c| c.brake_request != 0);
    }
    // Two samples a tick (command, telemetry): exactly iceoryx2's one Rc per loan, all freed.
    assert_eq!(
        counted,
        2 * 1000,
        "allocations in 1000 controller ticks beyond iceoryx2's one per sample"
    );
    assert_eq!(freed, counted, "blocks left live by the tick");
    assert_eq!(commands, 1000, "one command per tick");
    assert!(
        braked,
        "the lost plant samples must have brought the safe state"
    );
    assert!(!node.safe_state(), "and the fresh ones must have ended it");

    // Lockstep ticks.
    let stop = ahc_rt::StopFlag::install().unwrap();
    let mut counted = 0;
    for k in 1100..1600 {
        feed(k, true);
        let before = ahc_alloc_count::allocations();
        // With faults played (a sample dropped now and then, the buffer published) as without.
        let f = ahc_task::fault::Faulted {
            heave_dropped: k % 7 == 0,
            plant_dropped: k % 11 == 0,
            ..Default::default()
        };
        node.tick_lockstep(k, &stop, f, k % 2 == 0).unwrap();
        counted += ahc_alloc_count::allocations() - before;
        drain();
    }
    assert_eq!(
        counted,
        2 * 500,
        "allocations in 500 lockstep ticks beyond iceoryx2's one per sample"
    );

    // 1000 controller changes in a row, one per tick: switches ADRC <-> PID and, every tenth, a
    // retune of the inactive controller. Built beforehand, off the real-time thread, as the control
    // thread does; the tick only applies them and hands the replaced ones back.
    let retuned = pid.with_param("outer.kp", 650.0).unwrap();
    let mut ready: Vec<Box<Change>> = (0..1000u64)
        .map(|i| {
            let retune = i % 10 == 9;
            // After switch i the active controller is i % 2 == 0 ? PID : ADRC.
            let (target, replacement) = if retune {
                let inactive = if i % 2 == 0 { 0 } else { 1 };
                (
                    inactive,
                    Some(if inactive == 1 {
                        retuned.clone()
                    } else {
                        adrc.clone()
                    }),
                )
            } else {
                (((i + 1) % 2) as usize, None)
            };
            Box::new(Change {
                id: i,
                requester: Requester::Operator,
                target,
                replacement,
            })
        })
        .rev()
        .collect();
    let (mut counted, mut acks, mut applied, mut worst_bump) = (0, 0, 0, 0.0f64);
    let mut returned = Vec::with_capacity(1000);
    for k in 1600..2600 {
        feed(k, true);
        end.changes.push(ready.pop().unwrap()).unwrap();
        counted += tick(&mut node, k).0;
        while let Ok(a) = end.acks.pop() {
            acks += 1;
            assert_eq!(a.tick, k, "a change takes effect at the tick that takes it");
            if a.refused.is_none() {
                applied += 1;
                worst_bump = worst_bump.max(a.bump_a.abs());
            }
        }
        while let Ok(c) = end.returned.pop() {
            returned.push(c);
        }
        drain();
    }
    assert_eq!(
        counted,
        2 * 1000,
        "allocations in 1000 swap ticks beyond iceoryx2's one per sample"
    );
    assert_eq!(
        (acks, returned.len()),
        (1000, 1000),
        "every change answered and handed back"
    );
    assert!(applied >= 900, "switches and retunes applied: {applied}");
    assert!(worst_bump.is_finite());
}
