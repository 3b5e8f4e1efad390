//! The bridge refuses a bad run configuration before it touches shared memory or the network,
//! and a run file without `[remote] enabled = true`. (Also what makes `cargo test` build this
//! binary for the remote tests of `ahc-cli`.)

fn config_dir() -> std::path::PathBuf {
    std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../config")).to_path_buf()
}

#[test]
fn bad_config_is_refused_with_file_key_and_reason() {
    ahc_node::assert_refuses_bad_config(env!("CARGO_BIN_EXE_remote-bridge"), &config_dir());
}

#[test]
fn a_run_file_without_remote_is_refused() {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_remote-bridge"))
        .args([
            "--standalone",
            "--prefix",
            "ahc-test-never-created",
            "--config",
        ])
        .arg(config_dir().join("default.toml"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("no [remote] table with enabled = true"),
        "{err}"
    );
}
