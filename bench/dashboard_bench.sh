#!/usr/bin/env bash
# The dashboard's cost: env steps per second of ONE learner run with two
# workers, in alternating windows with nobody polling the dashboard and with a poller
# fetching what the open page fetches every second (/api/stats, /api/workers,
# /api/policy, /api/curve) plus /metrics, and the page itself every 10 s.
#
#   bench/dashboard_bench.sh [BUILD_DIR] [WINDOWS] [WINDOW_SECONDS] [POLLER]
#   bench/dashboard_bench.sh build 10 8 curl        (POLLER: curl or chromium)
#
# The same run throughout, so both conditions see the same learning phase and load; the
# windows alternate (off, on, off, on, ...) so that drift of the machine's load falls on
# both. Per window: env steps from the learner's /metrics at its ends (read in both
# conditions), and the learner's own CPU seconds from /proc. Prints one JSON line per
# window and a summary with the median steps/s of each condition and their ratio.
set -euo pipefail

BUILD_DIR=${1:-build}
WINDOWS=${2:-10}
WINDOW_SECONDS=${3:-8}
POLLER=${4:-curl}
LEARNER="$BUILD_DIR/learner/taxi-learner"
WORKER="$BUILD_DIR/worker/taxi-worker"
[[ -x $LEARNER && -x $WORKER ]] || { echo "dashboard_bench: build taxi-learner and taxi-worker in $BUILD_DIR first" >&2; exit 2; }

FOLDER=$(mktemp -d /tmp/taxirl-dashboard-bench-XXXXXX)
PIDS=()
POLL_PID=""
cleanup() {
  [[ -n $POLL_PID ]] && kill -KILL "$POLL_PID" 2>/dev/null || true
  for pid in "${PIDS[@]}"; do kill -KILL "$pid" 2>/dev/null || true; done
  wait 2>/dev/null || true
  rm -rf "$FOLDER"
}
trap cleanup EXIT

endpoint="ipc://$FOLDER/l.sock"
"$LEARNER" --quiet --log-level warn --progress-interval 0 --json --bind "$endpoint" \
  --game three --seed 1 --stop-when-solved no --max-steps 0 --max-seconds 3600 \
  --http 127.0.0.1:0 > "$FOLDER/learner.json" 2> "$FOLDER/learner.err" &
LEARNER_PID=$!
PIDS+=("$LEARNER_PID")
for k in 1 2; do
  "$WORKER" --quiet --connect "$endpoint" --seed "$k" --id "worker-$k" > /dev/null 2>&1 &
  PIDS+=($!)
done
port=""
for _ in $(seq 1 600); do
  port=$(sed -n 's|.*dashboard at http://127.0.0.1:\([0-9]*\)/.*|\1|p' "$FOLDER/learner.err")
  [[ -n $port ]] && break
  sleep 0.1
done
[[ -n $port ]] || { echo "dashboard_bench: the learner logged no dashboard" >&2; cat "$FOLDER/learner.err" >&2; exit 1; }
base="http://127.0.0.1:$port"

env_steps() { curl -sf "$base/metrics" | awk '$1 == "taxirl_env_steps_total" { print $2 }'; }
cpu_seconds() {  # utime + stime of the learner, in seconds
  awk -v hz="$(getconf CLK_TCK)" '{ print ($14 + $15) / hz }' "/proc/$LEARNER_PID/stat"
}
dashboard_cpu_seconds() {  # of the learner's threads named dashboard-* (HTTP and curve)
  local total=0 task
  for task in /proc/$LEARNER_PID/task/*; do
    [[ $(cat "$task/comm" 2>/dev/null) == dashboard-* ]] || continue
    total=$(awk -v t="$total" -v hz="$(getconf CLK_TCK)" '{ print t + ($14 + $15) / hz }' "$task/stat")
  done
  echo "$total"
}

poll() {
  case $POLLER in
    curl)
      local n=0
      while true; do
        curl -sf -o /dev/null "$base/api/stats" -o /dev/null "$base/api/workers" \
          -o /dev/null "$base/api/policy?passenger=0&destination=3&delivered=0" \
          -o /dev/null "$base/api/curve?since=1000000" -o /dev/null "$base/metrics"
        (( n++ % 10 == 0 )) && curl -sf -o /dev/null "$base/"
        sleep 1
      done ;;
    chromium)
      exec chromium --headless --no-sandbox --disable-gpu --disable-quic --no-first-run \
        --disable-background-networking --disable-component-update --disable-sync \
        --user-data-dir="$FOLDER/profile" --remote-debugging-port=0 "$base/" > /dev/null 2>&1 ;;
  esac
}

# Warm up: past the first registrations and exact checks.
sleep "$WINDOW_SECONDS"
for w in $(seq 1 "$WINDOWS"); do
  polled=$(( w % 2 == 0 ))
  if (( polled )); then poll & POLL_PID=$!; fi
  steps0=$(env_steps); cpu0=$(cpu_seconds); dash0=$(dashboard_cpu_seconds); t0=$(date +%s.%N)
  sleep "$WINDOW_SECONDS"
  steps1=$(env_steps); cpu1=$(cpu_seconds); dash1=$(dashboard_cpu_seconds); t1=$(date +%s.%N)
  if (( polled )); then kill "$POLL_PID" 2>/dev/null || true; wait "$POLL_PID" 2>/dev/null || true; POLL_PID=""; fi
  awk -v w="$w" -v p="$polled" -v s0="$steps0" -v s1="$steps1" -v c0="$cpu0" -v c1="$cpu1" \
      -v d0="$dash0" -v d1="$dash1" -v t0="$t0" -v t1="$t1" \
      -v load="$(cut -d' ' -f1 /proc/loadavg)" 'BEGIN {
    printf "{\"window\":%d,\"polled\":%s,\"steps_per_second\":%.1f,\"learner_cpu_share\":%.4f,\"dashboard_cpu_share\":%.5f,\"learner_cpu_us_per_step\":%.3f,\"load\":%s}\n",
      w, p ? "true" : "false", (s1 - s0) / (t1 - t0), (c1 - c0) / (t1 - t0), (d1 - d0) / (t1 - t0),
      1e6 * (c1 - c0) / (s1 - s0), load }' | tee -a "$FOLDER/windows.jsonl"
done

python3 - "$FOLDER/windows.jsonl" "$POLLER" <<'PY'
import json, statistics, sys
rows = [json.loads(line) for line in open(sys.argv[1])]
def median(key, polled):
    return statistics.median(r[key] for r in rows if r["polled"] == polled)
off, on = median("steps_per_second", False), median("steps_per_second", True)
print(json.dumps({"poller": sys.argv[2], "windows": len(rows),
                  "steps_per_second_unpolled": round(off, 1), "steps_per_second_polled": round(on, 1),
                  "ratio_polled_to_unpolled": round(on / off, 4),
                  "learner_cpu_share_unpolled": round(median("learner_cpu_share", False), 4),
                  "learner_cpu_share_polled": round(median("learner_cpu_share", True), 4),
                  "dashboard_cpu_share_unpolled": round(median("dashboard_cpu_share", False), 5),
                  "dashboard_cpu_share_polled": round(median("dashboard_cpu_share", True), 5),
                  "learner_cpu_us_per_step_unpolled": round(median("learner_cpu_us_per_step", False), 3),
                  "learner_cpu_us_per_step_polled": round(median("learner_cpu_us_per_step", True), 3)}))
PY
