//! The closed-loop check (ahc_task::check) passes every shipped controller and refuses retunes
//! that are inside the parameter domains but do not settle (issue 15: ADRC and PID alike).

use ahc_config::{ConfigDir, load_controller, load_plant};
use ahc_control::{Controller, StabilityPolicy};
use ahc_task::check::{UnstableLoop, closed_loop};

fn cfg() -> ConfigDir {
    ConfigDir::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../config"))
}

fn shipped(name: &str) -> Controller {
    load_controller(
        &cfg().resolve("controllers", name).unwrap(),
        StabilityPolicy::Refuse,
    )
    .unwrap()
    .controller
}

#[test]
fn every_shipped_controller_passes() {
    let plant = load_plant(&cfg().plant_file()).unwrap();
    for name in ["adrc", "adrc-start", "pid-no-overshoot", "pid-overshoot"] {
        let c = closed_loop(&plant, &shipped(name));
        println!("{name}: {c:?}");
        assert!(c.is_ok(), "{name}: {c:?}");
    }
}

/// Retunes inside every parameter domain (ADRC and PID), with what the check gave on this plant
/// before the winch's trips were part of it (issue 25). The last two were admitted then (ζ 68.0 %,
/// 79.6 %): the drum passes 1.1 n_max on the sine (0.39 s, 4.3 s in): refused for that now.
const REFUSED: [(&str, &str, f64); 8] = [
    ("pid-overshoot", "middle.kd", 1e-3), // ζ −531 %
    ("pid-overshoot", "middle.kd", 1.0),  // ζ −5329 %
    ("pid-overshoot", "outer.kd", 1e4),   // ζ −102 %
    ("adrc", "outer.b0", 300.0),          // ζ −14.6 %
    ("adrc", "middle.b0", 1e4),           // ζ −3789 %
    ("adrc", "inner.c", 100.0),           // ζ −28 131 %
    ("pid-overshoot", "inner.kd", 1.0),   // ζ 68.0 %, an overspeed trip
    ("adrc", "outer.h1", 1e-5),           // ζ 79.6 %, an overspeed trip
];

/// Poor or odd tunings that still settle: admitted (the check is for stability, not merit).
const ADMITTED: [(&str, &str, f64); 4] = [
    ("pid-overshoot", "inner.kp", 1e7), // ζ 93.7 % (the valve limit and slew bound it)
    ("pid-overshoot", "outer.kp", 0.0), // ζ 79.7 %
    ("adrc", "outer.c", 1e3),           // ζ 67.8 %
    ("adrc", "middle.c", 100.0),        // ζ 76.4 %
];

#[test]
fn retunes_that_do_not_settle_are_refused_and_poor_ones_admitted() {
    let plant = load_plant(&cfg().plant_file()).unwrap();
    for (name, param, value) in REFUSED.into_iter().chain(ADMITTED) {
        let c = shipped(name).with_param(param, value).unwrap();
        let r = closed_loop(&plant, &c);
        println!("{name}.{param} = {value}: {r:?}");
        if REFUSED.contains(&(name, param, value)) {
            // (Since issue 25 the check runs the candidate with the winch's trips on: one that
            // runs the drum past 1.1 n_max or slackens the rope is refused for that first.)
            assert!(
                matches!(
                    r,
                    Err(UnstableLoop::Amplifies(_)
                        | UnstableLoop::Grows(_)
                        | UnstableLoop::Tripped { .. })
                ),
                "{name}.{param} = {value}: {r:?}"
            );
        } else {
            assert!(r.is_ok(), "{name}.{param} = {value}: {r:?}");
        }
    }
}
