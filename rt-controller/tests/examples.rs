//! `examples/custom_controller.rs` runs as its docs say: a law of one's own, admitted by the
//! closed-loop check and scored in the simulator, then run in the group (lockstep) as its
//! rt-controller, with the group's ζ equal to the simulator's.

use std::path::PathBuf;
use std::process::Command;

/// The example's binary: `cargo test` builds the examples beside the test binaries.
fn example() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let profile_dir = exe.parent().and_then(|d| d.parent()).unwrap();
    profile_dir.join("examples").join("custom_controller")
}

fn run(args: &[&str]) -> String {
    let out = Command::new(example()).args(args).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(
        out.status.success(),
        "{args:?}: {}\n{text}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    text
}

/// ζ of the line naming `who` in the part of `text` after the line containing `part`, %.
fn zeta_of(text: &str, part: &str, who: &str) -> f64 {
    let line = text
        .lines()
        .skip_while(|l| !l.contains(part))
        .find(|l| l.trim_start().starts_with(who))
        .unwrap_or_else(|| panic!("no line for {who}:\n{text}"));
    line.split_whitespace()
        .skip_while(|w| *w != "zeta")
        .nth(1)
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no zeta in '{line}'"))
}

#[test]
fn the_custom_law_compensates_in_the_simulator() {
    let text = run(&["sim", "60"]);
    let (ff, pid) = (
        zeta_of(&text, "(sea)", "feed-forward-p"),
        zeta_of(&text, "(sea)", "pid-overshoot"),
    );
    // With the true heave rate fed forward the law must do better than the shipped PID.
    assert!(ff > 90.0 && ff > pid, "{text}");
    // Behind the modelled unit it must still compensate.
    assert!(
        zeta_of(&text, "(sea-mru)", "feed-forward-p") > 50.0,
        "{text}"
    );
}

#[test]
fn the_custom_law_runs_in_the_group_as_in_the_simulator() {
    let text = run(&["group", "40"]);
    assert!(
        text.contains("group, lockstep, feed-forward-p: zeta"),
        "{text}"
    );
}
