use super::*;
use ahc_control::StabilityPolicy;
use ahc_plant::PlantParams;

fn config() -> ConfigDir {
    ConfigDir::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../config"))
}

fn write(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ahc-config-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn shipped_plant_is_table2() {
    let plant = load_plant(&config().plant_file()).unwrap();
    assert_eq!(plant.params(), &PlantParams::table2());
}

#[test]
fn shipped_controllers_load_and_table3_is_refused() {
    let c = config();
    let names = c.names("controllers");
    assert!(names.len() >= 5, "{names:?}");
    for name in &names {
        let file = c.resolve("controllers", name).unwrap();
        let r = load_controller(&file, StabilityPolicy::Refuse);
        if name == "adrc-paper-table3" {
            let msg = r.unwrap_err().to_string();
            assert!(
                msg.contains("adrc-paper-table3.toml: outer: the discrete ESO is unstable"),
                "{msg}"
            );
            assert!(load_controller(&file, StabilityPolicy::Allow).is_ok());
        } else {
            let nc = r.unwrap_or_else(|e| panic!("{name}: {e}"));
            assert!(!nc.description.is_empty(), "{name} has no description");
        }
    }
}

#[test]
fn shipped_scenarios_load() {
    let c = config();
    for name in c.names("scenarios") {
        let file = c.resolve("scenarios", &name).unwrap();
        let s = load_scenario(&file, 1e-3).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(s.duration_s > s.eval_start_s);
    }
    let step = load_scenario(&c.resolve("scenarios", "step").unwrap(), 1e-3).unwrap();
    assert_eq!(step.step_at_s, Some(1.0));
}

#[test]
fn unknown_names_list_what_exists() {
    let msg = config()
        .resolve("controllers", "nope")
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("no controller named 'nope'")
            && msg.contains("adrc, adrc-ff, adrc-paper-table3"),
        "{msg}"
    );
}

fn plant_text() -> String {
    std::fs::read_to_string(config().plant_file()).unwrap()
}

#[test]
fn bad_files_name_file_key_and_reason() {
    let cases: Vec<(&str, String, &str)> = vec![
        (
            "neg-mass.toml",
            plant_text().replace("m_eq = 1000.0", "m_eq = -5.0"),
            "m_eq: must be > 0 (got -5)",
        ),
        (
            "unknown-key.toml",
            plant_text().replace("g = 9.81", "g = 9.81\nmass = 3"),
            "unknown field `mass`",
        ),
        (
            "wrong-type.toml",
            plant_text().replace("k_l = 1e6", "k_l = \"stiff\""),
            "k_l",
        ),
        (
            "heavy.toml",
            plant_text().replace("m_eq = 1000.0", "m_eq = 2000.0"),
            "the winch pulls at most",
        ),
        (
            "second-order.toml",
            plant_text()
                .replace("omega_n = 628.3 ", "")
                .replace("model = \"proportional\"", "model = \"second-order\""),
            "valve.omega_n: required",
        ),
    ];
    for (name, text, expect) in cases {
        let p = write(name, &text);
        let msg = load_plant(&p).unwrap_err().to_string();
        assert!(msg.contains(name), "{msg}");
        assert!(msg.contains(expect), "{name}: {msg}");
    }
    let adrc = std::fs::read_to_string(config().resolve("controllers", "adrc").unwrap()).unwrap();
    let cases: Vec<(&str, String, &str)> = vec![
        (
            "nan-b0.toml",
            adrc.replace("b0 = 1.6e7", "b0 = nan"),
            "middle.b0: must be a finite number",
        ),
        (
            "neg-limit.toml",
            adrc.replace("limit = 0.01\n\n[inner]", "limit = -0.01\n\n[inner]"),
            "middle.limit: must be > 0",
        ),
        (
            "no-gains.toml",
            adrc.replace("eso_bandwidth = 300.0\n", ""),
            "inner.eso_bandwidth: give either",
        ),
        (
            "zero-h.toml",
            adrc.replace("h = 0.001", "h = 0.0"),
            "h: must be a finite number > 0",
        ),
        (
            "unstable.toml",
            adrc.replace("eso_bandwidth = 300.0", "eso_bandwidth = 3000.0"),
            "inner: the discrete ESO is unstable",
        ),
        (
            "bad-kind.toml",
            adrc.replace("kind = \"adrc\"", "kind = \"lqr\""),
            "unknown variant `lqr`",
        ),
    ];
    for (name, text, expect) in cases {
        let p = write(name, &text);
        let msg = load_controller(&p, StabilityPolicy::Refuse)
            .unwrap_err()
            .to_string();
        assert!(msg.contains(name) && msg.contains(expect), "{name}: {msg}");
    }
    let cases: Vec<(&str, &str, &str)> = vec![
        (
            "no-file.toml",
            "duration_s = 10.0\n[heave]\nkind = \"recorded\"\nfile = \"missing.nmea\"\nformat = \"csv\"\n",
            "heave.file: cannot read",
        ),
        (
            "eval.toml",
            "duration_s = 10.0\neval_start_s = 20.0\n[heave]\nkind = \"still\"\n",
            "eval_start_s: must be before",
        ),
        (
            "period.toml",
            "duration_s = 10.0\n[heave]\nkind = \"sine\"\namplitude_m = 1.0\nperiod_s = -1.0\n",
            "heave.period_s: must be",
        ),
        (
            "extra.toml",
            "duration_s = 10.0\n[heave]\nkind = \"sine\"\namplitude_m = 1.0\nperiod_s = 1.0\nphase = 2\n",
            "unknown field `phase`",
        ),
        (
            "both.toml",
            "duration_s = 10.0\nscale = 2.0\ntarget_max_m = 1.0\n[heave]\nkind = \"still\"\n",
            "target_max_m: give either",
        ),
        (
            "tp.toml",
            "duration_s = 10.0\n[heave]\nkind = \"jonswap\"\nhs_m = 1.0\ntp_s = 0.0\nseed = 1\n",
            "heave.tp_s: must be",
        ),
        (
            "long.toml",
            "duration_s = 900.0\n[heave]\nkind = \"recorded\"\nfile = \"REC\"\nformat = \"nmea-psxn23\"\n",
            "recording",
        ),
    ];
    let rec = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../config/data/NBP1406_seap-2014-08-01.nmea"
    );
    for (name, text, expect) in cases {
        let p = write(name, &text.replace("REC", rec));
        let msg = load_scenario(&p, 1e-3).unwrap_err().to_string();
        assert!(msg.contains(name) && msg.contains(expect), "{name}: {msg}");
    }
}

