//! Issue 29: the load on a vessel. The sheave's true heave is what the load moves with; the
//! modelled unit reports heave at the sheave (its lever-arm setting), and the naive twin of each
//! run (the MRU's own heave used at the sheave) shows what the geometry is worth.

use ahc_case::{Case, Options};
use ahc_config::ConfigDir;
use ahc_heave::HeaveSpec;
use ahc_heave::vessel::{Point, Slew};
use ahc_report::record::RunRecord;
use std::path::PathBuf;

fn cfg() -> ConfigDir {
    ConfigDir::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../config"))
}

fn out(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("ahc-vessel-{}-{name}", std::process::id()))
}

/// `scenario` under `controller`, its vessel edited by `edit`.
fn run(
    scenario: &str,
    controller: &str,
    edit: impl FnOnce(&mut ahc_heave::VesselSpec),
) -> RunRecord {
    let mut case = Case::load(&cfg(), &Options::default(), scenario, controller).unwrap();
    let HeaveSpec::Vessel(v) = &mut case.truth.spec else {
        panic!("{scenario} has no vessel")
    };
    edit(v);
    let dir = out(&format!("{scenario}-{controller}"));
    let (record, _) = case.run(&dir, ahc_plant::Integrator::default()).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    record
}

fn scores(r: &RunRecord) -> (f64, f64) {
    let s = r.scores.as_ref().unwrap();
    (s.zeta.unwrap(), s.delta_max_m.unwrap())
}

/// Head seas, the sheave 20 m aft and 15 m off the centreline: through the modelled unit the
/// feedforward ADRC compensates ≥ 95 % of the sheave's motion; the MRU's own heave used there
/// instead leaves most of it (pitch moves the sheave twice as much as the heave does).
#[test]
fn head_seas_are_compensated_at_the_sheave_and_not_at_the_mru() {
    let r = run("vessel-head", "adrc-ff", |_| {});
    let (zeta, delta) = scores(&r);
    let v = r.vessel.as_ref().unwrap();
    let naive = v.naive_zeta.unwrap();
    println!("vessel-head adrc-ff: zeta {zeta:.4}, Δmax {delta:.4} m; naive zeta {naive:.4}");
    assert!(zeta >= 0.95, "zeta {zeta}");
    assert!(naive < 0.5, "naive zeta {naive}");
    assert!(v.lever_arm == "receiver" && v.sheave_m == [-20.0, -15.0, 20.0]);
}

/// A crane that slews its sheave from 5 m to 15 m outboard while compensating (quartering seas,
/// so that roll and pitch both move it, over 20 s from t = 100 s) moves the load less than 10 mm
/// beyond the larger Δmax of the runs with the sheave held at either end.
#[test]
fn a_slew_of_the_sheave_moves_the_load_no_more_than_its_ends() {
    let at = |y_m: f64| Point {
        x_m: -20.0,
        y_m,
        z_m: 20.0,
    };
    let held = |y_m: f64| scores(&run("vessel-quartering", "adrc-ff", |v| v.sheave = at(y_m))).1;
    let (near, far) = (held(-5.0), held(-15.0));
    let slewed = run("vessel-quartering", "adrc-ff", |v| {
        v.sheave = at(-5.0);
        v.slews = vec![Slew {
            at_s: 100.0,
            duration_s: 20.0,
            to: at(-15.0),
        }];
    });
    let (zeta, delta) = scores(&slewed);
    println!("Δmax held at 5 m {near:.4}, at 15 m {far:.4}, slewed {delta:.4} m (zeta {zeta:.4})");
    assert!(
        delta < near.max(far) + 0.010,
        "{delta} against {near} / {far}"
    );
}

// Issue 30: the load lowered through the water on a rope whose stiffness is EA/L.

