#!/usr/bin/env bash
# Issue 14's remote target: how late the group's windows and events reach a second zenoh session
# on loopback, through the bridge with mutual TLS and control on. A realtime group for $1 seconds
# (default 60); `ahc watch --remote` attached for the whole run; every 2 s `ahc ctl --remote`
# switches between two controllers (each switch is an event). Prints watch's delay percentiles.
#   scripts/remote-latency.sh [SECONDS]
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_RUN="${1:-60}"
OUT=runs/remote-latency
rm -rf "$OUT"; mkdir -p "$OUT"
cargo build --release --workspace --quiet
bin="$(pwd)/target/release"
cfg="$(pwd)/config"
scripts/remote-certs.sh "$OUT/certs" > /dev/null
PORT=7458
EP="tls/127.0.0.1:$PORT"
cat > "$OUT/run.toml" <<TOML
base = "$cfg/default.toml"
scenario = "$cfg/scenarios/sea.toml"
controller = "$cfg/controllers/adrc.toml"
controllers = ["$cfg/controllers/adrc.toml", "$cfg/controllers/adrc-start.toml"]
plant = "$cfg/plant.toml"
duration_s = $SECONDS_RUN.0
[remote]
enabled = true
listen = ["$EP"]
control = true
[remote.tls]
ca = "certs/ca.pem"
cert = "certs/bridge.pem"
key = "certs/bridge-key.pem"
TOML
TLS=(--tls-ca "$OUT/certs/ca.pem" --tls-cert "$OUT/certs/operator.pem" --tls-key "$OUT/certs/operator-key.pem")
"$bin/ahc" run "$OUT/run.toml" --out "$OUT/run" > "$OUT/run.log" 2>&1 &
launcher=$!
until "$bin/ahc" ctl --remote "$EP" "${TLS[@]}" status > /dev/null 2>&1; do sleep 0.2; done
"$bin/ahc" watch --remote "$EP" "${TLS[@]}" > "$OUT/watch.txt" 2>&1 &
watch=$!
sleep 2
to=adrc-start
while kill -0 $launcher 2>/dev/null; do
  "$bin/ahc" ctl --remote "$EP" "${TLS[@]}" switch "$to" > /dev/null 2>&1 || true
  if [ "$to" = adrc-start ]; then to=adrc; else to=adrc-start; fi
  sleep 2
done
wait $launcher || true
wait $watch || true
echo "remote latency, $SECONDS_RUN s realtime, $(date -u +%FT%TZ), $(uname -r), $(nproc) CPUs"
tail -2 "$OUT/watch.txt"
python3 - "$OUT/run/summary.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1])); t = s["timing"]["wake_lateness"]
print(f"the group: zeta {100*s['zeta']:.2f} %, lateness p99 {t['p99_us']} us, p99.9 {t['p99_9_us']} us, switches {len(s['group']['events'])}")
PY