#[test]
fn default_run_loads() {
    let run = load_run(&config().root.join("default.toml"), 1e-3).unwrap();
    assert_eq!(run.scenario.name, "vessel-head");
    assert_eq!(run.scenario.duration_s, 60.0);
    let paper = load_run(&config().root.join("paper.toml"), 1e-3).unwrap();
    assert_eq!(
        (paper.scenario.name.as_str(), paper.mode),
        ("seapath", Mode::Realtime)
    );
    assert_eq!(run.mode, Mode::Realtime);
    let text = std::fs::read_to_string(config().root.join("default.toml")).unwrap();
    let p = write(
        "run-bad-phase.toml",
        &text.replace("plant = 500", "plant = 100"),
    );
    // A copy outside config/ cannot find the scenarios: names are resolved beside the run file.
    let msg = load_run(&p, 1e-3).unwrap_err().to_string();
    assert!(msg.contains("no scenario named 'vessel-head'"), "{msg}");
    let p = config()
        .root
        .join("..")
        .join("target")
        .join("run-bad-phase.toml");
    let _ = std::fs::create_dir_all(p.parent().unwrap());
    let text = text
        .replace("plant = \"plant.toml\"", "plant = \"../config/plant.toml\"")
        .replace(
            "scenario = \"vessel-head\"",
            "scenario = \"../config/scenarios/vessel-head.toml\"",
        )
        .replace(
            "controller = \"adrc\"",
            "controller = \"../config/controllers/adrc.toml\"",
        );
    std::fs::write(&p, text.replace("plant = 500", "plant = 100")).unwrap();
    let msg = load_run(&p, 1e-3).unwrap_err().to_string();
    assert!(msg.contains("phases_us: must be ordered"), "{msg}");
}

/// Every run file shipped in config/ loads; the MRU ones carry what their comments say.
#[test]
fn shipped_run_files_load_with_their_mru_sections() {
    let root = config().root;
    let load = |n: &str| load_run(&root.join(n), 1e-3).unwrap_or_else(|e| panic!("{n}: {e}"));
    assert!(load("default.toml").mru.is_none());
    let udp = load("mru-udp.toml").mru.unwrap();
    assert!(matches!(udp.source, MruSource::Udp(a) if a.port() == 5602));
    assert_eq!(udp.resample, MruConfig::DEFAULT_RESAMPLE);
    assert_eq!(udp.limits, MruConfig::DEFAULT_LIMITS);
    assert!(matches!(
        load("mru-stdin.toml").mru.unwrap().source,
        MruSource::Stdin
    ));
    let scaled = load("mru-seapath.toml").mru.unwrap();
    let MruSource::File { replay, .. } = &scaled.source else {
        panic!("not a file source")
    };
    assert!((scaled.conditioning.scale * replay.peak_m - 0.374).abs() < 1e-12);
    assert_eq!(
        load("mru-seapath-unscaled.toml")
            .mru
            .unwrap()
            .conditioning
            .scale,
        1.0
    );
    // A live source cannot run in lockstep; a file can.
    let run = load("mru-udp.toml");
    assert!(
        run.check_mode(Mode::Lockstep)
            .unwrap_err()
            .to_string()
            .contains("mru.source")
    );
    assert!(load("mru-seapath.toml").check_mode(Mode::Lockstep).is_ok());
}

