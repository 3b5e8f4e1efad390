//! The process refuses a bad run configuration before it touches shared memory, naming file, key
//! and reason.

use std::process::Command;

#[test]
fn bad_config_is_refused_with_file_key_and_reason() {
    let dir = std::env::temp_dir().join(format!(
        "ahc-{}-cfg-{}",
        env!("CARGO_PKG_NAME"),
        std::process::id()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = concat!(env!("CARGO_MANIFEST_DIR"), "/../config");
    let text = std::fs::read_to_string(format!("{cfg}/default.toml"))
        .unwrap()
        .replace(
            "scenario = \"seapath\"",
            &format!("scenario = \"{cfg}/scenarios/sine.toml\""),
        )
        .replace(
            "controller = \"adrc\"",
            &format!("controller = \"{cfg}/controllers/adrc.toml\""),
        )
        .replace(
            "plant = \"plant.toml\"",
            &format!("plant = \"{cfg}/plant.toml\""),
        )
        .replace("stale_ticks = 3 ", "stale_ticks = 0 ");
    let bad = dir.join("bad-run.toml");
    std::fs::write(&bad, text).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_mru-feeder"))
        .args([
            "--standalone",
            "--prefix",
            "ahc-test-never-created",
            "--config",
        ])
        .arg(&bad)
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("bad-run.toml: stale_ticks: must be at least 1"),
        "{err}"
    );
    assert!(
        o.stdout.is_empty(),
        "no READY: {}",
        String::from_utf8_lossy(&o.stdout)
    );
}
