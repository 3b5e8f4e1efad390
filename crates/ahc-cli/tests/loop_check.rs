//! The closed-loop check (ahc_task::check) passes every shipped controller and refuses retunes
//! that are inside the parameter domains but do not settle (issue 15: ADRC and PID alike).

use ahc_config::{ConfigDir, load_controller, load_plant};
use ahc_control::{Controller, StabilityPolicy};
use ahc_task::check::{
    Admission, Bounds, NotAdmitted, Start, StartedAt, UnstableLoop, closed_loop, closed_loop_from,
};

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
const ADMITTED: [(&str, &str, f64); 3] = [
    ("pid-overshoot", "inner.kp", 1e7), // ζ 93.7 % (the valve limit and slew bound it)
    ("pid-overshoot", "outer.kp", 0.0), // ζ 79.7 %
    ("adrc", "outer.c", 1e3),           // ζ 67.8 %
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

/// Retunes that settle from rest but not from a state an earlier law may leave the winch in
/// (issue 25, item 3): the drum at the governor's speed, inside the envelope. Admitted before
/// the check had those starts (the first was in `ADMITTED`, ζ 76.4 % from rest); with them,
/// ζ −20.5 %, −19.9 %, −103.5 % from the edge named.
const REFUSED_FROM_THE_EDGES: [(&str, &str, f64, StartedAt); 3] = [
    ("adrc", "middle.c", 100.0, StartedAt::HaulingIn),
    ("adrc", "outer.b0", 100.0, StartedAt::PayingOut),
    ("adrc", "outer.eso_bandwidth", 5.0, StartedAt::PayingOut),
];

#[test]
fn a_law_that_settles_only_from_rest_is_refused() {
    let plant = load_plant(&cfg().plant_file()).unwrap();
    let admission = Admission::for_plant(&plant);
    for (name, param, value, edge) in REFUSED_FROM_THE_EDGES {
        let c = shipped(name).with_param(param, value).unwrap();
        assert!(closed_loop(&plant, &c).is_ok(), "{name}.{param} = {value}");
        let r = admission.admit(&c);
        println!("{name}.{param} = {value}: {r:?}");
        assert!(
            matches!(r, Err(NotAdmitted::Unstable { from, .. }) if from == edge),
            "{name}.{param} = {value}: {r:?}"
        );
    }
}

/// Every shipped controller is admitted from rest and the edges; from the envelope's edges
/// with the bounds off (the law alone) the ADRCs overspeed hauling in: the bounds are part of
/// what is checked there, and why.
#[test]
fn the_shipped_bank_is_admitted_from_the_edges_inside_the_envelope() {
    let plant = load_plant(&cfg().plant_file()).unwrap();
    let admission = Admission::for_plant(&plant);
    for name in [
        "adrc",
        "adrc-ff",
        "adrc-start",
        "pid-no-overshoot",
        "pid-overshoot",
    ] {
        let c = shipped(name);
        assert!(
            admission.admit(&c).is_ok(),
            "{name}: {:?}",
            admission.admit(&c)
        );
    }
    let [_, hauling_in] = Start::edges(&plant);
    let alone = closed_loop_from(&plant, &shipped("adrc"), &hauling_in, Bounds::Off);
    assert!(
        matches!(
            alone,
            Err(UnstableLoop::Tripped {
                cause: "overspeed",
                ..
            })
        ),
        "{alone:?}"
    );
}

/// A change asked for now is checked from the winch's state now: from the equilibrium's
/// sensor view it is the check from rest inside the envelope; from a state that reads like the
/// hauling-in edge it refuses what the edge refuses.
#[test]
fn a_change_now_is_checked_from_the_state_now() {
    let plant = load_plant(&cfg().plant_file()).unwrap();
    let admission = Admission::for_plant(&plant);
    let eq = plant.outputs(&plant.equilibrium());
    let valve = plant.equilibrium_current_a();
    let p = |winch_speed_rad_s| ahc_task::PlantIn {
        payout_m: eq.payout_m,
        winch_speed_rad_s,
        piston_m: eq.piston_m,
        tension_n: eq.tension_n,
        ..Default::default()
    };
    let at_rest = Start::plant_in(&plant, &p(0.0), valve);
    let c = shipped("adrc").with_param("middle.c", 100.0).unwrap();
    let now = admission.admit_now(&c, &at_rest).unwrap();
    let from_rest = closed_loop_from(&plant, &c, &Start::equilibrium(&plant), Bounds::On).unwrap();
    assert_eq!(now, from_rest);
    let [_, edge] = Start::edges(&plant);
    let hauling = Start::plant_in(&plant, &p(edge.x.omega), valve);
    let r = admission.admit_now(&c, &hauling);
    assert!(
        matches!(
            r,
            Err(NotAdmitted::Unstable {
                from: StartedAt::Now,
                ..
            })
        ),
        "{r:?}"
    );
    assert!(
        r.unwrap_err()
            .to_string()
            .ends_with("started from the winch's state now")
    );
}