/// `base = "…"` lays a file over another, table by table.
#[test]
fn run_file_base_overlays_tables() {
    let root = config().root;
    let p = root.join("..").join("target").join("base-test.toml");
    let _ = std::fs::create_dir_all(p.parent().unwrap());
    let cfg = root.display().to_string();
    std::fs::write(
        &p,
        format!(
            "base = \"{cfg}/default.toml\"\nscenario = \"{cfg}/scenarios/sine.toml\"\ncontroller = \"{cfg}/controllers/adrc.toml\"\ncontrollers = [\"{cfg}/controllers/adrc.toml\"]\nplant = \"{cfg}/plant.toml\"\nstale_ticks = 5\n[controller_rt]\nfifo_priority = 60\n"
        ),
    )
    .unwrap();
    let run = load_run(&p, 1e-3).unwrap();
    assert_eq!(run.stale_ticks, 5);
    assert_eq!(run.controller_rt.fifo_priority, Some(60));
    // Keys of the table not overridden come from the base.
    assert_eq!(run.controller_rt.core, Some(1));
    assert_eq!(run.scenario.name, "sine");
    std::fs::write(&p, "base = \"base-test.toml\"\n").unwrap();
    let msg = load_run(&p, 1e-3).unwrap_err().to_string();
    assert!(msg.contains("base: more than 4 levels"), "{msg}");
}

/// The committed config/default.toml and config/plant.toml hold exactly the built-in defaults
/// (`--print-default-config`): same keys, same values, comments aside.
#[test]
fn committed_defaults_equal_the_built_in_ones() {
    for (which, file) in [
        (DefaultFile::Run, "default.toml"),
        (DefaultFile::Plant, "plant.toml"),
    ] {
        let committed: toml::Table =
            toml::from_str(&std::fs::read_to_string(config().root.join(file)).unwrap()).unwrap();
        let printed: toml::Table = toml::from_str(&default_toml(which)).unwrap();
        assert_eq!(committed, printed, "{file}");
    }
    // And what is printed loads as it is.
    let p = write("printed-plant.toml", &default_toml(DefaultFile::Plant));
    assert_eq!(load_plant(&p).unwrap().params(), &PlantParams::table2());
}

/// `[remote]`: off unless enabled; control only with mutual TLS on every endpoint; each refusal
/// names its key.
#[test]
fn remote_control_needs_tls_on_every_endpoint() {
    let root = config().root;
    let dir = root.join("..").join("target").join("remote-test");
    let _ = std::fs::create_dir_all(&dir);
    for f in ["ca.pem", "bridge.pem", "bridge-key.pem"] {
        std::fs::write(dir.join(f), "PEM").unwrap();
    }
    let cfg = root.display().to_string();
    let p = dir.join("run.toml");
    let load = |remote: &str| {
        std::fs::write(
            &p,
            format!(
                "base = \"{cfg}/default.toml\"\nscenario = \"{cfg}/scenarios/sine.toml\"\ncontroller = \"{cfg}/controllers/adrc.toml\"\ncontrollers = [\"{cfg}/controllers/adrc.toml\"]\nplant = \"{cfg}/plant.toml\"\n{remote}"
            ),
        )
        .unwrap();
        load_run(&p, 1e-3).map_err(|e| e.to_string())
    };
    assert_eq!(load("").unwrap().remote, None);
    assert_eq!(
        load("[remote]\nlisten = [\"tcp/0.0.0.0:7447\"]\n")
            .unwrap()
            .remote,
        None
    );
    let r = load("[remote]\nenabled = true\n").unwrap().remote.unwrap();
    assert_eq!(r.listen, ["tcp/127.0.0.1:7447"]);
    assert_eq!((r.live_every, r.control, r.tls), (5, false, None));
    let tls = "[remote.tls]\nca = \"ca.pem\"\ncert = \"bridge.pem\"\nkey = \"bridge-key.pem\"\n";
    let r = load(&format!(
        "[remote]\nenabled = true\nlisten = [\"tls/0.0.0.0:7448\"]\ncontrol = true\nlive_hz = 50\n{tls}"
    ))
    .unwrap()
    .remote
    .unwrap();
    assert!(r.control && r.live_every == 1);
    assert_eq!(r.tls.unwrap().ca, dir.join("ca.pem"));
    let bad: [(String, &str); 5] = [
        ("[remote]\nenabled = true\ncontrol = true\n".into(), "remote.control"),
        (
            format!("[remote]\nenabled = true\nlisten = [\"tls/0.0.0.0:7448\", \"tcp/0.0.0.0:7447\"]\ncontrol = true\n{tls}"),
            "remote.listen",
        ),
        ("[remote]\nenabled = true\nlisten = [\"udp/0.0.0.0:7447\"]\n".into(), "remote.listen[0]"),
        ("[remote]\nenabled = true\nlive_hz = 100\n".into(), "remote.live_hz"),
        (
            "[remote]\nenabled = true\n[remote.tls]\nca = \"none.pem\"\ncert = \"bridge.pem\"\nkey = \"bridge-key.pem\"\n".into(),
            "remote.tls.ca",
        ),
    ];
    for (remote, key) in &bad {
        let e = load(remote).unwrap_err();
        assert!(e.contains(key), "{key}: {e}");
    }
}

