//! `ahc sim` as a user runs it: the run folder it writes and the errors it gives.

use std::path::PathBuf;
use std::process::Command;

fn ahc() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_ahc"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

/// What a command printed, stdout then stderr.
fn printed(o: &std::process::Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ahc-cli-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn sim_writes_a_complete_run_folder() {
    let out = tmp("step");
    let o = ahc()
        .args(["sim", "step", "--controller", "adrc", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("step: rise"), "{stdout}");

    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for key in [
        "zeta",
        "delta_max_m",
        "rise_time_s",
        "peak_time_s",
        "overshoot",
        "settling_time_s",
        "energy_motor_j",
        "energy_recovered_j",
        "zeta_eq21_literal",
    ] {
        assert!(
            summary[key].is_number(),
            "summary.json: {key} = {}",
            summary[key]
        );
    }
    let trace = std::fs::read_to_string(out.join("trace.csv")).unwrap();
    let mut lines = trace.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    for col in [
        "t_s",
        "heave_m",
        "load_m",
        "piston_m",
        "winch_speed_rad_s",
        "pressure_pa",
        "tension_n",
        "valve_a",
    ] {
        assert!(header.contains(&col), "trace.csv lacks {col}");
    }
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 10_000, "10 s at 1 kHz");
    assert_eq!(rows[1][0], 0.001);
    // Heave and load positive up: after the 1 m step the load starts 1 m up and is brought back.
    let (heave, load) = (
        header.iter().position(|h| *h == "heave_m").unwrap(),
        header.iter().position(|h| *h == "load_m").unwrap(),
    );
    assert_eq!(rows[1000][heave], 1.0);
    assert!((rows[1000][load] - 1.0).abs() < 1e-3 && rows[9999][load].abs() < 0.01);
    let svg = std::fs::read_to_string(out.join("plot.svg")).unwrap();
    assert_eq!(svg.matches("<polyline").count(), 3);
    assert!(!out.join("trace.csv.tmp").exists());
}

/// A scenario behind a modelled unit says what the receiving chain made of its telegrams; on a
/// noisy line, how many bits were flipped and what was dropped for it.
#[test]
fn sim_reports_the_units_telegrams() {
    let dir = tmp("telegrams");
    std::fs::create_dir_all(&dir).unwrap();
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/../../config");
    let clean = std::fs::read_to_string(format!("{config}/scenarios/sea-mru.toml")).unwrap();
    let noisy = clean.replace("seed = 1\n#", "seed = 1\nbit_error_rate = 1e-3\n#");
    assert_ne!(clean, noisy, "the scenario's [mru_model] seed line moved");
    let file = dir.join("noisy.toml");
    std::fs::write(&file, noisy).unwrap();
    for (scenario, flipped) in [
        (format!("{config}/scenarios/sea-mru.toml"), false),
        (file.display().to_string(), true),
    ] {
        let o = ahc()
            .args(["sim", &scenario, "--duration", "40", "--out"])
            .arg(dir.join("out"))
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let stdout = String::from_utf8_lossy(&o.stdout);
        let line = stdout
            .lines()
            .find(|l| l.trim_start().starts_with("telegrams: "))
            .unwrap_or_else(|| panic!("no telegrams line: {stdout}"));
        assert!(line.contains(" accepted"), "{line}");
        assert_eq!(line.contains("bits flipped on the line"), flipped, "{line}");
        assert_eq!(line.contains("malformed"), flipped, "{line}");
    }
}

#[test]
fn bad_files_are_refused_before_anything_runs() {
    let dir = tmp("bad");
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad-scenario.toml");
    std::fs::write(
        &bad,
        "duration_s = 5.0\n[heave]\nkind = \"sine\"\namplitude_m = 0.5\nperiod_s = 0.0\n",
    )
    .unwrap();
    let out = dir.join("run");
    let o = ahc()
        .args(["sim"])
        .arg(&bad)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("bad-scenario.toml: heave.period_s: must be a finite number > 0"),
        "{err}"
    );
    assert!(!out.exists(), "nothing may be written for a refused file");

    let o = ahc()
        .args(["sim", "sine", "--controller", "adrc-paper-table3", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("adrc-paper-table3.toml: outer: the discrete ESO is unstable"),
        "{err}"
    );
    assert!(!out.exists());

    let o = ahc()
        .args(["sim", "sine", "--controller", "lqr"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("no controller named 'lqr'") && err.contains("pid-overshoot"),
        "{err}"
    );
}

/// Issue 25: a law let run past the check (`--allow-unstable`: the paper's Table 3 ESO, whose
/// output goes non-finite) no longer runs the winch away until the simulator gives up: each
/// non-finite output trips the safe state, which stops and holds the drum, and after three
/// re-arms it latches. The run completes, and its headline says so whatever ζ is.
#[test]
fn forced_unstable_run_is_held_by_the_safe_state_and_says_so() {
    let out = tmp("unstable");
    let o = ahc()
        .args([
            "sim",
            "sine",
            "--controller",
            "adrc-paper-table3",
            "--allow-unstable",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{text}");
    assert!(
        text.contains("safe-state episodes: nonfinite_output 4"),
        "{text}"
    );
    let s: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let peak = s["winch"]["speed_peak_rad_s"].as_f64().unwrap();
    let n_max = s["winch"]["n_max_rad_s"].as_f64().unwrap();
    assert!(peak <= 1.1 * n_max, "{peak}");
    assert_eq!(s["winch"]["slack_ticks"], 0);
}

#[test]
fn bump_test_runs_open_loop() {
    let out = tmp("bump");
    let o = ahc()
        .args(["sim", "bump", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["controller"], "open-loop");
    // +0.1 mA drives the piston at 2 mm/s: after 1.5 s the winch hauls in (speed > 0, payout < 0).
    let trace = std::fs::read_to_string(out.join("trace.csv")).unwrap();
    let last: Vec<f64> = trace
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    assert!(last[4] > 0.0 && last[8] < 0.0, "{last:?}");
}

/// A service description left unfinished by a process killed while creating it (iceoryx2 then
/// refuses that service for good): `ahc doctor` reports it by name, `ahc clean` removes it.
#[test]
fn doctor_reports_and_clean_removes_an_unfinished_service() {
    let dir = std::path::Path::new("/tmp/iceoryx2/services");
    std::fs::create_dir_all(dir).unwrap();
    let name = format!("ahc-leftover-test-{}/heave", std::process::id());
    let f = dir.join(format!(
        "iox2_{:040x}.service",
        0xdead_0000_0000_u64 + u64::from(std::process::id())
    ));
    std::fs::write(
        &f,
        format!("service_hash = \"x\"\nservice_name = \"{name}\"\n"),
    )
    .unwrap();
    // Old enough to be a leftover, not a creation in progress.
    let st = Command::new("touch")
        .args(["-d", "1 minute ago"])
        .arg(&f)
        .status()
        .unwrap();
    assert!(st.success());
    let o = ahc().arg("doctor").output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(
        text.contains("unfinished service description") && text.contains(&name),
        "{text}"
    );
    let o = ahc().arg("clean").output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(o.status.success() && text.contains(&name), "{text}");
    assert!(!f.exists());
}

/// `--print-default-config` of every binary prints the committed config/default.toml (values; the
/// file adds comments), and `ahc --print-default-config plant` config/plant.toml.
#[test]
fn every_binary_prints_the_committed_default_config() {
    let bin = std::path::Path::new(env!("CARGO_BIN_EXE_ahc"))
        .parent()
        .unwrap();
    let cfg = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config");
    let table = |text: &str| -> toml::Table { toml::from_str(text).unwrap() };
    let committed = table(&std::fs::read_to_string(cfg.join("default.toml")).unwrap());
    for name in [
        "ahc",
        "mru-feeder",
        "rt-controller",
        "plant-process",
        "monitor",
    ] {
        let o = Command::new(bin.join(name))
            .arg("--print-default-config")
            .output()
            .unwrap_or_else(|e| panic!("{name}: {e} (build the workspace first)"));
        assert!(o.status.success(), "{name}");
        assert_eq!(
            table(&String::from_utf8_lossy(&o.stdout)),
            committed,
            "{name}"
        );
    }
    let o = ahc()
        .args(["--print-default-config", "plant"])
        .output()
        .unwrap();
    assert_eq!(
        table(&String::from_utf8_lossy(&o.stdout)),
        table(&std::fs::read_to_string(cfg.join("plant.toml")).unwrap())
    );
}

/// Every file of tests/bad-config/ is refused by `ahc run` with a message naming the file, the key
/// and the reason (its `# expect:` line), before any process is started or any iceoryx2 resource
/// of the group exists; the processes themselves refuse it the same way.
#[test]
fn bad_config_corpus_is_refused_before_shared_memory() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad-config");
    let mut cases: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            p.extension().is_some_and(|x| x == "toml")
                && !p.file_name().unwrap().to_string_lossy().starts_with('_')
        })
        .collect();
    cases.sort();
    assert!(cases.len() >= 30, "{} cases", cases.len());
    let bin = std::path::Path::new(env!("CARGO_BIN_EXE_ahc"))
        .parent()
        .unwrap();
    let mut failures = Vec::new();
    for (i, case) in cases.iter().enumerate() {
        let text = std::fs::read_to_string(case).unwrap();
        let expect = text
            .lines()
            .next()
            .and_then(|l| l.strip_prefix("# expect: "))
            .unwrap_or_else(|| panic!("{}: no '# expect:' line", case.display()))
            .to_string();
        let prefix = format!("ahc-badcfg-{}-{i}", std::process::id());
        let o = ahc()
            .arg("run")
            .arg(case)
            .args(["--prefix", &prefix])
            .output()
            .unwrap();
        let (out, err) = (
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr),
        );
        let stem = case.file_stem().unwrap().to_string_lossy().to_string();
        // The file named: the case, the broken piece it uses, or the folder a name was looked in.
        let names_file = err.contains(".toml") || err.contains("/scenarios");
        if o.status.success() || !err.contains(&expect) || out.contains("started") || !names_file {
            failures.push(format!(
                "{stem}: expected a refusal containing {expect:?}\n  stdout: {out}\n  stderr: {err}"
            ));
        }
        // Each process binary refuses it too, before it creates its node (every fourth case).
        if i % 4 == 0 {
            for p in ["mru-feeder", "rt-controller", "plant-process", "monitor"] {
                let o = Command::new(bin.join(p))
                    .arg("--config")
                    .arg(case)
                    .args(["--prefix", &prefix, "--standalone"])
                    .output()
                    .unwrap();
                let err = String::from_utf8_lossy(&o.stderr);
                if o.status.success() || !err.contains(&expect) {
                    failures.push(format!("{p} on {stem}: {err}"));
                }
            }
        }
    }
    // No service of any of these groups was ever created.
    for e in std::fs::read_dir("/tmp/iceoryx2/services")
        .into_iter()
        .flatten()
        .flatten()
    {
        let t = std::fs::read_to_string(e.path()).unwrap_or_default();
        assert!(
            !t.contains(&format!("ahc-badcfg-{}-", std::process::id())),
            "{}: a service of a refused group exists",
            e.path().display()
        );
    }
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}

/// Issue 15, item 8: a run folder that cannot be written (under a file, in /proc) is found by the
/// launcher before any process starts, named with the reason.
#[test]
fn an_unwritable_run_folder_is_refused_before_start() {
    let file = std::env::temp_dir().join(format!("ahc-not-a-dir-{}", std::process::id()));
    std::fs::write(&file, b"x").unwrap();
    for out in [file.join("run"), "/proc/ahc-cannot-write".into()] {
        let o = ahc()
            .args(["run", "tests/bad-config/_run.toml", "--out"])
            .arg(&out)
            .output()
            .unwrap();
        let (so, se) = (
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr),
        );
        assert!(
            !o.status.success() && se.contains("cannot be written") && !so.contains("started"),
            "{}: {so}{se}",
            out.display()
        );
    }
    let _ = std::fs::remove_file(&file);
}

