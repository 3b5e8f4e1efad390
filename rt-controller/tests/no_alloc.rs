//! The controller's tick (receive, compute, publish) makes no allocation of its own after start-up,
//! including when it enters the safe state and when it resumes. Counted with a global allocator that
//! counts; the test itself plays mru-feeder and plant-process over real iceoryx2 services.
//!
//! What it cannot show is zero allocations in all: iceoryx2 0.10 heap-allocates one small `Rc`
//! (the sample's shared state, `ChunkMutSharedState::new`) on every loan, so each `send` of a sample
//! allocates one block and frees it again before returning (upstream issue #101, open). The test
//! pins that down exactly: allocations == samples sent, all of one size, nothing left live, so any
//! allocation our code adds fails it.

use ahc_config::{ConfigDir, load_controller, load_plant};
use ahc_control::StabilityPolicy;
use ahc_ipc::{Group, send};
use ahc_msg::{HeaveSample, PlantSample, Telemetry, ValveCommand};
use rt_controller::{ControllerNode, TickTiming};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, Ordering};

struct Counting;
static ALLOCS: AtomicU64 = AtomicU64::new(0);
static FREES: AtomicU64 = AtomicU64::new(0);
/// Sizes seen while counting (bitmask of size / 8 for sizes < 512 B, bit 63 for larger).
static SIZES: AtomicU64 = AtomicU64::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        SIZES.fetch_or(1 << (l.size() / 8).min(63), Ordering::Relaxed);
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        FREES.fetch_add(1, Ordering::Relaxed);
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(p, l, n) }
    }
    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc_zeroed(l) }
    }
}

#[global_allocator]
static A: Counting = Counting;

#[test]
fn controller_tick_allocates_nothing() {
    let cfg = ConfigDir::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../config"));
    let plant = load_plant(&cfg.plant_file()).unwrap();
    let ctl = load_controller(
        &cfg.resolve("controllers", "adrc").unwrap(),
        StabilityPolicy::Refuse,
    )
    .unwrap();
    let g = Group::join(
        &format!("ahc-noalloc-{}", std::process::id()),
        "no-alloc-test",
    )
    .unwrap();
    let (hs, ps, cs, ts) = (
        g.service::<HeaveSample>().unwrap(),
        g.service::<PlantSample>().unwrap(),
        g.service::<ValveCommand>().unwrap(),
        g.service::<Telemetry>().unwrap(),
    );
    let (heave_pub, plant_pub) = (g.publisher(&hs).unwrap(), g.publisher(&ps).unwrap());
    let (cmd_sub, tel_sub) = (g.subscriber(&cs).unwrap(), g.subscriber(&ts).unwrap());
    let start = ahc_sim::equilibrium_operating_point(&plant);
    let mut node = ControllerNode::new(
        ctl.controller,
        &start,
        g.subscriber(&hs).unwrap(),
        g.subscriber(&ps).unwrap(),
        g.publisher(&cs).unwrap(),
        g.publisher(&ts).unwrap(),
        3,
        0,
    );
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
            send(
                &plant_pub,
                PlantSample {
                    seq: k,
                    t_ns: ahc_rt::now_ns(),
                    piston_m: eq.piston_m,
                    payout_m: x * 0.9,
                    tension_n: eq.tension_n,
                    ..Default::default()
                },
            );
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
    // Warm-up: the first ticks may set up lazily (connections, buffers).
    for k in 0..100 {
        feed(k, true);
        node.tick_realtime(k, TickTiming::default());
        drain();
    }
    let (mut counted, mut freed) = (0, 0);
    let mut commands = 0;
    let mut braked = false;
    SIZES.store(0, Ordering::Relaxed);
    for k in 100..1100 {
        // Ticks 500..510 lose the plant samples: safe state, then resume.
        feed(k, !(500..510).contains(&k));
        let (a0, f0) = (
            ALLOCS.load(Ordering::Relaxed),
            FREES.load(Ordering::Relaxed),
        );
        SIZES.store(0, Ordering::Relaxed);
        node.tick_realtime(
            k,
            TickTiming {
                wake_ns: ahc_rt::now_ns(),
                ..Default::default()
            },
        );
        counted += ALLOCS.load(Ordering::Relaxed) - a0;
        freed += FREES.load(Ordering::Relaxed) - f0;
        assert!(
            SIZES.load(Ordering::Relaxed).count_ones() <= 1,
            "tick {k}: allocations of more than one size"
        );
        let (n, last) = drain();
        commands += n;
        braked |= last.is_some_and(|c| c.brake_request == 1);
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
    assert!(!node.safe_state, "and the fresh ones must have ended it");

    // Lockstep ticks too.
    let stop = ahc_rt::StopFlag::install().unwrap();
    let mut counted = 0;
    for k in 1100..1600 {
        feed(k, true);
        let before = ALLOCS.load(Ordering::Relaxed);
        node.tick_lockstep(k, &stop).unwrap();
        counted += ALLOCS.load(Ordering::Relaxed) - before;
        drain();
    }
    assert_eq!(
        counted,
        2 * 500,
        "allocations in 500 lockstep ticks beyond iceoryx2's one per sample"
    );
}
