//! `ahc top` in a pseudo-terminal (tmux) against a running realtime group: what is on its screen,
//! a confirmed switch and its reply, a clean exit on `q`; and what it says with no group.

mod common;

use common::*;
use std::process::Command;
use std::time::{Duration, Instant};

/// A tmux session of its own, killed when dropped.
struct Tmux {
    name: String,
}

impl Tmux {
    /// `cmd` in a detached 200 × 50 session; its exit status is printed when it ends.
    fn start(name: &str, cmd: &str) -> Self {
        let shell = format!("{cmd}; echo TOP-EXITED-$?; sleep 30");
        let ok = Command::new("tmux")
            .args([
                "new-session",
                "-d",
                "-s",
                name,
                "-x",
                "200",
                "-y",
                "50",
                &shell,
            ])
            .status()
            .unwrap()
            .success();
        assert!(ok, "tmux new-session");
        Self { name: name.into() }
    }

    fn screen(&self) -> String {
        let o = Command::new("tmux")
            .args(["capture-pane", "-p", "-t", &self.name])
            .output()
            .unwrap();
        String::from_utf8_lossy(&o.stdout).into_owned()
    }

    fn keys(&self, keys: &str) {
        Command::new("tmux")
            .args(["send-keys", "-t", &self.name, keys])
            .status()
            .unwrap();
    }

    /// Waits (10 s at most) until the screen shows `what`; the screen then.
    fn wait_for(&self, what: &str) -> String {
        let t0 = Instant::now();
        loop {
            let s = self.screen();
            if s.contains(what) || t0.elapsed() > Duration::from_secs(10) {
                return s;
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    }
}

impl Drop for Tmux {
    fn drop(&mut self) {
        let _ = Command::new("tmux")
            .args(["kill-session", "-t", &self.name])
            .status();
    }
}

fn tmux_here() -> bool {
    Command::new("tmux")
        .arg("-V")
        .output()
        .is_ok_and(|o| o.status.success())
}

/// One realtime group at a time in this file (each pins its controller to core 1).
static ONE_GROUP: std::sync::Mutex<()> = std::sync::Mutex::new(());

#[test]
fn ahc_top_shows_a_running_group_and_switches_its_controller() {
    assert!(tmux_here(), "tmux is needed (.ci/run installs it)");
    let _one = ONE_GROUP.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tmp("top");
    let run = run_file(&dir, &short_sine(&dir), 12.0, "realtime");
    let prefix = format!("ahc-top-test-{}", std::process::id());
    let mut launcher = spawn_group(&run, &prefix, &dir.join("out"), "all four connected");
    let top = Tmux::start(
        &prefix,
        &format!("{} top --prefix {prefix}", env!("CARGO_BIN_EXE_ahc")),
    );
    // The monitor's first windows: the scores, the timing, the bank.
    let s = top.wait_for("last 10 s");
    for what in [
        &format!("ahc top — group {prefix}"),
        "heave and payout, m",
        "load position",
        "last 10 s",
        "wake-up lateness µs: p50",
        "bridged ticks: controller",
        "1 adrc (active)",
        "pid-overshoot",
        "compensating",
    ] {
        assert!(s.contains(what), "'{what}' not on the screen:\n{s}");
    }
    // A switch is asked for first, then confirmed; the group's reply shows.
    top.keys("s");
    let s = top.wait_for("? y / n");
    assert!(s.contains("switch to adrc-start? y / n"), "{s}");
    top.keys("s");
    let s = top.wait_for("pid-no-overshoot? y / n");
    assert!(s.contains("switch to pid-no-overshoot? y / n"), "{s}");
    top.keys("n");
    top.keys("4");
    assert!(
        top.wait_for("pid-overshoot? y")
            .contains("switch to pid-overshoot? y / n")
    );
    top.keys("y");
    let s = top.wait_for("reply:");
    assert!(s.contains("reply: switched to pid-overshoot"), "{s}");
    let s = top.wait_for("(operator)");
    assert!(s.contains("4 pid-overshoot (active)"), "{s}");
    assert!(s.contains("switch adrc → pid-overshoot (operator)"), "{s}");
    // Scores per controller stretch: the one that ended, the one under way.
    assert!(
        s.contains("adrc from 0 s") && s.contains("pid-overshoot since"),
        "{s}"
    );
    // The refresh rate it measures itself is on screen (its figure is for reading, not for a
    // timed assertion: BENCHMARKS.md has it).
    let hz: f64 = s
        .split("refresh ")
        .nth(1)
        .and_then(|r| r.split(" Hz").next())
        .and_then(|n| n.trim().parse().ok())
        .unwrap_or(0.0);
    println!("ahc top refreshed at {hz} Hz");
    assert!(hz > 0.0, "no refresh figure:\n{s}");
    // `q` leaves a clean terminal: the shell's line after it, no trace of the view.
    top.keys("q");
    let s = top.wait_for("TOP-EXITED-");
    assert!(s.contains("TOP-EXITED-0"), "{s}");
    assert!(!s.contains("heave and payout"), "{s}");
    assert!(launcher.wait().unwrap().success());
    // The run's report page, with the timing a realtime run has.
    let html = std::fs::read_to_string(dir.join("out/report.html")).unwrap();
    assert!(html.contains("timing by percentile") && html.contains("wake_lateness"));
    assert!(html.contains("controller changes") && html.contains("pid-overshoot"));
}

#[test]
fn ahc_top_reads_a_group_through_its_remote_bridge() {
    assert!(tmux_here(), "tmux is needed (.ci/run installs it)");
    let _one = ONE_GROUP.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tmp("top-remote");
    let run = run_file(&dir, &short_sine(&dir), 12.0, "realtime");
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let text = std::fs::read_to_string(&run).unwrap()
        + &format!("\n[remote]\nenabled = true\nlisten = [\"{endpoint}\"]\n");
    std::fs::write(&run, text).unwrap();
    let prefix = format!("ahc-top-remote-{}", std::process::id());
    let mut launcher = spawn_group(&run, &prefix, &dir.join("out"), "started remote-bridge");
    // The bridge opens its zenoh session once the group is up.
    let t0 = Instant::now();
    while !ahc()
        .args(["ctl", "--remote", &endpoint, "status"])
        .output()
        .unwrap()
        .status
        .success()
    {
        assert!(t0.elapsed() < Duration::from_secs(15), "no bridge");
        std::thread::sleep(Duration::from_millis(200));
    }
    let top = Tmux::start(
        &prefix,
        &format!("{} top --remote {endpoint}", env!("CARGO_BIN_EXE_ahc")),
    );
    let s = top.wait_for("last 10 s");
    for what in [
        &format!("ahc top — group {prefix}"),
        "heave and payout, m",
        "last 10 s",
        "wake-up lateness µs: p50",
        "1 adrc (active)",
        "compensating",
    ] {
        assert!(s.contains(what), "'{what}' not on the screen:\n{s}");
    }
    // This bridge has control off: a confirmed switch is refused, and says why.
    top.keys("4");
    top.wait_for("pid-overshoot? y");
    top.keys("y");
    let s = top.wait_for("reply:");
    assert!(s.contains("control over the network is off"), "{s}");
    top.keys("q");
    let s = top.wait_for("TOP-EXITED-");
    assert!(s.contains("TOP-EXITED-0"), "{s}");
    assert!(launcher.wait().unwrap().success());
}

#[test]
fn ahc_top_says_plainly_when_no_group_runs() {
    let o = ahc()
        .args(["top", "--prefix", "ahc-top-test-no-such-group"])
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && said.contains("no AHC group with prefix"),
        "{said}"
    );
}