/// The columns `names` of a run folder's trace, row by row.
fn columns(dir: &std::path::Path, names: &[&str]) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(dir.join("trace.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let at: Vec<usize> = names
        .iter()
        .map(|n| header.iter().position(|h| h == n).unwrap())
        .collect();
    lines
        .map(|l| {
            let f: Vec<f64> = l.split(',').map(|v| v.parse().unwrap()).collect();
            at.iter().map(|&i| f[i]).collect()
        })
        .collect()
}

/// `lower`: from 10 m to 98 m at 0.3 m/s, the last 2 m at 0.05 m/s, held at 100 m, hoisted 20 m,
/// in the sea-mru sea. Held at 100 m the load stays within 95 % of the heave of its trajectory
/// (the static stretch of 100 m of rope included); the rope is never slack (≥ 10 % of the static
/// tension) over the whole run; and the load ends where the operator put it.
#[test]
fn a_load_lowered_to_100_m_is_compensated_there_and_the_rope_stays_taut() {
    let case = Case::load(&cfg(), &Options::default(), "lower", "adrc-ff").unwrap();
    assert_eq!(case.operations.len(), 3);
    let dir = out("lower");
    case.run(&dir, ahc_plant::Integrator::default()).unwrap();
    let rows = columns(
        &dir,
        &[
            "t_s",
            "heave_m",
            "load_m",
            "tension_n",
            "payout_set_m",
            "load_set_m",
        ],
    );
    std::fs::remove_dir_all(&dir).ok();
    let held: Vec<&Vec<f64>> = rows
        .iter()
        .filter(|r| (375.0..430.0).contains(&r[0]))
        .collect();
    assert!(
        held.iter().all(|r| (r[4] - 90.0).abs() < 1e-9),
        "not at 100 m of wire"
    );
    let rms = |f: &dyn Fn(&Vec<f64>) -> f64| {
        (held.iter().map(|r| f(r).powi(2)).sum::<f64>() / held.len() as f64).sqrt()
    };
    let zeta = 1.0 - rms(&|r| r[2] + r[5]) / rms(&|r| r[1]);
    assert!(zeta >= 0.95, "ζ at 100 m {:.2} %", 100.0 * zeta);
    // The static tension at 10 m: the block's weight in water and 10 m of rope.
    let static_n = (1000.0 - 1025.0 * 0.127) * 9.81 + 9.1 * 10.0;
    let t_min = rows.iter().map(|r| r[3]).fold(f64::INFINITY, f64::min);
    assert!(t_min >= 0.1 * static_n, "slack: {t_min:.0} N");
    let last = rows.last().unwrap();
    assert!(
        (last[4] - 70.0).abs() < 1e-9,
        "ends at {} m of payout",
        last[4]
    );
    assert!((last[2] + last[5]).abs() < 0.05, "{:?}", last);
}

/// Issue 30 item 2, the IMCA case: neither a disengage nor an engage moves the load beyond the
/// sea's own motion. The paper's sea under the feedforward ADRC, disengaged at ten wave phases
/// and engaged again 12 s later: through each 3 s blend and after it, the load's distance from
/// its trajectory stays within 5 mm of the larger of the heave's own motion (disengaged, the load
/// moves with the sheave) and the load's in the run that never disengaged (the compensation's own
/// error): nothing creeps or snaps back past them. Once engaged again it is compensated as well as
/// that run.
#[test]
fn engage_and_disengage_never_move_the_load_past_the_seas_own_motion() {
    use ahc_task::operate::OpCommand;
    let rows_of = |ops: Vec<(u64, OpCommand)>, name: &str| {
        let mut case = Case::load(&cfg(), &Options::default(), "sea", "adrc-ff").unwrap();
        case.scenario.duration_s = 70.0;
        case.operations = ops;
        let dir = out(name);
        case.run(&dir, ahc_plant::Integrator::default()).unwrap();
        let rows = columns(&dir, &["t_s", "heave_m", "load_m", "load_set_m"]);
        std::fs::remove_dir_all(&dir).ok();
        rows
    };
    // (A stop at rest: its trace has the operator's columns, as the others'.)
    let never = rows_of(vec![(1, OpCommand::Stop)], "never");
    let mut rng = 0x9e37_79b9_7f4a_7c15_u64;
    for i in 0..10 {
        // A phase of the sea's 8 s peak period, from 30 s on.
        rng = rng.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
        let off_k = 30_000 + (rng >> 33) % 8_000;
        let on_k = off_k + 12_000;
        let rows = rows_of(
            vec![(off_k, OpCommand::Disengage), (on_k, OpCommand::Engage)],
            &format!("phase-{i}"),
        );
        let past = rows[off_k as usize..]
            .iter()
            .zip(&never[off_k as usize..])
            .map(|(r, n)| (r[2] + r[3]).abs() - r[1].abs().max((n[2] + n[3]).abs()))
            .fold(f64::NEG_INFINITY, f64::max);
        println!(
            "phase {i} (off at tick {off_k}): {:.2} mm past the sea",
            1e3 * past
        );
        assert!(
            past <= 0.005,
            "phase {i}: the load {:.1} mm past the sea",
            1e3 * past
        );
        // Engaged again (after its blend and 2 s more), as the run that never let go.
        let rms = |rows: &[Vec<f64>]| {
            let from = (on_k + 5_000) as usize;
            let s: f64 = rows[from..].iter().map(|r| (r[2] + r[3]).powi(2)).sum();
            (s / (rows.len() - from) as f64).sqrt()
        };
        let (again, all_along) = (rms(&rows), rms(&never));
        assert!(
            again <= all_along + 0.002,
            "phase {i}: engaged again {:.1} mm RMS, all along {:.1} mm",
            1e3 * again,
            1e3 * all_along
        );
    }
}

/// Issue 30 item 4: `lower-land`'s load, its seabed raised to 14 m so that the test is short:
/// lowered from 10 m in the sea-mru sea, the last 2 m at 0.05 m/s, landed, held, lifted off
/// and hoisted. The touchdown is found from the tension and the task swaps to the constant-
/// tension law: the load lands at ≤ 0.1 m/s; landed, the tension stays within ±5 % of its
/// set-point (0.6 of the block's weight in water, and the rope's); a `lower`, a deeper `goto` and
/// a `disengage` asked of the landed load are refused (the set-point never leaves the landed
/// one until the hoist); the rope is never slack (≥ 10 % of its static tension); the hoist
/// lifts it off and brings it to 11 m of wire, compensated.
#[test]
fn a_load_landed_on_the_seabed_is_held_at_constant_tension_and_lifted_off() {
    use ahc_task::operate::OpCommand;
    let mut case = Case::load(&cfg(), &Options::default(), "lower-land", "adrc-ff").unwrap();
    let mut p = case.plant.params().clone();
    let seabed = p.subsea.seabed.as_mut().unwrap();
    seabed.depth_m = 14.0;
    case.plant = ahc_plant::Plant::new(p).unwrap();
    // A wire-out more than 2 m past the seabed's depth is refused before anything lands.
    let limits = ahc_task::operate::Operating::for_plant(&case.plant);
    assert!(matches!(
        limits.admit(OpCommand::Goto(16.5, 0.05)),
        Err(ahc_task::operate::OpRefusal::OutOfRange { max: 16.0, .. })
    ));
    case.scenario.duration_s = 130.0;
    case.operations = vec![
        (25_000, OpCommand::Goto(11.9, 0.3)),
        (40_000, OpCommand::Goto(15.0, 0.05)),
        (95_000, OpCommand::Lower(0.1)),
        (95_500, OpCommand::Goto(16.0, 0.1)),
        (96_000, OpCommand::Disengage),
        (100_000, OpCommand::Goto(11.0, 0.2)),
    ];
    let dir = out("lower-land");
    case.run(&dir, ahc_plant::Integrator::default()).unwrap();
    let names = [
        "t_s",
        "load_m",
        "tension_n",
        "payout_set_m",
        "tension_set_n",
    ];
    let rows = columns(&dir, &names);
    // The report page draws the depth, the tension with the set-point, and marks the mode.
    let page = std::fs::read_to_string(ahc_report::page::write_report(&dir).unwrap()).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    for what in [
        "the load's depth",
        "constant-tension set-point",
        "landed",
        "lifted off",
    ] {
        assert!(page.contains(what), "the report has no {what}");
    }
    let landed = rows.iter().position(|r| r[4] > 0.0).expect("never landed");
    let lifted = landed
        + rows[landed..]
            .iter()
            .position(|r| r[4] == 0.0)
            .expect("never lifted");
    println!(
        "landed at {} s, lifted off at {} s",
        rows[landed][0], rows[lifted][0]
    );
    assert!((80.0..100.0).contains(&rows[landed][0]));
    assert!((100.0..105.0).contains(&rows[lifted][0]));
    // The load's rest on the seabed (its earth-frame height, m from its start), and the speed
    // with which it reached it.
    let bottom = rows[landed + 5_000][1];
    let touch = rows[..landed]
        .iter()
        .position(|r| r[1] <= bottom + 1e-3)
        .unwrap();
    let speed = (rows[touch - 1][1] - rows[touch][1]) / 1e-3;
    println!("touchdown at {} s, {speed:.3} m/s", rows[touch][0]);
    assert!(speed <= 0.1, "landed at {speed:.3} m/s");
    // Held: within ±5 % of the set-point (ramped from the tension measured to the landed one)
    // from 1 s after the swap, and at the landed set-point until the hoist, through the three
    // requests refused.
    let set = rows[landed + 10_000][4];
    let static_n = |wire: f64| (1000.0 - 1025.0 * 0.127) * 9.81 + 9.1 * wire;
    assert!(
        (set - (0.6 * static_n(0.0) + 9.1 * 14.0)).abs() < 100.0,
        "{set}"
    );
    let worst = |from: usize| {
        rows[from..100_000]
            .iter()
            .map(|r| (r[2] / r[4] - 1.0).abs())
            .fold(0.0, f64::max)
    };
    let (swap, held) = (worst(landed), worst(landed + 1_000));
    println!(
        "held within {:.2} % of {set:.0} N from 1 s after the swap, {:.2} % from the swap",
        100.0 * held,
        100.0 * swap
    );
    // (On 14 m of rope the drum's payout at the swap undershoots the tension by 6.5 % for a
    // few ticks; on lower-land's 100 m by 3.8 %: BENCHMARKS.)
    assert!(held <= 0.05 && swap <= 0.1, "{held} {swap}");
    assert!(rows[landed + 10_000..100_000].iter().all(|r| r[4] == set));
    let t_min = rows.iter().map(|r| r[2]).fold(f64::INFINITY, f64::min);
    assert!(t_min >= 0.1 * static_n(10.0), "slack: {t_min:.0} N");
    // Hoisted to 11 m of wire, off the bottom and compensated.
    let last = rows.last().unwrap();
    assert!((last[3] - 1.0).abs() < 1e-9, "{last:?}");
    assert!(last[1] > bottom + 2.5, "{last:?}");
}

/// A controller restarted into a running group with the load lowered 80 m (the operator's
/// profile of the new process starts at 0): it resumes where the drum is, the winch-speed
/// set-point stays near rest instead of hauling the load 80 m back up at the governor's speed;
/// and with a landed load's tension it resumes at constant tension.
#[test]
fn a_restarted_controller_resumes_where_the_drum_is_not_at_the_start() {
    use ahc_task::{HeaveIn, Input, Motion, PlantIn};
    let case = Case::load(&cfg(), &Options::default(), "lower", "adrc-ff").unwrap();
    let plant = &case.plant;
    let law = case.controller.as_ref().unwrap().controller.clone();
    let mut y = plant.outputs(&plant.equilibrium());
    y.payout_m = 80.0;
    y.tension_n = plant.static_tension_n(90.0);
    let run = |y: ahc_plant::PlantOutputs| {
        let start = ahc_task::equilibrium_operating_point(plant);
        let cfg = ahc_task::TaskConfig::for_plant(plant, ahc_task::DEFAULT_STALE_TICKS);
        let mut task = ahc_task::ControllerTask::new(vec![law.clone()], &start, cfg, vec![]);
        task.start_safe();
        let mut fastest = 0.0f64;
        for k in 0..3_000 {
            let h = HeaveIn {
                seq: k,
                heave: Motion::default(),
                ..HeaveIn::default()
            };
            let c = task.tick(
                k,
                Input::Admitted(h),
                Input::Admitted(PlantIn::sensed(k, &y)),
            );
            fastest = fastest.max(c.winch_speed_ref_rad_s.abs());
        }
        (task.operator_payout_m(), fastest, task.tension_set_n())
    };
    let (payout, fastest, set) = run(y);
    assert!((payout - 80.0).abs() < 1e-9, "{payout}");
    assert!(fastest < 1.0, "the set-point reached {fastest} rad/s");
    assert_eq!(set, 0.0);
    // Landed: 0.6 of the block's weight left on the rope.
    y.tension_n = 9.1 * 90.0 + 0.4 * (1000.0 - 1025.0 * 0.127) * 9.81;
    let (_, _, set) = run(y);
    assert!(set > 0.0, "not taken for landed");
}
