//! The three FMUs' steps allocate nothing after the start: the heave, the controller and the
//! winch stepped in the group's order through `Instance` (the safe side of the C functions),
//! an operator's request taken among them. Counted with a global allocator that counts; the one
//! test of this binary, so that nothing else allocates while it counts.

use ahc_fmu::{Instance, Kind, STEP_S};
use std::path::Path;

#[global_allocator]
static A: ahc_alloc_count::Counting = ahc_alloc_count::Counting;

fn started(kind: Kind) -> Instance {
    let config = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config");
    let mut i = Instance::new(kind, &config).expect("instance");
    i.setup(0.0, Some(20.0)).expect("setup");
    i.enter_initialisation().expect("init");
    i.exit_initialisation().expect("start");
    i
}

/// The references of `names` in `i`.
fn refs<const N: usize>(i: &Instance, names: [&str; N]) -> [u32; N] {
    names.map(|n| i.vr(n).expect(n))
}

#[test]
fn the_fmus_steps_allocate_nothing() {
    let (mut heave, mut ctl, mut winch) = (
        started(Kind::Heave),
        started(Kind::Controller),
        started(Kind::Winch),
    );
    let h_out = refs(&heave, ["heave_m", "heave_rate_m_s", "heave_acc_mid_m_s2"]);
    let h_meas = refs(
        &heave,
        [
            "measured_heave_m",
            "measured_heave_rate_m_s",
            "measured_heave_acc_m_s2",
        ],
    );
    let w_out = refs(
        &winch,
        ["payout_m", "winch_speed_rad_s", "piston_m", "tension_n"],
    );
    let c_heave = refs(&ctl, ["heave_m", "heave_rate_m_s", "heave_acc_m_s2"]);
    let c_sensors = refs(
        &ctl,
        ["payout_m", "winch_speed_rad_s", "piston_m", "tension_n"],
    );
    let [valve] = refs(&ctl, ["valve_a"]);
    let [brake, tick] = refs(&ctl, ["brake_request", "command_tick"]);
    let [request, kind] = refs(&ctl, ["operator_request", "operator_kind"]);
    let [speed] = refs(&ctl, ["operator_speed_m_s"]);
    let w_in = refs(
        &winch,
        ["valve_a", "heave_m", "heave_rate_m_s", "heave_acc_mid_m_s2"],
    );
    let [w_brake, w_tick] = refs(&winch, ["brake_request", "command_tick"]);
    let (mut counted, mut from) = (0, 0);
    for k in 0..12_000u64 {
        if k == 2_000 {
            from = ahc_alloc_count::allocations();
        }
        if k == 5_000 {
            ctl.set_integer(kind, 1).expect("kind");
            ctl.set_real(speed, 0.05).expect("speed");
            ctl.set_integer(request, 1).expect("request");
        }
        let t = k as f64 * STEP_S;
        for (from, to) in h_meas.iter().zip(c_heave) {
            ctl.set_real(to, heave.get_real(*from).expect("heave"))
                .expect("set");
        }
        for (from, to) in w_out.iter().zip(c_sensors) {
            ctl.set_real(to, winch.get_real(*from).expect("sensor"))
                .expect("set");
        }
        assert!(ctl.do_step(t, STEP_S).expect("controller").is_none());
        let truth = h_out.map(|r| heave.get_real(r).expect("truth"));
        let command = [
            ctl.get_real(valve).expect("valve"),
            truth[0],
            truth[1],
            truth[2],
        ];
        for (to, x) in w_in.iter().zip(command) {
            winch.set_real(*to, x).expect("set");
        }
        winch
            .set_integer(w_brake, ctl.get_integer(brake).expect("brake"))
            .expect("set");
        winch
            .set_integer(w_tick, ctl.get_integer(tick).expect("tick"))
            .expect("set");
        winch.do_step(t, STEP_S).expect("winch");
        heave.do_step(t, STEP_S).expect("heave");
        counted = ahc_alloc_count::allocations() - from;
    }
    let [payout_set] = refs(&ctl, ["payout_set_m"]);
    assert!(
        ctl.get_real(payout_set).expect("payout") > 0.2,
        "the lowering ran"
    );
    assert_eq!(counted, 0, "allocations in 10 000 steps of the three FMUs");
}