/// A refusal keeps its key as data, whichever library refused the value (ahc-plant, ahc-control,
/// ahc-heave), so a tool can point at the field without parsing the message.
#[test]
fn refusals_keep_their_key_as_data() {
    let key_of = |e: ConfigError| match e {
        ConfigError::Invalid { key, .. } => key,
        other => panic!("not a field error: {other}"),
    };
    let plant = std::fs::read_to_string(config().plant_file()).unwrap();
    let p = write("data-plant.toml", &plant.replace("m_eq = ", "m_eq = -"));
    assert_eq!(key_of(load_plant(&p).unwrap_err()), "m_eq");
    let adrc = std::fs::read_to_string(config().resolve("controllers", "adrc").unwrap()).unwrap();
    let p = write("data-adrc.toml", &adrc.replace("b0 = 1.6e7", "b0 = nan"));
    assert_eq!(
        key_of(load_controller(&p, StabilityPolicy::Refuse).unwrap_err()),
        "middle.b0"
    );
    let sea = std::fs::read_to_string(config().resolve("scenarios", "sea").unwrap()).unwrap();
    let p = write("data-sea.toml", &sea.replace("hs_m = ", "hs_m = -"));
    assert_eq!(key_of(load_scenario(&p, 1e-3).unwrap_err()), "heave.hs_m");
    // The unit's heave filter: an order without a period, an order it does not have, a period
    // out of range; and a good one read.
    let mru = std::fs::read_to_string(config().resolve("scenarios", "sea-mru").unwrap()).unwrap();
    for (extra, key) in [
        ("heave_filter_order = 2", "mru_model.heave_filter_order"),
        (
            "heave_filter_period_s = 25.0\nheave_filter_order = 3",
            "mru_model.heave_filter_order",
        ),
        (
            "heave_filter_period_s = 0.5",
            "mru_model.heave_filter_period_s",
        ),
    ] {
        let p = write("data-sea-mru.toml", &format!("{mru}\n{extra}\n"));
        assert_eq!(key_of(load_scenario(&p, 1e-3).unwrap_err()), key, "{extra}");
    }
    let p = write(
        "data-sea-mru.toml",
        &format!("{mru}\nheave_filter_period_s = 25.0\nheave_filter_order = 4\n"),
    );
    let m = load_scenario(&p, 1e-3).unwrap().measurement.unwrap().model;
    assert_eq!(
        m.heave_filter,
        Some(ahc_mru::model::HeaveFilterConfig {
            period_s: 25.0,
            order: 4
        })
    );
}

/// `poll_idle` keeps the loop's own CPU awake: without `core` there is none to keep.
#[test]
fn poll_idle_needs_a_core() {
    let rt = |core| raw::ControllerRt {
        core,
        fifo_priority: Some(80),
        lock_memory: true,
        dma_latency: true,
        timer_slack_ns: None,
        poll_idle: true,
    };
    let e = ahc_rt::RtConfig::try_from(&rt(None)).unwrap_err();
    assert_eq!(e.key, "poll_idle", "{e:?}");
    assert!(ahc_rt::RtConfig::try_from(&rt(Some(0))).unwrap().poll_idle);
}

/// A TSS1 recording in target/ (outside config/, names given as paths): `outliers` telegrams of
/// `outlier_m` at acquisition, then the paper's sine (0.5 m, 10 s) at 20 Hz for 70 s; the run
/// file that replays it (60 s).
fn replay_run(name: &str, outliers: usize, outlier_m: f64) -> PathBuf {
    let dir = config().root.join("..").join("target").join("replay-truth");
    std::fs::create_dir_all(&dir).unwrap();
    let telegram = |heave_m: f64| {
        ahc_mru::format_tss1(&ahc_mru::Tss1 {
            horizontal_acc_m_s2: 0.0,
            vertical_acc_m_s2: 0.0,
            heave_m,
            status: ahc_mru::Tss1Status {
                aiding: b'F',
                settled: true,
            },
            roll_deg: 0.0,
            pitch_deg: 0.0,
        })
    };
    let mut text: String = (0..outliers).map(|_| telegram(outlier_m)).collect();
    let w = std::f64::consts::TAU / 10.0;
    text.extend((0..1400).map(|i| telegram(0.5 * (w * i as f64 / 20.0).sin())));
    std::fs::write(dir.join(format!("{name}.tss1")), text).unwrap();
    let run = std::fs::read_to_string(config().root.join("default.toml"))
        .unwrap()
        .replace(
            "plant = \"plant.toml\"",
            "plant = \"../../config/plant.toml\"",
        )
        .replace(
            "scenario = \"vessel-head\"",
            "scenario = \"../../config/scenarios/mru.toml\"",
        )
        .replace(
            "controller = \"adrc\"",
            "controller = \"../../config/controllers/adrc.toml\"",
        )
        + &format!(
            "\n[mru]\nsource = \"file\"\nformat = \"tss1\"\nfile = \"{name}.tss1\"\nrate_hz = 20.0\n"
        );
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, run).unwrap();
    p
}

