//! The process group end to end: `ahc run` spawning the four binaries.
//! Realtime tests check that things flowed and were recorded, never how fast (timing is for
//! `ahc bench`). Tests here run one at a time: two realtime groups would share the pinned core.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

fn cfg_dir() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../config"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ahc-group-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A run file in `dir` for `scenario` (name in config/ or a path), `duration_s`, `mode`.
fn run_file(dir: &Path, scenario: &str, duration_s: f64, mode: &str) -> PathBuf {
    let c = cfg_dir();
    let scen = if scenario.ends_with(".toml") {
        scenario.to_string()
    } else {
        format!("{}/scenarios/{scenario}.toml", c.display())
    };
    let text = std::fs::read_to_string(c.join("default.toml"))
        .unwrap()
        .replace("scenario = \"seapath\"", &format!("scenario = \"{scen}\""))
        .replace(
            "controller = \"adrc\"",
            &format!("controller = \"{}/controllers/adrc.toml\"", c.display()),
        )
        .replace(
            "plant = \"plant.toml\"",
            &format!("plant = \"{}/plant.toml\"", c.display()),
        )
        .replace(
            "duration_s = 60.0 ",
            &format!("duration_s = {duration_s:?} "),
        )
        .replace("mode = \"realtime\"", &format!("mode = \"{mode}\""));
    let p = dir.join("run.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// A short sine whose evaluation starts at 1 s, for realtime runs of a few seconds.
fn short_sine(dir: &Path) -> String {
    let p = dir.join("short-sine.toml");
    std::fs::write(&p, "description = \"sine for short tests\"\nduration_s = 10.0\neval_start_s = 1.0\n[heave]\nkind = \"sine\"\namplitude_m = 0.5\nperiod_s = 10.0\n").unwrap();
    p.display().to_string()
}

fn ahc() -> Command {
    Command::new(env!("CARGO_BIN_EXE_ahc"))
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_str(
        &std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display())),
    )
    .unwrap()
}

fn lockstep_equals_sim(scenario: &str, duration_s: f64) {
    let dir = tmp(&format!("ls-{scenario}"));
    let run = run_file(&dir, scenario, duration_s, "lockstep");
    let o = ahc()
        .arg("run")
        .arg(&run)
        .arg("--out")
        .arg(dir.join("group"))
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    let o = ahc()
        .args([
            "sim",
            scenario,
            "--duration",
            &duration_s.to_string(),
            "--config-dir",
        ])
        .arg(cfg_dir())
        .arg("--out")
        .arg(dir.join("sim"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (a, b) = (
        std::fs::read(dir.join("group/trace.csv")).unwrap(),
        std::fs::read(dir.join("sim/trace.csv")).unwrap(),
    );
    assert_eq!(a.len(), b.len(), "{scenario}: trace lengths");
    assert!(a == b, "{scenario}: traces differ");
    let (ga, sb) = (
        json(&dir.join("group/summary.json")),
        json(&dir.join("sim/summary.json")),
    );
    let (ga, sb) = (ga.as_object().unwrap(), sb.as_object().unwrap());
    for (k, v) in sb {
        if ["wall_time_s", "realtime_factor"].contains(&k.as_str()) {
            continue;
        }
        assert_eq!(ga.get(k), Some(v), "{scenario}: summary key {k}");
    }
    assert_eq!(ga["group"]["complete"], true);
}

#[test]
fn lockstep_group_is_bit_identical_to_sim() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    lockstep_equals_sim("sine", 20.0);
    lockstep_equals_sim("step", 10.0);
    lockstep_equals_sim("sea", 60.0);
}

#[test]
fn realtime_run_records_every_topic_and_a_complete_folder() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tmp("rt");
    let run = run_file(&dir, &short_sine(&dir), 3.0, "realtime");
    let out = dir.join("out");
    let o = ahc()
        .arg("run")
        .arg(&run)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        stdout.contains("all four connected") && stdout.contains("ζ ="),
        "{stdout}"
    );
    let s = json(&out.join("summary.json"));
    let g = &s["group"];
    assert_eq!(g["complete"], true, "{g}");
    for topic in ["heave", "plant", "command", "telemetry"] {
        // 3000 ticks; a loaded VM may skip a few (overruns), never most.
        assert!(
            g["samples_received"][topic].as_u64().unwrap() > 2000,
            "{topic}: {g}"
        );
    }
    assert!(s["zeta"].as_f64().unwrap().is_finite() && s["delta_max_m"].as_f64().unwrap() > 0.0);
    for m in [
        "wake_lateness",
        "period",
        "compute",
        "sensor_to_actuator",
        "heave_age",
        "plant_age",
    ] {
        let t = &s["timing"][m];
        for q in [
            "p50_us",
            "p90_us",
            "p99_us",
            "p99_9_us",
            "p99_99_us",
            "max_us",
        ] {
            assert!(t[q].is_number(), "timing.{m}.{q}: {t}");
        }
        let hlog = std::fs::read_to_string(out.join(format!("{m}.hlog"))).unwrap();
        assert!(
            hlog.contains("#[StartTime:")
                && hlog.lines().filter(|l| l.contains("HIST")).count() >= 2,
            "{m}.hlog:\n{hlog}"
        );
        let hgrm = std::fs::read_to_string(out.join(format!("{m}.hgrm"))).unwrap();
        assert!(
            hgrm.contains("Percentile") && hgrm.contains("#[Max"),
            "{m}.hgrm"
        );
    }
    assert!(s["timing"]["overruns"].is_u64() && s["timing"]["wakeups_over_500us"].is_u64());
    let trace = std::fs::read_to_string(out.join("trace.csv")).unwrap();
    assert!(trace.lines().count() > 2000);
    assert!(out.join("plot.svg").exists());
}

