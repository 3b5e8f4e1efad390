//! A live slew of the sheave (`ahc ctl set sheave.*`, taken in by mru-feeder between the ticks of
//! its 1 kHz loop) allocates nothing: the schedules reserve room for `LIVE_SLEWS` at the start,
//! and a slew that has run leaves them.
//! Counted with a global allocator that counts, on this thread only.

use ahc_alloc_count::on_this_thread;
use ahc_heave::source::{HeaveSource, Sensor};
use ahc_heave::vessel::{Hull, LIVE_SLEWS, Point, Slew};
use ahc_heave::{HeaveConfig, HeaveGenerator, HeaveSpec, JonswapSpec, LeverArm, Scale, VesselSpec};

#[global_allocator]
static A: ahc_alloc_count::Counting = ahc_alloc_count::Counting;

#[test]
fn live_slews_of_the_sheave_allocate_nothing() {
    let vessel = VesselSpec {
        sea: JonswapSpec::new(1.0, 8.0, 1),
        hull: Hull {
            length_m: 90.0,
            beam_m: 20.0,
            draught_m: 6.0,
            block_coefficient: 0.7,
            roll_period_s: 11.6,
            roll_damping_ratio: 0.1,
        },
        speed_m_s: 0.0,
        wave_heading_deg: 180.0,
        mru: Point::default(),
        sheave: Point {
            x_m: -20.0,
            y_m: -15.0,
            z_m: 20.0,
        },
        slews: Vec::new(),
        lever_arm: LeverArm::Receiver,
        rao: None,
    };
    let g = HeaveGenerator::new(&HeaveConfig {
        spec: HeaveSpec::Vessel(Box::new(vessel)),
        scale: Scale::Factor(1.0),
        fade_in_s: 0.0,
        duration_s: 10.0,
        tick_s: 1e-3,
    })
    .unwrap();
    let mut s: HeaveSource = HeaveSource::new(Some(g), Sensor::Ideal, 1e-3).unwrap();
    s.tick();
    let before = on_this_thread();
    // Three times the room: each has run before the next (0.1 s), and leaves the schedule.
    for i in 0..3 * LIVE_SLEWS {
        let y_m = if i % 2 == 0 { -5.0 } else { -15.0 };
        let slew = Slew {
            at_s: 0.0,
            duration_s: 0.1,
            to: Point {
                y_m,
                ..Point::default()
            },
        };
        assert!(s.slew_sheave(slew).is_ok());
        for _ in 0..100 {
            std::hint::black_box(s.tick());
        }
    }
    assert_eq!(on_this_thread() - before, 0);
}