/// Issue 25, the third row: outliers at acquisition. Outside the heave range (49 m) the intake
/// refuses them and the record's truth is the sine alone; inside it (8 m) they are fixes, and
/// the truth they make accelerates as no vessel does: refused at load, the record and the time
/// named (it flew the simulated load 200 m before).
#[test]
fn a_record_truth_is_made_of_accepted_fixes_and_refused_if_no_vessel_moves_so() {
    let run = load_run(&replay_run("sine", 0, 0.0), 1e-3).unwrap();
    let peak = |run: &RunConfig| {
        let mut g = ahc_heave::HeaveGenerator::new(run.truth.as_ref().unwrap()).unwrap();
        (0..60_000)
            .map(|_| g.next_tick().measured.pos_m.abs())
            .fold(0.0, f64::max)
    };
    let clean = peak(&run);
    assert!((clean - 0.5).abs() < 0.01, "{clean}");
    let run = load_run(&replay_run("far", 3, 49.0), 1e-3).unwrap();
    assert!((peak(&run) - clean).abs() < 0.01, "{}", peak(&run));
    let msg = load_run(&replay_run("near", 3, 8.0), 1e-3)
        .unwrap_err()
        .to_string();
    println!("{msg}");
    assert!(
        msg.contains("mru.file")
            && msg.contains("near.tss1")
            && msg.contains("no vessel heaves so")
            && msg.contains("at t = 0."),
        "{msg}"
    );
}

/// `[[fault]]`: each one read into ticks; a bad one refused naming its entry and key; the group
/// refuses a run with faults (it does not play them), `ahc sim` takes it.
#[test]
fn faults_are_read_in_ticks_and_refused_by_the_group() {
    use ahc_task::fault::{Fault, FaultKind};
    let cfg = config().root.display().to_string();
    let head = format!(
        "base = \"{cfg}/default.toml\"\nscenario = \"{cfg}/scenarios/sine.toml\"\ncontroller = \"{cfg}/controllers/adrc.toml\"\ncontrollers = [\"{cfg}/controllers/adrc.toml\"]\nplant = \"{cfg}/plant.toml\"\nduration_s = 30.0\n"
    );
    let file = |faults: &str| write("faults.toml", &format!("{head}{faults}"));
    let two = "[[fault]]\nkind = \"stall-controller\"\nat_s = 10.0\nfor_s = 0.025\nevery_s = 2.0\nuntil_s = 20.0\n[[fault]]\nkind = \"drop-plant\"\nat_s = 5.0\nfor_s = 0.003\n";
    let run = load_run(&file(two), 1e-3).unwrap();
    assert_eq!(
        run.faults,
        [
            Fault {
                until: 20_000,
                ..Fault::every(FaultKind::StallController, 10_000, 25, 2_000)
            },
            Fault::once(FaultKind::DropPlant, 5_000, 3),
        ]
    );
    assert!(run.check_for_group(Mode::Lockstep).is_ok());
    let msg = run.check_for_group(Mode::Realtime).unwrap_err().to_string();
    assert!(
        msg.contains("fault") && msg.contains("not in realtime"),
        "{msg}"
    );
    let key_of = |faults: &str| match load_run(&file(faults), 1e-3).unwrap_err() {
        ConfigError::Invalid { key, reason, .. } => format!("{key}: {reason}"),
        other => panic!("not a field error: {other}"),
    };
    for (faults, said) in [
        (
            "[[fault]]\nkind = \"stall\"\nat_s = 1.0\nfor_s = 0.01\n",
            "fault[0].kind: unknown fault \"stall\": one of stall-controller, drop-heave",
        ),
        (
            "[[fault]]\nkind = \"drop-heave\"\nat_s = 40.0\nfor_s = 0.01\n",
            "fault[0].at_s: must be within the run",
        ),
        (
            "[[fault]]\nkind = \"drop-heave\"\nat_s = 0.0\nfor_s = 0.01\n",
            "fault[0].at_s: must be after the first tick",
        ),
        (
            "[[fault]]\nkind = \"drop-heave\"\nat_s = 1.0\nfor_s = 0.0105\n",
            "fault[0].for_s: must be a whole number",
        ),
        (
            "[[fault]]\nkind = \"drop-heave\"\nat_s = 1.0\nfor_s = 0.0\n",
            "fault[0].for_s: must be a finite number > 0",
        ),
        (
            "[[fault]]\nkind = \"drop-heave\"\nat_s = 1.0\nfor_s = 0.05\nevery_s = 0.05\n",
            "fault[0].every_s: must be longer than for_s",
        ),
    ] {
        let got = key_of(faults);
        assert!(got.starts_with(said), "{got}");
    }
}

