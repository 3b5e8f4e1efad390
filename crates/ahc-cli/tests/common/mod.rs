//! Helpers shared by the process-group tests (`group.rs`, `faults.rs`).
#![allow(dead_code)]

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

pub fn cfg_dir() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../config"))
}

pub fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ahc-group-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A run file in `dir` for `scenario` (name in config/ or a path), `duration_s`, `mode`.
pub fn run_file(dir: &Path, scenario: &str, duration_s: f64, mode: &str) -> PathBuf {
    let c = cfg_dir();
    let scen = if scenario.ends_with(".toml") {
        scenario.to_string()
    } else {
        format!("{}/scenarios/{scenario}.toml", c.display())
    };
    let text = std::fs::read_to_string(c.join("default.toml"))
        .unwrap()
        .replace(
            "scenario = \"vessel-head\"",
            &format!("scenario = \"{scen}\""),
        )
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
        .replace("mode = \"realtime\"", &format!("mode = \"{mode}\""))
        .replace(
            "\"adrc\", \"adrc-start\"",
            &format!(
                "\"{0}/controllers/adrc.toml\", \"{0}/controllers/adrc-start.toml\"",
                c.display()
            ),
        )
        .replace(
            "\"pid-no-overshoot\", \"pid-overshoot\"",
            &format!(
                "\"{0}/controllers/pid-no-overshoot.toml\", \"{0}/controllers/pid-overshoot.toml\"",
                c.display()
            ),
        )
        .replace(
            "\"adrc-paper-table3\"",
            &format!("\"{}/controllers/adrc-paper-table3.toml\"", c.display()),
        );
    let p = dir.join("run.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// A short sine whose evaluation starts at 1 s, for realtime runs of a few seconds.
pub fn short_sine(dir: &Path) -> String {
    let p = dir.join("short-sine.toml");
    std::fs::write(&p, "description = \"sine for short tests\"\nduration_s = 10.0\neval_start_s = 1.0\n[heave]\nkind = \"sine\"\namplitude_m = 0.5\nperiod_s = 10.0\n").unwrap();
    p.display().to_string()
}

/// `lower-land` made short: its seabed at 13 m (the load starts at 10 m), lowered from 20 s,
/// landed near 50 s, lifted off and hoisted from 65 s; written to `dir`, its path returned.
#[allow(dead_code)]
pub fn short_landing(dir: &Path) -> String {
    let shipped = std::fs::read_to_string(cfg_dir().join("scenarios/lower-land.toml")).unwrap();
    let (head, _) = shipped.split_once("[[schedule]]").unwrap();
    let head = head.replace("depth = 100.0", "depth = 13.0");
    assert!(
        head.contains("depth = 13.0"),
        "lower-land.toml's seabed moved"
    );
    let ops = "[[schedule]]\nat_s = 20.0\ngoto = 12.0\n[[schedule]]\nat_s = 30.0\ngoto = 14.0\nspeed = 0.05\n[[schedule]]\nat_s = 65.0\ngoto = 11.0\n";
    std::fs::create_dir_all(dir).unwrap();
    let p = dir.join("short-landing.toml");
    std::fs::write(&p, format!("{head}{ops}")).unwrap();
    p.display().to_string()
}

/// `ahc run RUN --prefix PREFIX --out OUT` in the background, until the launcher prints a line
/// with `until` in it; the rest of its output is read and dropped (so that it never blocks on a
/// full pipe). Its stderr is dropped.
pub fn spawn_group(run: &Path, prefix: &str, out: &Path, until: &str) -> std::process::Child {
    let mut launcher = ahc()
        .arg("run")
        .arg(run)
        .args(["--prefix", prefix, "--out"])
        .arg(out)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(launcher.stdout.take().unwrap())
        .lines()
        .map_while(Result::ok);
    assert!(
        lines.any(|l| l.contains(until)),
        "the launcher never said '{until}'"
    );
    std::thread::spawn(move || lines.for_each(drop));
    launcher
}

pub fn ahc() -> Command {
    Command::new(env!("CARGO_BIN_EXE_ahc"))
}

/// `ahc ctl --prefix PREFIX ARGS…`: whether it succeeded, and what it printed (stdout, stderr).
pub fn ahc_ctl(prefix: &str, args: &[&str]) -> (bool, String) {
    let o = ahc()
        .args(["ctl", "--prefix", prefix])
        .args(args)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout).to_string() + &String::from_utf8_lossy(&o.stderr);
    (o.status.success(), text)
}

/// A JSON file of a run folder. A `summary.json` must also be a whole typed record (issue 26
/// item 4): read as `ahc_report::record::RunRecord` and written again, it gives the same JSON,
/// so every key the programs write is in the type (and in its schema).
pub fn json(p: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    if p.file_name().is_some_and(|n| n == "summary.json") {
        let typed = ahc_report::record::RunRecord::parse(&text)
            .unwrap_or_else(|e| panic!("{}: not a run record: {e}", p.display()));
        assert_eq!(
            serde_json::to_value(&typed).unwrap(),
            v,
            "{}: keys the run record's type does not hold",
            p.display()
        );
    }
    v
}

/// `ahc run RUN --out OUT`, which must succeed (its output shown if it does not).
pub fn run_ok(run: &Path, out: &Path) {
    let o = ahc()
        .arg("run")
        .arg(run)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// A column of a trace.csv by its header name.
pub fn column(trace: &Path, name: &str) -> Vec<f64> {
    let t = std::fs::read_to_string(trace).unwrap();
    let mut lines = t.lines();
    let i = lines
        .next()
        .unwrap()
        .split(',')
        .position(|h| h == name)
        .unwrap();
    lines
        .map(|l| l.split(',').nth(i).unwrap().parse().unwrap())
        .collect()
}

/// What [`signal_during_run`] saw.
pub struct Signalled {
    pub ok: bool,
    pub text: String,
    pub summary: Option<serde_json::Value>,
    /// Whether the signal went out before the launcher said the group was connected.
    pub during_start: bool,
    pub sent: bool,
}

/// `ahc run RUN --out OUT`, and signal `sig` to `victim` `after` the group is running (or, with
/// `after` negative via `during_start`, that long after its start was announced). Returns when
/// the launcher has exited (30 s at most).
pub fn signal_during_run(
    run: &Path,
    out: &Path,
    victim: &str,
    sig: i32,
    after: Duration,
) -> Signalled {
    signal_at(run, out, victim, sig, after, false)
}

/// As [`signal_during_run`], counting `after` from the victim's start instead (start-up kills).
pub fn signal_at(
    run: &Path,
    out: &Path,
    victim: &str,
    sig: i32,
    after: Duration,
    from_start: bool,
) -> Signalled {
    let mut child = ahc()
        .arg("run")
        .arg(run)
        .arg("--out")
        .arg(out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stdout = BufReader::new(child.stdout.take().unwrap());
    let stderr = BufReader::new(child.stderr.take().unwrap());
    let (tx, rx) = std::sync::mpsc::channel();
    let tx2 = tx.clone();
    std::thread::spawn(move || {
        for l in stdout.lines().map_while(Result::ok) {
            if tx.send(l).is_err() {
                return;
            }
        }
    });
    std::thread::spawn(move || {
        for l in stderr.lines().map_while(Result::ok) {
            if tx2.send(l).is_err() {
                return;
            }
        }
    });
    let mut text = String::new();
    let mut pid: Option<i32> = None;
    let (mut started, mut running): (Option<Instant>, Option<Instant>) = (None, None);
    let (mut sent, mut during_start) = (false, false);
    let t0 = Instant::now();
    loop {
        match rx.recv_timeout(Duration::from_millis(1)) {
            Ok(l) => {
                // (The launcher's log line: time, level, then "ahc run: started …".)
                if let Some((_, rest)) = l.split_once(&format!("ahc run: started {victim} (pid ")) {
                    pid = rest.trim_end_matches(')').parse().ok();
                    started = Some(Instant::now());
                }
                if l.contains("all four connected") {
                    running = Some(Instant::now());
                }
                text.push_str(&l);
                text.push('\n');
            }
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => break,
            Err(_) => {}
        }
        let from = if from_start { started } else { running };
        if !sent
            && let (Some(p), Some(t)) = (pid, from)
            && t.elapsed() >= after
        {
            during_start = running.is_none();
            // SAFETY: plain syscall on a child of the launcher we started.
            unsafe { libc_kill(p, sig) };
            sent = true;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(40),
            "the launcher did not stop:\n{text}"
        );
    }
    let status = child.wait().unwrap();
    let summary = std::fs::read_to_string(out.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    Signalled {
        ok: status.success(),
        text,
        summary,
        during_start,
        sent,
    }
}

unsafe extern "C" {
    #[link_name = "kill"]
    pub fn libc_kill(pid: i32, sig: i32) -> i32;
}

/// Ticks in [from, to) that the controller did not run, or ran on a heave sample more than two
/// ticks old (`ticks.csv`'s `ran` and `heave_age_us`).
#[allow(dead_code)] // not every test binary that includes `common` uses it
pub fn host_stalled_ticks(out: &Path, from: u64, to: u64) -> u64 {
    let ticks = std::fs::read_to_string(out.join("ticks.csv")).unwrap();
    ticks
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|r| r[0].parse::<u64>().is_ok_and(|k| (from..to).contains(&k)))
        .filter(|r| r[1] != "1" || r[3].parse::<f64>().map_or(true, |age| age > 2000.0))
        .count() as u64
}
