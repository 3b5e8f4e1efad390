#!/usr/bin/env bash
# The fault-injection tests at full length: 20 SIGKILL rounds per process (half of them during
# start-up), then SIGSTOP of each process. Prints the counts; CI runs the same tests with 2 rounds.
#   scripts/faults.sh [rounds]
set -euo pipefail
cd "$(dirname "$0")/.."
AHC_KILL_ROUNDS="${1:-20}" cargo test --release -p ahc-cli --test faults -- --nocapture --test-threads 1 2>&1 \
  | grep -E "^(SIGKILL|SIGSTOP|  [a-z-]+:|test |thread)" || true