/// A vessel scenario reads its hull from `vessels/` beside the scenarios, and refuses what no
/// vessel can be: a sea that is not waves, a scale on a ship's motion, a hull named by a path, a
/// bad hull field (named in the hull's file), slews out of order; each with its key.
#[test]
fn vessel_scenarios_load_and_refuse_what_no_ship_is() {
    let head = config().resolve("scenarios", "vessel-head").unwrap();
    let sc = load_scenario(&head, 1e-3).unwrap();
    let ahc_heave::HeaveSpec::Vessel(v) = &sc.heave.spec else {
        panic!("not a vessel: {:?}", sc.heave.spec)
    };
    assert_eq!(
        (v.wave_heading_deg, v.sheave.y_m, v.lever_arm),
        (180.0, -15.0, ahc_heave::LeverArm::Receiver)
    );
    assert_eq!(v.hull.roll_period_s, 11.6);
    let root = std::env::temp_dir().join(format!("ahc-config-vessel-{}", std::process::id()));
    std::fs::create_dir_all(root.join("scenarios")).unwrap();
    std::fs::create_dir_all(root.join("vessels")).unwrap();
    let hull = std::fs::read_to_string(crate::vessel::hull_file(&head, "ocv-90")).unwrap();
    let text = std::fs::read_to_string(&head).unwrap();
    let key_of = |e: ConfigError| match e {
        ConfigError::Invalid { key, file, .. } => (key, file),
        other => panic!("not a field error: {other}"),
    };
    let scenario = |text: &str| {
        let p = root.join("scenarios").join("v.toml");
        std::fs::write(&p, text).unwrap();
        p
    };
    std::fs::write(root.join("vessels").join("ocv-90.toml"), &hull).unwrap();
    assert!(load_scenario(&scenario(&text), 1e-3).is_ok());
    let (a, b) = (
        text.find("\n[heave]").unwrap(),
        text.find("\n[vessel]").unwrap(),
    );
    let sine = "\n[heave]\nkind = \"sine\"\namplitude_m = 1.0\nperiod_s = 8.0\n\n";
    for (edit, key) in [
        (format!("{}{sine}{}", &text[..a], &text[b..]), "vessel"),
        (
            text.replace("fade_in_s = 20.0", "fade_in_s = 20.0\ntarget_max_m = 0.374"),
            "target_max_m",
        ),
        (
            text.replace("hull = \"ocv-90\"", "hull = \"../ocv-90\""),
            "vessel.hull",
        ),
        (
            text.replace("speed_m_s = 0.0", "speed_m_s = -1.0"),
            "vessel.speed_m_s",
        ),
        (
            format!(
                "{text}\n[[vessel.slew]]\nat_s = 50.0\nduration_s = 10.0\nto = [0.0, 0.0, 0.0]\n[[vessel.slew]]\nat_s = 55.0\nduration_s = 10.0\nto = [0.0, 0.0, 0.0]\n"
            ),
            "vessel.slew.at_s",
        ),
    ] {
        let (got, file) = key_of(load_scenario(&scenario(&edit), 1e-3).unwrap_err());
        assert_eq!(got, key, "{edit}");
        assert!(file.ends_with("v.toml"));
    }
    let bad = hull.replace("roll_damping_ratio = 0.1", "roll_damping_ratio = 1.5");
    std::fs::write(root.join("vessels").join("ocv-90.toml"), bad).unwrap();
    let (got, file) = key_of(load_scenario(&scenario(&text), 1e-3).unwrap_err());
    assert_eq!(got, "roll_damping_ratio");
    assert!(file.ends_with("ocv-90.toml"), "{}", file.display());
}

