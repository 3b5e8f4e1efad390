#!/usr/bin/env bash
# Regenerates the "What the MRU does to the score" table of BENCHMARKS.md: ζ (against the true
# heave) and Δmax for ideal sensing, the low-pass path, the Kalman estimator, and + feedforward
# (adrc-ff), on sine, sea and the Seapath record; then the estimator with adrc-ff across MRU rates,
# latencies and heave noise on the sea. Deterministic (seeded); about 2 minutes on 2 cores.
# Usage: scripts/mru-table.sh [path/to/ahc]   (default: target/release/ahc, built if missing)
set -euo pipefail
cd "$(dirname "$0")/.."
ahc=${1:-target/release/ahc}
[ -x "$ahc" ] || cargo build --release --bin ahc
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cp -r config/controllers config/data "$tmp"/
mkdir -p "$tmp/scenarios"

# score SCENARIO_FILE CONTROLLER -> "ζ % | Δmax mm"
score() {
    "$ahc" sim "$1" -c "$2" -o "$tmp/run" >/dev/null 2>&1 || { echo "failed | -"; return; }
    python3 - "$tmp/run/summary.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
print(f"{100 * s['zeta']:.2f} | {1000 * s['delta_max_m']:.1f}")
PY
}

# variant BASE KEY=VALUE... -> a scenario file with [mru_model] keys replaced
variant() {
    local base=$1; shift
    local f="$tmp/scenarios/$base-$RANDOM$RANDOM.toml"
    cp "config/scenarios/$base.toml" "$f"
    for kv in "$@"; do
        local k=${kv%%=*} v=${kv#*=}
        if grep -q "^$k = " "$f"; then
            sed -i "s|^$k = .*|$k = $v|" "$f"
        else
            printf '%s = %s\n' "$k" "$v" >> "$f"
        fi
    done
    echo "$f"
}

echo "| heave | ideal sensing ζ | Δmax | low-pass path ζ | Δmax | Kalman estimator ζ | Δmax | Kalman + adrc-ff ζ | Δmax |"
echo "|---|---|---|---|---|---|---|---|---|"
for s in sine sea seapath; do
    ideal=$(score "config/scenarios/$s.toml" adrc)
    lp=$(score "$(variant "$s-mru" 'estimator="lowpass"')" adrc)
    kf=$(score "config/scenarios/$s-mru.toml" adrc)
    ff=$(score "config/scenarios/$s-mru.toml" adrc-ff)
    echo "| $s | $ideal | $lp | $kf | $ff |"
done
echo
echo "ζ % | Δmax mm on sea-mru, Kalman estimator, adrc / adrc-ff; one setting changed at a time from 20 Hz, 10 ms, 1 cm:"
echo
echo "| MRU | adrc ζ | Δmax | adrc-ff ζ | Δmax |"
echo "|---|---|---|---|---|"
for r in 10 20 50 100; do
    f=$(variant sea-mru "rate_hz=$r.0")
    echo "| rate $r Hz | $(score "$f" adrc) | $(score "$f" adrc-ff) |"
done
for l in 0.0 0.010 0.050; do
    f=$(variant sea-mru "latency_s=$l")
    echo "| latency $l s | $(score "$f" adrc) | $(score "$f" adrc-ff) |"
done
for n in 0.0 0.01 0.03; do
    f=$(variant sea-mru "heave_noise_m=$n")
    echo "| heave noise $n m | $(score "$f" adrc) | $(score "$f" adrc-ff) |"
done
f=$(variant sea-mru 'format="nmea"')
echo "| NMEA (no acceleration), 20 Hz | $(score "$f" adrc) | $(score "$f" adrc-ff) |"
