#!/usr/bin/env bash
# Soak test: the four processes in realtime at 1 kHz for an hour (or $1 seconds) on the JONSWAP sea
# under the tuned ADRC. Reports overruns, late wake-ups, missing rows, safe-state episodes and the
# resident memory of each process near the start and at the end.
#   scripts/soak.sh            # 3600 s
#   scripts/soak.sh 600        # 10 minutes
# Writes runs/soak/ (the run folder) and runs/soak/soak-report.txt.
set -euo pipefail
cd "$(dirname "$0")/.."
DURATION="${1:-3600}"
OUT=runs/soak
mkdir -p "$OUT"
cargo build --release --workspace --quiet
RUN="$OUT/soak-run.toml"
CFG="$(pwd)/config"
cat > "$RUN" <<TOML
base = "$CFG/default.toml"
scenario = "$CFG/scenarios/sea.toml"
controller = "$CFG/controllers/adrc.toml"
controllers = ["$CFG/controllers/adrc.toml", "$CFG/controllers/pid-overshoot.toml"]
plant = "$CFG/plant.toml"
duration_s = $DURATION.0
TOML

rss() { # name -> VmRSS in kB of the newest process of that name
  local pid
  pid=$(pgrep -n -x "$1" || true)
  [ -n "$pid" ] && awk '/VmRSS/ {print $2}' "/proc/$pid/status" || echo "?"
}

./target/release/ahc run "$RUN" --out "$OUT" > "$OUT/soak-stdout.txt" 2>&1 &
LAUNCHER=$!
T0=$(date +%s)
declare -A START END
sample() { for p in mru-feeder rt-controller plant-process monitor; do eval "$1[$p]=$(rss "$p")"; done; }
sleep 30
sample START
echo "resident memory at 30 s (kB): $(for p in "${!START[@]}"; do printf '%s %s  ' "$p" "${START[$p]}"; done)"
# Sample again 20 s before the end (the processes exit at the end). Short sleeps: one long sleep
# was once cut short here, which ended the script while the run went on.
while kill -0 "$LAUNCHER" 2>/dev/null && [ $(( $(date +%s) - T0 )) -lt $((DURATION - 20)) ]; do
  sleep 5
done
sample END
wait "$LAUNCHER" || true
[ -f "$OUT/summary.json" ] || { echo "soak: no summary.json (the run failed: see $OUT/soak-stdout.txt)"; exit 1; }

{
  echo "soak: $DURATION s realtime, $(date -u +%FT%TZ), $(uname -r), $(nproc) CPUs"
  python3 - "$OUT/summary.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
t, g = s.get("timing", {}), s["group"]
w = t.get("wake_lateness", {})
print(f"zeta {100*s['zeta']:.2f} %, delta_max {s['delta_max_m']*1000:.1f} mm")
print(f"ticks planned {g['ticks_planned']}, recorded {g['rows_recorded']}, missing {g['rows_missing']}, complete {g['complete']}")
print(f"overruns {t.get('overruns')}, wake-ups > 500 us {t.get('wakeups_over_500us')}")
print(f"wake lateness p50 {w.get('p50_us')} us, p99 {w.get('p99_us')} us, p99.9 {w.get('p99_9_us')} us, max {w.get('max_us')} us")
print(f"stale inputs {g['stale_inputs']}, controller safe-state episodes {g.get('controller_safe_state_episode_count')}, plant brake episodes {g.get('plant_brake_episode_count')}, plant stale commands {g['plant_stale_commands']}")
rt = g.get("ride_through", {})
print(f"bridged ticks {rt.get('bridged_ticks')}")
print(f"controller safe-state episodes by cause {rt.get('controller_safe_state_episodes_by_cause')}")
print(f"plant brake episodes by cause {rt.get('plant_brake_episodes_by_cause')}")
print("gaps in the controller's inputs by length (ticks): " + ", ".join(
    f"{b['from_ticks']}-{'' if b['to_ticks'] is None else b['to_ticks'] - 1}: {b['count']}" for b in rt.get("stall_lengths", [])))
print(f"refused inputs: non-finite {g.get('rejected_nonfinite')}, absurd {g.get('rejected_absurd')}, stale time stamp {g.get('rejected_time')}, plant commands {g.get('plant_rejected_commands')}")
PY
  # The same run file in simulation (byte for byte the lockstep run): what realtime is held to.
  ./target/release/ahc sim "$RUN" -o "$OUT/sim" > /dev/null
  python3 - "$OUT/sim/summary.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
print(f"same run under ahc sim (= lockstep): zeta {100*s['zeta']:.2f} %, delta_max {s['delta_max_m']*1000:.1f} mm")
PY
  echo "resident memory (kB) at 30 s -> 20 s before the end:"
  for p in mru-feeder rt-controller plant-process monitor; do
    echo "  $p ${START[$p]} -> ${END[$p]}"
  done
} | tee "$OUT/soak-report.txt"
