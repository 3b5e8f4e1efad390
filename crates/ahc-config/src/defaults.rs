//! The defaults as code: what `config/default.toml` and `config/plant.toml` hold (without their
//! comments). `--print-default-config` prints these; a test checks that the committed files say
//! the same, so neither can drift from the other.

use crate::raw;
use ahc_plant::{PlantParams, ValveModel};

/// The run file `ahc run` uses with no argument.
pub fn default_run() -> raw::RunFile {
    let rt = |core, fifo_priority, dma_latency, poll_idle| raw::ControllerRt {
        core: Some(core),
        fifo_priority: Some(fifo_priority),
        lock_memory: true,
        dma_latency,
        timer_slack_ns: Some(1),
        poll_idle,
    };
    raw::RunFile {
        scenario: "vessel-head".into(),
        controller: "adrc".into(),
        controllers: [
            "adrc",
            "adrc-start",
            "pid-no-overshoot",
            "pid-overshoot",
            "adrc-paper-table3",
        ]
        .map(String::from)
        .to_vec(),
        schedule: Vec::new(),
        fault: Vec::new(),
        plant: "plant.toml".into(),
        duration_s: Some(60.0),
        mode: crate::Mode::Realtime,
        prefix: String::new(),
        out: "runs/latest".into(),
        stale_ticks: ahc_task::DEFAULT_STALE_TICKS as u32,
        ride_through_s: ahc_task::DEFAULT_RIDE_THROUGH_S,
        connect_timeout_s: 10.0,
        heartbeat_timeout_s: 0.5,
        controller_rt: rt(1, 80, true, true),
        peers_rt: rt(0, 70, false, false),
        phases_us: raw::Phases {
            feeder: 0,
            controller: 200,
            plant: 500,
        },
        mru: None,
        mru_model: None,
        sim: None,
        remote: None,
        supervision: Default::default(),
    }
}

/// `plant.toml`: Table 2 of the paper and the values it does not give ([`PlantParams::table2`]).
pub fn default_plant() -> raw::Plant {
    let p = PlantParams::table2();
    // The proportional valve ignores omega_n and zeta; they are given so that switching to
    // `model = "second-order"` is a one-word change (100 Hz, ζ 0.7: a typical servo valve).
    let (model, omega_n, zeta) = match p.valve {
        ValveModel::Proportional => (raw::ValveKind::Proportional, Some(628.3), Some(0.7)),
        ValveModel::SecondOrder { omega_n, zeta } => {
            (raw::ValveKind::SecondOrder, Some(omega_n), Some(zeta))
        }
    };
    raw::Plant {
        d_max: p.d_max_m3_per_rev,
        n_max: p.n_max_rpm,
        i_jt: p.gear_ratio,
        r: p.drum_radius_m,
        p_s: p.p_s_pa,
        j_er: p.j_er_kg_m2,
        b_er: p.b_er,
        a_g: p.a_g_m2,
        x_gmax: p.x_gmax_m,
        m_g: p.m_g_kg,
        b_g: p.b_g_n_s_per_m,
        k_g: p.k_g_n_per_m,
        f_fg: p.f_fg_n,
        v_t: p.v_t_m3,
        beta_e: p.beta_e_pa,
        c_t: p.c_t,
        k_v: p.k_v,
        i_max: p.i_max_a,
        m_eq: p.m_eq_kg,
        k_l: p.k_l_n_per_m,
        c_l: p.c_l_n_s_per_m,
        rope_length: p.rope_length_m,
        g: p.g_m_s2,
        brake_delay: Some(p.brake_delay_s),
        brake_torque: Some(p.brake_torque_nm),
        t_min: Some(p.tension_min_n),
        t_max: Some(p.tension_max_n),
        window: Some(p.window_m),
        valve: raw::Valve {
            model,
            omega_n,
            zeta,
        },
        rope: None,
        water: None,
        seabed: None,
    }
}

/// Which default to print.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DefaultFile {
    Run,
    Plant,
}

/// The default as TOML, headed by a comment saying where its commented version is.
pub fn default_toml(which: DefaultFile) -> String {
    let (name, body) = match which {
        DefaultFile::Run => ("default.toml", toml::to_string(&default_run())),
        DefaultFile::Plant => ("plant.toml", toml::to_string(&default_plant())),
    };
    format!(
        "# The built-in default of config/{name} (that file has the same values, with comments).\n{}",
        body.unwrap_or_else(|e| format!("# cannot serialise: {e}\n"))
    )
}