/// Starts `ahc run`, kills `victim` with SIGKILL 1.5 s into the run, and returns (exit success,
/// launcher output, summary).
fn kill_during_run(victim: &str) -> (bool, String, Option<serde_json::Value>) {
    let dir = tmp(&format!("kill-{victim}"));
    let run = run_file(&dir, &short_sine(&dir), 8.0, "realtime");
    let out = dir.join("out");
    let mut child = ahc()
        .arg("run")
        .arg(&run)
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stdout = BufReader::new(child.stdout.take().unwrap());
    let mut text = String::new();
    let mut pid: Option<i32> = None;
    let mut running_since: Option<Instant> = None;
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for l in stdout.lines().map_while(Result::ok) {
            if tx.send(l).is_err() {
                return;
            }
        }
    });
    let t0 = Instant::now();
    loop {
        match rx.recv_timeout(Duration::from_millis(10)) {
            Ok(l) => {
                if let Some(rest) = l.strip_prefix(&format!("ahc run: started {victim} (pid ")) {
                    pid = rest.trim_end_matches(')').parse().ok();
                }
                if l.contains("all four connected") {
                    running_since = Some(Instant::now());
                }
                text.push_str(&l);
                text.push('\n');
            }
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => break,
            Err(_) => {}
        }
        if let (Some(p), Some(t)) = (pid, running_since)
            && t.elapsed() > Duration::from_millis(1500)
        {
            // SAFETY: plain syscall on a child of the launcher we started.
            unsafe { libc_kill(p, 9) };
            pid = None;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "the launcher did not stop:\n{text}"
        );
    }
    let status = child.wait().unwrap();
    let summary = std::fs::read_to_string(out.join("summary.json"))
        .ok()
        .map(|t| serde_json::from_str(&t).unwrap());
    (status.success(), text, summary)
}

unsafe extern "C" {
    #[link_name = "kill"]
    fn libc_kill(pid: i32, sig: i32) -> i32;
}

#[test]
fn sigkill_of_a_process_brings_the_safe_state_and_stops_the_group() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    for victim in ["rt-controller", "plant-process"] {
        let (ok, text, summary) = kill_during_run(victim);
        assert!(!ok, "the launcher must fail when {victim} dies:\n{text}");
        assert!(
            text.contains(&format!("{victim} (pid"))
                && text.contains("was killed by signal 9 (SIGKILL): stopping the group"),
            "{text}"
        );
        let s =
            summary.unwrap_or_else(|| panic!("the monitor must still write its record:\n{text}"));
        let g = &s["group"];
        assert_eq!(g["complete"], false, "{g}");
        match victim {
            // Commands stop: the plant sees them go stale and brakes.
            "rt-controller" => assert!(g["plant_brake_tick"].is_u64(), "{g}\n{text}"),
            // Plant samples stop: the controller sees them go stale: safe state.
            _ => assert!(g["controller_safe_state_tick"].is_u64(), "{g}\n{text}"),
        }
    }
    // And the next run starts cleanly, with no manual cleanup.
    let dir = tmp("after-kill");
    let run = run_file(&dir, "sine", 12.0, "lockstep");
    let o = ahc()
        .arg("run")
        .arg(&run)
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn no_child_outlives_the_launcher() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tmp("pdeath");
    let run = run_file(&dir, &short_sine(&dir), 10.0, "realtime");
    let mut launcher = ahc()
        .arg("run")
        .arg(&run)
        .arg("--out")
        .arg(dir.join("out"))
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut pids = Vec::new();
    for l in BufReader::new(launcher.stdout.take().unwrap())
        .lines()
        .map_while(Result::ok)
    {
        if let Some(rest) = l.strip_prefix("ahc run: started ")
            && let Some(pid) = rest.split("(pid ").nth(1)
        {
            pids.push(pid.trim_end_matches(')').parse::<i32>().unwrap());
        }
        if l.contains("all four connected") {
            break;
        }
    }
    assert_eq!(pids.len(), 4);
    launcher.kill().unwrap(); // SIGKILL: the launcher gets no chance to clean up
    launcher.wait().unwrap();
    let t0 = Instant::now();
    // SAFETY: kill(pid, 0) only checks whether the process exists.
    while pids
        .iter()
        .any(|&p| unsafe { libc_kill(p, 0) } == 0 && !is_zombie(p))
    {
        assert!(
            t0.elapsed() < Duration::from_secs(5),
            "children still alive 5 s after the launcher died: {pids:?}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn is_zombie(pid: i32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat")).map_or(true, |s| {
        s.rsplit(')')
            .next()
            .is_some_and(|r| r.trim_start().starts_with('Z'))
    })
}