/// Issue 30: the operator's requests of a schedule are refused with their key when they ask
/// for what the winch cannot do (a wire-out past its rope or its pull, a speed past the
/// operator's share, two requests in one entry, a switch in a scenario).
#[test]
fn operator_requests_are_refused_with_their_key() {
    let key_of = |e: ConfigError| match e {
        ConfigError::Invalid { key, .. } => key,
        other => panic!("not a field error: {other}"),
    };
    let shipped = std::fs::read_to_string(config().resolve("scenarios", "lower").unwrap()).unwrap();
    let plant_file = config().plant_file();
    let admit = |name: &str, text: &str| {
        let p = write(name, text);
        let s = load_scenario(&p, 1e-3)?;
        let plant = crate::load_plant_over(&plant_file, s.plant.as_ref())?;
        crate::operate::admitted(&p, &s.operations, &plant, 1e-3)
    };
    let ops = admit("op-ok.toml", &shipped).unwrap();
    assert_eq!(ops.len(), 3);
    assert_eq!(ops[0].0, 30_000);
    // 1 200 m on the drum, but the winch holds the static pull only to ≈ 630 m of this rope.
    let deep = shipped.replace("goto = 98.0", "goto = 700.0");
    let e = admit("op-deep.toml", &deep).unwrap_err();
    assert!(e.to_string().contains("outside [2, 6"), "{e}");
    assert_eq!(key_of(e), "schedule[0].goto");
    let fast = shipped.replace("goto = 98.0 ", "lower = 0.4 ");
    assert_eq!(
        key_of(admit("op-fast.toml", &fast).unwrap_err()),
        "schedule[0].lower"
    );
    let two = shipped.replace("goto = 98.0 ", "goto = 98.0\nhoist = 0.1 ");
    assert_eq!(
        key_of(admit("op-two.toml", &two).unwrap_err()),
        "schedule[0].at_s"
    );
    let switch = shipped.replace("goto = 98.0 ", "switch = \"adrc\" ");
    assert_eq!(
        key_of(admit("op-switch.toml", &switch).unwrap_err()),
        "schedule[0].switch"
    );
    let no_stop = shipped.replace("goto = 98.0 ", "stop = false ");
    assert_eq!(
        key_of(admit("op-stop.toml", &no_stop).unwrap_err()),
        "schedule[0].stop"
    );
}

/// `[mru] mounting_m` and `sheave_m`: a live unit's lever arm, both or neither, and not for a
/// recording (whose truth is the heave where its unit was mounted).
#[test]
fn a_live_units_lever_arm_is_both_points_and_not_for_a_recording() {
    let dir = config().root.join("..").join("target").join("lever-arm");
    std::fs::create_dir_all(&dir).unwrap();
    // The names a run file gives resolve in its own folder: the base's, as paths.
    let cfg = config().root.display().to_string();
    let names = format!(
        "scenario = \"{cfg}/scenarios/mru.toml\"\ncontroller = \"{cfg}/controllers/adrc.toml\"\ncontrollers = [\"{cfg}/controllers/adrc.toml\"]\nplant = \"{cfg}/plant.toml\"\n"
    );
    let run = |name: &str, base: &str, keys: &str| {
        let p = dir.join(format!("{name}.toml"));
        let file = match base {
            "mru-seapath.toml" => format!("file = \"{cfg}/data/NBP1406_seap-2014-08-01.nmea\"\n"),
            _ => String::new(),
        };
        let text = format!("base = \"{cfg}/{base}\"\n{names}[mru]\n{file}{keys}\n");
        std::fs::write(&p, text).unwrap();
        load_run(&p, 1e-3)
    };
    let both = "mounting_m = [0.0, 0.0, 0.0]\nsheave_m = [-20.0, -15.0, 20.0]";
    let arm = run("both", "mru-udp.toml", both)
        .unwrap()
        .mru
        .unwrap()
        .lever_arm
        .unwrap();
    assert_eq!(
        (arm.sheave.x_m, arm.sheave.y_m, arm.sheave.z_m),
        (-20.0, -15.0, 20.0)
    );
    assert!(
        run("none", "mru-udp.toml", "")
            .unwrap()
            .mru
            .unwrap()
            .lever_arm
            .is_none()
    );
    for (name, base, keys, key) in [
        (
            "one",
            "mru-udp.toml",
            "sheave_m = [1.0, 2.0, 3.0]",
            "mru.mounting_m",
        ),
        (
            "far",
            "mru-udp.toml",
            "mounting_m = [0.0, 0.0, 0.0]\nsheave_m = [1e4, 0.0, 0.0]",
            "mru.sheave_m",
        ),
        ("file", "mru-seapath.toml", both, "mru.sheave_m"),
    ] {
        let msg = run(name, base, keys).unwrap_err().to_string();
        assert!(msg.contains(key), "{name}: {msg}");
    }
}

/// Who runs with which real-time settings, written once (`RunConfig::rt_of`): the controller its
/// own, the feeder and the plant the peers', the monitor none; the pinned cores each once.
#[test]
fn each_process_has_its_real_time_settings_from_one_rule() {
    let run = load_run(&config().root.join("default.toml"), 1e-3).unwrap();
    for p in ProcessName::ALL {
        let rt = run.rt_of(p);
        match p {
            ProcessName::RtController => assert_eq!(rt, Some(&run.controller_rt)),
            ProcessName::MruFeeder | ProcessName::PlantProcess => {
                assert_eq!(rt, Some(&run.peers_rt))
            }
            ProcessName::Monitor => assert!(rt.is_none()),
        }
    }
    assert_eq!(run.pinned_cores(), vec![0, 1]);
}