/// Issue 12, item 5: `--duration` replaces the scenario's own before its heave is checked: a
/// record that covers 50 s runs for `--duration 50` although its scenario says 200 s (and alone
/// that scenario is refused, naming the short record).
#[test]
fn duration_is_applied_before_the_record_is_checked() {
    let dir = std::env::temp_dir().join(format!("ahc-duration-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv: String = (0..=1000)
        .map(|i| format!("{},{}\n", i as f64 * 0.1, 0.2 * (i as f64 * 0.05).sin()))
        .collect();
    std::fs::write(dir.join("rec.csv"), csv).unwrap();
    let scen = dir.join("short-record.toml");
    std::fs::write(
        &scen,
        "duration_s = 200.0\neval_start_s = 10.0\n[heave]\nkind = \"recorded\"\nformat = \"csv\"\nfile = \"rec.csv\"\n",
    )
    .unwrap();
    let run = |extra: &[&str]| {
        ahc()
            .arg("sim")
            .arg(&scen)
            .args(extra)
            .arg("-o")
            .arg(dir.join("out"))
            .output()
            .unwrap()
    };
    let alone = run(&[]);
    assert!(!alone.status.success());
    let o = run(&["--duration", "50"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // A run file has its own duration_s: `--duration` is refused, not ignored (it was ignored).
    let o = ahc()
        .arg("sim")
        .arg(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../config/default.toml"
        ))
        .args(["--duration", "5", "-o"])
        .arg(dir.join("out-run"))
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && said.contains("sets its own duration_s"),
        "{said}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 15, item 10: a user other than root runs a group on a machine where root's iceoryx2
/// folder exists (mode 0750), in a folder and with shared-memory files of their own. Needs root
/// (to create root's folder and to become `nobody`); skipped, and says so, otherwise.
#[test]
fn another_user_runs_a_group_beside_roots_iceoryx2_folder() {
    // SAFETY: plain syscall.
    if unsafe { libc::getuid() } != 0 || Command::new("runuser").arg("--help").output().is_err() {
        println!("skipped: needs root and runuser");
        return;
    }
    // Root's folder, as a group run by root leaves it; nobody's not there yet.
    std::fs::create_dir_all("/tmp/iceoryx2").unwrap();
    let _ = std::fs::remove_dir_all("/tmp/iceoryx2-65534");
    let out = tmp("nobody");
    std::fs::create_dir_all(&out).unwrap();
    let st = Command::new("chmod").arg("777").arg(&out).status().unwrap();
    assert!(st.success());
    let o = Command::new("runuser")
        .args(["-u", "nobody", "--"])
        .arg(env!("CARGO_BIN_EXE_ahc"))
        .args(["run", "--mode", "lockstep", "--out"])
        .arg(out.join("run"))
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .output()
        .unwrap();
    let text = printed(&o);
    // The build tree must be readable by nobody (a clone under /root is not): then say so.
    if text.contains("Permission denied") && !out.join("run").exists() {
        println!("skipped: nobody cannot read the build tree:\n{text}");
        return;
    }
    assert!(o.status.success(), "{text}");
    assert!(text.contains("ζ = "), "{text}");
    let uid = 65534;
    assert!(
        std::path::Path::new(&format!("/tmp/iceoryx2-{uid}")).is_dir(),
        "{text}"
    );
}

/// `ahc envelope` on a small grid: the same results on one thread as on two, the winch's rope
/// speed limit flagged where the sea is too fast for it, and a heat map with a cell per sea state.
#[test]
fn envelope_results_do_not_depend_on_the_threads() {
    let run = |threads: &str, out: &std::path::Path| {
        let o = ahc()
            .args(["envelope", "--heights", "0.5,1.5", "--periods", "6,10"])
            .args([
                "--seeds",
                "2",
                "--duration",
                "60",
                "--threads",
                threads,
                "--out",
            ])
            .arg(out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = String::from_utf8_lossy(&o.stdout).to_string();
        assert!(text.contains("8 runs of 60 s"), "{text}");
        // Redirected: no progress bar, no escape codes.
        assert!(!String::from_utf8_lossy(&o.stderr).contains('\u{1b}'));
        let mut v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("envelope.json")).unwrap())
                .unwrap();
        let o = v.as_object_mut().unwrap();
        o.remove("wall_s");
        o.remove("threads");
        v
    };
    let (a, b) = (tmp("envelope-1"), tmp("envelope-2"));
    let (one, two) = (run("1", &a), run("2", &b));
    assert_eq!(one, two);
    let cells = one["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 4);
    // 1.5 m at 6 s: its typical wave moves at about (Hs / 2)·(2π / Tp) ≈ 0.8 m/s; the rope, 0.5.
    let fast = cells
        .iter()
        .find(|c| c["hs_m"] == 1.5 && c["tp_s"] == 6.0)
        .unwrap();
    assert_eq!(fast["seeds_reaching"]["rope_speed"], 2, "{fast}");
    assert!(fast["zeta_mean"].as_f64().unwrap() < 0.7, "{fast}");
    let calm = cells
        .iter()
        .find(|c| c["hs_m"] == 0.5 && c["tp_s"] == 10.0)
        .unwrap();
    assert!(calm["zeta_mean"].as_f64().unwrap() > 0.9, "{calm}");
    let svg = std::fs::read_to_string(a.join("envelope.svg")).unwrap();
    assert!(
        svg.starts_with("<svg") && svg.matches("<rect").count() == 1 + 2 * 4,
        "{svg}"
    );
}

/// Issue 29: the envelope over the waves' headings on the shipped vessel: each heading's cell
/// is the vessel scenario at that heading, bit for bit (`ahc sim vessel-head` and
/// `vessel-beam`, which differ in the heading only), the ship and its unit kept (not a JONSWAP
/// heave at the sheave); a heat map per heading; refused without a vessel.
#[test]
fn the_envelope_runs_over_the_headings_of_a_vessel() {
    let out = tmp("envelope-headings");
    let o = ahc()
        .args([
            "envelope",
            "--scenario",
            "vessel-head",
            "--headings",
            "180,90",
        ])
        .args([
            "--heights",
            "1",
            "--periods",
            "8",
            "--seeds",
            "1",
            "--duration",
            "40",
        ])
        .args(["--integrator", "rk4", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("envelope.json")).unwrap()).unwrap();
    let cells = v["cells"].as_array().unwrap();
    for (cell, scenario, heading) in [
        (&cells[0], "vessel-head", 180.0),
        (&cells[1], "vessel-beam", 90.0),
    ] {
        assert_eq!(cell["heading_deg"], heading, "{cell}");
        assert!(out.join(format!("envelope-{heading}deg.svg")).exists());
        let sim = out.join(scenario);
        let s = ahc()
            .args(["sim", scenario, "--duration", "40", "--out"])
            .arg(&sim)
            .output()
            .unwrap();
        assert!(s.status.success(), "{}", String::from_utf8_lossy(&s.stderr));
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(sim.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(cell["zeta_mean"], summary["zeta"], "{scenario}");
        assert_eq!(cell["delta_max_m"], summary["delta_max_m"], "{scenario}");
    }
    let o = ahc()
        .args([
            "envelope",
            "--scenario",
            "sea-mru",
            "--headings",
            "90",
            "--out",
        ])
        .arg(out.join("none"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("has no [vessel]"));
}

/// Issue 15, item 9: with /dev/shm nearly full, `ahc run` refuses to start and names /dev/shm
/// (it used to start, and rt-controller died of SIGBUS). The test gives the launcher a /dev/shm of
/// 8 MB of its own: a tmpfs mounted over it in a private mount namespace (needs root and
/// `unshare`; skipped, and says so, otherwise). Nothing of the machine's /dev/shm is touched.
#[test]
fn a_nearly_full_dev_shm_is_refused_before_anything_starts() {
    // SAFETY: plain syscall.
    if unsafe { libc::getuid() } != 0 || Command::new("unshare").arg("--help").output().is_err() {
        println!("skipped: needs root and unshare");
        return;
    }
    let out = tmp("shm-full");
    let script = format!(
        "mount -t tmpfs -o size=8m tmpfs /dev/shm && exec {} run --mode lockstep --out {}",
        env!("CARGO_BIN_EXE_ahc"),
        out.join("run").display()
    );
    let o = Command::new("unshare")
        .args(["-m", "--propagation", "private", "sh", "-c", &script])
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .output()
        .unwrap();
    let text = printed(&o);
    if text.contains("mount:") || text.contains("unshare:") {
        println!("skipped: no private mount namespace here:\n{text}");
        return;
    }
    assert!(!o.status.success(), "{text}");
    assert!(
        text.contains("/dev/shm has") && text.contains("MB free"),
        "{text}"
    );
    // Refused before any process started.
    assert!(!text.contains("started"), "{text}");
}

/// The shipped fault example: `ahc sim` plays its `[[fault]]`s (15 stalls of the controller
/// past the ride-through, one heave loss past the brake's grip: 16 episodes, each named), and
/// costs little against the same run without them; `ahc run` in realtime refuses it rather than
/// run it clean (lockstep plays faults: `group.rs`).
#[test]
fn sim_plays_the_shipped_faults_and_the_group_refuses_them() {
    // `ahc sim RUN.toml`: what it printed and its ζ.
    let sim = |run: &str, name: &str| {
        let out = tmp(name);
        let o = ahc()
            .args(["sim", run, "--out"])
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", printed(&o));
        let s: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
        (printed(&o), s["zeta"].as_f64().unwrap())
    };
    let (text, z) = sim("../../config/stalls.toml", "stalls");
    assert!(text.contains("safe-state episodes: stall 16\n"), "{text}");
    let (_, z0) = sim("../../config/paper.toml", "stalls-clean");
    // Measured: 97.32 % against 98.41 %, nearly all of it the heave loss (the load left to the
    // ship for 0.3 s, then the blend); the five stalls in the scored window cost ≈ 0.03 points.
    println!("with the faults ζ {z}, without {z0}");
    assert!(z < z0 && z0 - z < 0.02, "{z} against {z0}");
    let o = ahc()
        .args(["run", "../../config/stalls.toml", "--mode", "realtime"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(
        printed(&o).contains("fault: faults are played in lockstep and by `ahc sim"),
        "{}",
        printed(&o)
    );
}
