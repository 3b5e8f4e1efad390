//! The process refuses a bad run configuration before it touches shared memory, naming file, key
//! and reason. (Also what makes `cargo test` build this binary for the group tests.)

#[test]
fn bad_config_is_refused_with_file_key_and_reason() {
    let cfg = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../config"));
    ahc_node::assert_refuses_bad_config(env!("CARGO_BIN_EXE_monitor"), cfg);
}