/// Each process's part of the shipped default run: its place from the declaration and the run
/// file's values, and its task's part equal to what the whole run holds.
#[test]
fn each_process_gets_its_place_and_its_part_of_the_run() {
    use ahc_types::Phase;
    let run = load_run(&config().root.join("default.toml"), 1e-3).unwrap();
    let place = |p| run.placement(p);
    let phases: Vec<_> = ProcessName::ALL
        .into_iter()
        .filter_map(|p| Some((p.decl().phase?, place(p).phase_ns?)))
        .collect();
    assert_eq!(
        phases,
        [
            (Phase::Plant, 500_000),
            (Phase::Controller, 200_000),
            (Phase::Feeder, 0)
        ]
    );
    assert_eq!(
        place(ProcessName::RtController).rt.unwrap().fifo_priority,
        Some(80)
    );
    assert_eq!(place(ProcessName::MruFeeder).rt.unwrap().core, Some(0));
    assert_eq!(
        place(ProcessName::PlantProcess).rt,
        place(ProcessName::MruFeeder).rt
    );
    let monitor = place(ProcessName::Monitor);
    assert_eq!((monitor.phase_ns, monitor.rt), (None, None));
    assert!(
        ProcessName::ALL
            .iter()
            .all(|p| place(*p).controller_core == Some(1))
    );

    let c = ControllerRun::part(run.clone());
    let names: Vec<_> = c.bank.iter().map(|(n, _, _)| n.as_str()).collect();
    assert_eq!(
        names,
        run.bank.iter().map(|b| b.name.as_str()).collect::<Vec<_>>()
    );
    assert_eq!(c.task.stale_ticks, u64::from(run.stale_ticks));
    let p = PlantRun::part(run.clone());
    assert_eq!(p.max_age_ns, u64::from(run.stale_ticks) * 1_000_000);
    assert_eq!(p.truth, run.truth.is_some());
    let f = FeederRun::part(run.clone());
    assert_eq!(f.mru.is_some(), run.mru.is_some());

    // A process the declaration does not let restart is refused a restart policy by name.
    let root = config().root.display().to_string();
    let p = write(
        "monitor-restart.toml",
        &format!(
            "base = \"{root}/default.toml\"\nscenario = \"{root}/scenarios/sine.toml\"\ncontroller = \"{root}/controllers/adrc.toml\"\ncontrollers = [\"{root}/controllers/adrc.toml\"]\nplant = \"{root}/plant.toml\"\nmode = \"realtime\"\n[supervision.monitor]\npolicy = \"restart\"\nmax_restarts = 1\n"
        ),
    );
    let msg = load_run(&p, 1e-3).unwrap_err().to_string();
    assert!(
        msg.contains("supervision.monitor.policy: the monitor holds the run's record"),
        "{msg}"
    );
}

/// The shipped BEM table of the box barge (scripts/vessel-rao-table.py) is read in this
/// project's conventions: at long waves it agrees with the closed form on the same hull in
/// amplitude and in phase (heave with the surface, pitch and roll with its slope, head and
/// beam seas), where a sign of phase or a heading read the other way would not.
#[test]
fn the_shipped_bem_table_agrees_with_the_closed_form_at_long_waves() {
    use ahc_heave::vessel::{C64, raos};
    let scen = config().root.join("scenarios/vessel-box-bem.toml");
    let s = load_scenario(&scen, 1e-3).unwrap();
    let Some(v) = ahc_heave::VesselSpec::of(&s.heave.spec) else {
        panic!("no vessel")
    };
    let table = v.rao.as_ref().expect("the scenario's rao table");
    let phase = |c: C64| c.im.atan2(c.re).to_degrees();
    for (w, heading) in [(0.3, 180.0), (0.35, 135.0), (0.3, 90.0)] {
        let (bem, cf) = (
            table.at(w, heading),
            raos(&v.hull, w, f64::to_radians(heading), 0.0),
        );
        let pairs = [
            ("heave", bem.heave, cf.heave),
            ("pitch", bem.pitch, cf.pitch),
            ("roll", bem.roll, cf.roll),
        ];
        for (dof, b, c) in pairs {
            if c.abs() < 1e-3 * w * w / 9.81 {
                continue; // (no roll in head seas, no pitch in beam seas)
            }
            let amp = b.abs() / c.abs();
            let dphi = (phase(b) - phase(c) + 540.0) % 360.0 - 180.0;
            assert!(
                (0.85..=1.15).contains(&amp) && dphi.abs() < 5.0,
                "ω {w} β {heading} {dof}: BEM {b:?}, closed form {c:?}"
            );
        }
    }
}
