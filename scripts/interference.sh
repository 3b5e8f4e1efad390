#!/usr/bin/env bash
# Issue 15, items 13 and 14: the controller's wake-up lateness with `ahc ctl status` in two tight
# loops, or with a flood of 64 KB datagrams (1 000 a second) into the UDP unit, against a quiet
# run, interleaved (quiet, loaded, quiet, loaded…) so that the host's noise falls on both alike.
# LOAD=ctl (default) or LOAD=flood (then every run takes its heave from `ahc mru-sim` over UDP),
# or LOAD=top (issue 14: `ahc top` attached in a tmux session for the whole run), or LOAD=remote
# (issue 14: the loaded runs start the remote bridge, 50 live rows a second on loopback zenoh,
# with `ahc top --remote` in tmux and `ahc watch --remote` attached).
# Optionally against another build (BEFORE=/path/to/its/target/release).
#   scripts/interference.sh [ROUNDS] [SECONDS]
set -euo pipefail
cd "$(dirname "$0")/.."
ROUNDS="${1:-2}"
SECONDS_RUN="${2:-20}"
AFTER="$(pwd)/target/release"
LOAD="${LOAD:-ctl}"
PORT=5712
RPORT=7457
OUT=runs/interference
mkdir -p "$OUT"
builds=("after:$AFTER:$(pwd)/config")
if [ -n "${BEFORE:-}" ]; then builds+=("before:$BEFORE:${BEFORE_CONFIG:?set BEFORE_CONFIG}"); fi

run_one() { # label bin cfg load round
  local label=$1 bin=$2 cfg=$3 load=$4 round=$5
  local run="$OUT/run-$label.toml" prefix="interf-$label-$load-$round-$$" dir="$OUT/$label-$load-$round"
  cat > "$run" <<TOML
base = "$cfg/default.toml"
scenario = "$cfg/scenarios/bench.toml"
controller = "$cfg/controllers/adrc.toml"
controllers = ["$cfg/controllers/adrc.toml"]
plant = "$cfg/plant.toml"
duration_s = $SECONDS_RUN.0
TOML
  if [ "$LOAD" = flood ]; then
    cat >> "$run" <<TOML
[mru]
source = "udp"
bind = "127.0.0.1:$PORT"
format = "tss1"
TOML
  fi
  if [ "$load" = remote ]; then
    cat >> "$run" <<TOML
[remote]
enabled = true
listen = ["tcp/127.0.0.1:$RPORT"]
live_hz = 50
TOML
  fi
  "$bin/ahc" run "$run" --prefix "$prefix" --out "$dir" > "$dir.log" 2>&1 &
  local launcher=$!
  until grep -q "all four connected" "$dir.log" 2>/dev/null; do sleep 0.1; done
  local loops=()
  if [ "$LOAD" = flood ]; then
    "$bin/ahc" mru-sim --scenario sine --rate 20 --to "127.0.0.1:$PORT" --duration "$SECONDS_RUN" > /dev/null 2>&1 &
    loops+=($!)
  fi
  if [ "$load" = flood ]; then
    python3 - "$PORT" "$SECONDS_RUN" <<'PY' &
import socket, sys, time
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
junk, end = b"\xff" * 65000, time.time() + float(sys.argv[2])
while time.time() < end:
    t = time.time()
    for _ in range(100):
        s.sendto(junk, ("127.0.0.1", int(sys.argv[1])))
    time.sleep(max(0.0, 0.1 - (time.time() - t)))
PY
    loops+=($!)
  fi
  local top=""
  if [ "$load" = top ]; then
    top="top-$prefix"
    tmux new-session -d -s "$top" -x 200 -y 50 "$bin/ahc top --prefix $prefix"
  fi
  if [ "$load" = remote ]; then
    local ep="tcp/127.0.0.1:$RPORT"
    until "$bin/ahc" ctl --remote "$ep" status > /dev/null 2>&1; do sleep 0.2; done
    top="top-$prefix"
    tmux new-session -d -s "$top" -x 200 -y 50 "$bin/ahc top --remote $ep"
    "$bin/ahc" watch --remote "$ep" > "$dir-watch.txt" 2>&1 &
    loops+=($!)
  fi
  if [ "$load" = ctl ]; then
    for _ in 1 2; do
      ( while kill -0 $launcher 2>/dev/null; do "$bin/ahc" ctl --prefix "$prefix" status > /dev/null 2>&1 || true; done ) &
      loops+=($!)
    done
  fi
  wait $launcher || true
  if [ -n "$top" ]; then tmux kill-session -t "$top" 2>/dev/null || true; fi
  for l in "${loops[@]}"; do kill "$l" 2>/dev/null || true; done
  python3 - "$dir/summary.json" "$label" "$load" "$round" <<'PY'
import json, sys
s = json.load(open(sys.argv[1])); t = s["timing"]["wake_lateness"]
g = s.get("group", {}); eps = g.get("controller_safe_state_episode_count")
print(f"{sys.argv[2]:6} {sys.argv[3]:5} round {sys.argv[4]}: lateness p50 {t['p50_us']:7.1f} µs  p99 {t['p99_us']:7.1f} µs  p99.9 {t['p99_9_us']:7.1f} µs  max {t['max_us']:8.1f} µs  overruns {s['timing']['overruns']}  safe-state episodes {eps}")
PY
}

for round in $(seq 1 "$ROUNDS"); do
  for b in "${builds[@]}"; do
    IFS=: read -r label bin cfg <<< "$b"
    for load in quiet "$LOAD"; do run_one "$label" "$bin" "$cfg" "$load" "$round"; done
  done
done
