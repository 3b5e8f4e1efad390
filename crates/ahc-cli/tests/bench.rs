//! `ahc bench` plumbing on 2-second parts (two interleaved slice pairs of 1 s): every part
//! produced a non-empty histogram, each pair a ratio, and bench.json has every key. No
//! thresholds: figures are for reading, not for asserting.

use std::process::Command;

#[test]
fn bench_plumbing_one_second() {
    let out = std::env::temp_dir().join(format!("ahc-bench-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = Command::new(env!("CARGO_BIN_EXE_ahc"))
        .args(["bench", "--seconds", "2", "--slices", "2", "--config"])
        .arg(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../config/default.toml"
        ))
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
    for t in [
        "1. baseline",
        "2. system",
        "3. transport",
        "4. compute",
        "ratios",
        "targets",
        "interleaved: 2 pairs of 1.0 s",
        "pair 2: p99",
    ] {
        assert!(stdout.contains(t), "no {t} in:\n{stdout}");
    }
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("bench.json")).unwrap()).unwrap();
    for k in [
        "seconds_per_part",
        "machine",
        "baseline_rt_settings",
        "system_rt_flags",
        "distributions",
        "ratios",
        "speed",
        "resident_memory_kb",
        "interleaved",
    ] {
        assert!(!j[k].is_null(), "bench.json lacks {k}");
    }
    let pairs = j["interleaved"]["pairs_system_over_baseline_p99_p99_9"]
        .as_array()
        .unwrap();
    assert_eq!(pairs.len(), 2);
    assert!(
        pairs
            .iter()
            .filter_map(|p| p.as_array())
            .flatten()
            .all(|r| r.as_f64().is_some_and(|x| x > 0.0))
    );
    let d = j["distributions"].as_object().unwrap();
    for name in [
        "baseline wake-up lateness",
        "system wake-up lateness",
        "system period",
        "system compute (tick)",
        "system sensor-to-actuator",
        "transport round trip: iceoryx2-poll",
        "transport round trip: iceoryx2-event",
        "transport round trip: unix-socket",
        "transport round trip: udp",
        "compute: adrc (3 loops)",
        "compute: plant tick (10 RK4)",
    ] {
        let e = &d[name];
        assert!(
            e["count"].as_u64().unwrap_or(0) > 0,
            "{name}: empty histogram ({e})"
        );
        for q in [
            "p50_us",
            "p90_us",
            "p99_us",
            "p99_9_us",
            "p99_99_us",
            "max_us",
        ] {
            assert!(e[q].is_number(), "{name}.{q}");
        }
    }
    for k in ["sim_realtime_factor", "lockstep_group_realtime_factor"] {
        assert!(j["speed"][k].as_f64().unwrap() > 0.0, "{k}");
    }
    for p in ["rt-controller", "plant-process", "mru-feeder", "monitor"] {
        assert!(
            j["resident_memory_kb"][p].as_u64().unwrap_or(0) > 0,
            "RSS of {p}"
        );
    }
    let svg = std::fs::read_to_string(out.join("percentiles.svg")).unwrap();
    assert!(svg.matches("<polyline").count() >= 7);
}
