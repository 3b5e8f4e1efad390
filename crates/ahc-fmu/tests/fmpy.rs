//! The FMUs as an importer sees them: packed from this build's shared library, validated by FMPy,
//! co-simulated by FMPy (examples/fmu_cosim.py) on the sine and the sea, each step's row equal
//! bit for bit to `ahc sim`'s (and so its ζ and Δmax), and the task's refusals through FMI.
//! Needs Python 3 with FMPy (`pip install fmpy`; `.ci/run` installs it).

use ahc_config::ConfigDir;
use ahc_fmu::{Kind, pack};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// This build's `libahc_fmu.so`. `cargo test` builds the crate's rlib only, so the cdylib is
/// built here, once per test binary, by cargo in the same target folder and profile (cargo has
/// released its lock before it runs the tests).
fn library() -> PathBuf {
    static LIB: OnceLock<PathBuf> = OnceLock::new();
    LIB.get_or_init(|| {
        let exe = std::env::current_exe().expect("test binary");
        let profile = exe
            .parent()
            .and_then(Path::parent)
            .expect("target/<profile>/deps");
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let mut build = Command::new(cargo);
        build
            .args(["build", "-p", "ahc-fmu", "--lib"])
            .current_dir(workspace());
        if profile.file_name().is_some_and(|n| n == "release") {
            build.arg("--release");
        }
        let out = build.output().expect("cargo");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "cargo build -p ahc-fmu: {stderr}");
        let lib = profile.join(pack::LIBRARY);
        assert!(lib.exists(), "{} not built", lib.display());
        lib
    })
    .clone()
}

/// The three FMUs in a fresh folder.
fn fmus(tag: &str) -> PathBuf {
    let out = std::env::temp_dir().join(format!("ahc-fmu-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    for kind in Kind::ALL {
        pack::write_fmu(kind, &library(), &workspace().join("config"), &out).expect("packed");
    }
    out
}

/// examples/fmu_cosim.py with `args`; its stdout.
fn cosim(args: &[&str]) -> String {
    let script = workspace().join("examples/fmu_cosim.py");
    let out = Command::new("python3")
        .arg(&script)
        .args(args)
        .output()
        .expect("python3 (the FMU tests need Python 3 with FMPy: pip install fmpy)");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !stderr.contains("No module named 'fmpy'"),
        "FMPy is not installed: pip install fmpy"
    );
    assert!(out.status.success(), "fmu_cosim.py {args:?}: {stderr}");
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The number after `"key": ` in the script's JSON line, read back to its bits.
fn json_f64(line: &str, key: &str) -> f64 {
    let at = line.find(&format!("\"{key}\": ")).expect(key) + key.len() + 4;
    let end = line[at..].find([',', '}']).expect("end") + at;
    line[at..end].trim().parse().expect("a number")
}

/// `ahc sim SCENARIO -c adrc --duration D` in memory: its rows and scores.
fn ahc_sim(scenario: &str, duration_s: f64) -> (Vec<ahc_sim::TraceRow>, ahc_sim::Summary) {
    let cfg = ConfigDir::new(workspace().join("config"));
    let o = ahc_case::Options {
        duration_s: Some(duration_s),
        ..Default::default()
    };
    let case = ahc_case::Case::load(&cfg, &o, scenario, "adrc").expect("case");
    let run = case
        .assemble(case.truth.clone(), ahc_plant::Integrator::default())
        .expect("run");
    let mut rows = Vec::new();
    let summary = ahc_sim::simulate(&run, duration_s, |r| rows.push(*r)).expect("sim");
    (rows, summary)
}

/// Each row of the co-simulation's trace against `ahc sim`'s, bit for bit.
fn same_rows(trace: &Path, rows: &[ahc_sim::TraceRow]) {
    let text = std::fs::read_to_string(trace).expect("trace");
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), rows.len(), "one row per step");
    for (k, (line, r)) in lines.iter().zip(rows).enumerate() {
        let ours = [
            r.t_s,
            r.heave_m,
            r.heave_measured_m,
            r.load_m,
            r.payout_m,
            r.piston_m,
            r.winch_speed_rad_s,
            r.pressure_pa,
            r.tension_n,
            r.valve_a,
            r.winch_speed_ref_rad_s,
            r.piston_ref_m,
            r.hydraulic_power_w,
        ];
        let theirs: Vec<f64> = line.split(',').map(|x| x.parse().expect("f64")).collect();
        for (i, (a, b)) in ours.iter().zip(&theirs).enumerate() {
            assert_eq!(
                a.to_bits(),
                b.to_bits(),
                "row {k} column {i}: ahc sim {a:e}, FMUs {b:e}"
            );
        }
    }
}

fn equals_ahc_sim(scenario: &str, duration_s: f64, eval_start_s: f64, validate: bool) {
    let dir = fmus(scenario);
    let trace = dir.join("trace.csv");
    let (d, e) = (duration_s.to_string(), eval_start_s.to_string());
    let mut args = vec![
        "--fmus",
        dir.to_str().expect("utf-8"),
        "--scenario",
        scenario,
    ];
    args.extend(["--controller", "adrc", "--duration", &d, "--eval-start", &e]);
    args.extend(["--trace", trace.to_str().expect("utf-8")]);
    if validate {
        args.push("--validate");
    }
    let out = cosim(&args);
    if validate {
        for name in ["ahc-heave", "ahc-controller", "ahc-winch"] {
            assert!(out.contains(&format!("{name}.fmu: valid")), "{out}");
        }
    }
    let line = out.lines().last().expect("the result line");
    let (rows, summary) = ahc_sim(scenario, duration_s);
    same_rows(&trace, &rows);
    let c = summary.compensation;
    assert_eq!(json_f64(line, "zeta").to_bits(), c.zeta.to_bits(), "{line}");
    assert_eq!(
        json_f64(line, "delta_max_m").to_bits(),
        c.delta_max_m.to_bits()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn fmpy_validates_and_cosimulates_the_sine_as_ahc_sim_does() {
    equals_ahc_sim("sine", 60.0, 10.0, true);
}

#[test]
fn fmpy_cosimulates_the_sea_as_ahc_sim_does() {
    // 60 s of the sea (its heave scaled over the 60 s, as `ahc sim sea --duration 60` scales it).
    equals_ahc_sim("sea", 60.0, 30.0, false);
}

#[test]
fn what_the_task_refuses_is_refused_through_fmi_with_its_reason_logged() {
    let dir = fmus("refusals");
    let out = cosim(&["--fmus", dir.to_str().expect("utf-8"), "--check-refusals"]);
    for expected in [
        "fmi2ExitInitializationMode: adrc.outer.td_r = -1: refused",
        "adrc.outer.limit = 10000: refused: outer.limit = 10000 exceeds the plant's",
        "pid.inner.kp = 1: refused: the running controller is of kind adrc",
        "adrc.outer.h: a fixed parameter",
        "adrc.outer.td_r 10.0 -> 9.0 taken between steps",
    ] {
        assert!(out.contains(expected), "no '{expected}' in:\n{out}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_operators_requests_go_through_fmi_and_a_refused_one_is_a_warning() {
    let dir = fmus("operator");
    let out = cosim(&["--fmus", dir.to_str().expect("utf-8"), "--check-operator"]);
    for expected in [
        "lowered at 0.05 m/s for 7 s: payout set 0.337 m",
        "(request 1 answered)",
        "operator_request 2 (lower at 10 m/s) refused: a speed of 10 m/s is past the operator's limit",
    ] {
        assert!(out.contains(expected), "no '{expected}' in:\n{out}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
