#!/usr/bin/env bash
# One algorithm in both modes: `taxi train --in-process` and `taxi train` over the service,
# the same options and the same seeds in one run, until solved. For each game, network,
# rollouts per push and mode, over seeds 1..SEEDS: solved share, median seconds and env
# steps to solved, median env steps/s. Both modes start `--workers N` (processes, or
# in-process actors); a run that does not solve stops at the limits below.
#
#   bench/mode_sweep.sh [BUILD_DIR] [SEEDS] [GAMES] [NETWORKS] [ROLLOUTS_PER_PUSH] [MODES]
#   bench/mode_sweep.sh build 5 "classic three" "default heavy" "1 4 16" "in-process 2"
#   ALGO=a2c bench/mode_sweep.sh build 5 classic default 1 "in-process 2"
#   ARGS="--learning-rate 1e-3" bench/mode_sweep.sh ...   # more options for every run
#
# NETWORKS: "default" (the defaults' network) or "heavy" (--encoding onehot --hidden
# 128,128). MODES: "in-process" or a worker count; WORKERS (default 2) sets the in-process
# actors, so that the two modes run the same workers. Prints one JSON object per run, then
# one summary object per group.
set -euo pipefail

BUILD_DIR=${1:-build}
SEEDS=${2:-5}
GAMES=${3:-"classic three"}
NETWORKS=${4:-"default heavy"}
ROLLOUTS=${5:-"16"}
MODES=${6:-"in-process 2"}
ALGO=${ALGO:-a3c}
WORKERS=${WORKERS:-2}
read -r -a EXTRA <<< "${ARGS:-}"
LIMITS=(--max-steps "${MAX_STEPS:-10000000}" --max-seconds "${MAX_SECONDS:-60}")
TAXI="$BUILD_DIR/deploy/taxi"
[[ -x $TAXI ]] || { echo "mode_sweep: build taxi (and taxi-learner, taxi-worker) in $BUILD_DIR first" >&2; exit 2; }

FOLDER=$(mktemp -d /tmp/taxirl-modes-XXXXXX)
trap 'rm -rf "$FOLDER"' EXIT
RUNS="$FOLDER/runs.jsonl"
run=0
for game in $GAMES; do
  for network in $NETWORKS; do
    network_args=()
    [[ $network == heavy ]] && network_args=(--encoding onehot --hidden 128,128)
    for rollouts in $ROLLOUTS; do
      for mode in $MODES; do
        mode_args=(--in-process --workers "$WORKERS")
        [[ $mode != in-process ]] && mode_args=(--workers "$mode")
        for seed in $(seq 1 "$SEEDS"); do
          run=$((run + 1))
          "$TAXI" train --json --quiet --algo "$ALGO" --game "$game" --seed "$seed" \
            --rollouts-per-push "$rollouts" "${network_args[@]}" "${mode_args[@]}" "${LIMITS[@]}" \
            "${EXTRA[@]}" --run-dir "$FOLDER/run$run" > "$FOLDER/report.json" 2> "$FOLDER/err" || true
          python3 - "$FOLDER/report.json" "$game" "$network" "$rollouts" "$mode" "$seed" "$ALGO" \
            >> "$RUNS" <<'PY'
import json, sys
path, game, network, rollouts, mode, seed, algo = sys.argv[1:]
text = open(path).read().strip()
report = json.loads(text) if text else {}
print(json.dumps({"algorithm": algo, "game": game, "network": network, "rollouts_per_push": int(rollouts),
                  "mode": mode, "seed": int(seed), "solved": report.get("solved", False),
                  "seconds": report.get("seconds"), "env_steps": report.get("env_steps"),
                  "updates": report.get("updates"), "steps_per_second": report.get("steps_per_second"),
                  "gap": report.get("gap")}))
PY
          tail -1 "$RUNS"
        done
      done
    done
  done
done

python3 - "$RUNS" <<'PY'
import json, statistics, sys
runs = [json.loads(line) for line in open(sys.argv[1])]
groups = {}
for r in runs:
    groups.setdefault((r["algorithm"], r["game"], r["network"], r["rollouts_per_push"], r["mode"]), []).append(r)
for (algo, game, network, rollouts, mode), group in groups.items():
    solved = [r for r in group if r["solved"]]
    def median(key, rows):
        values = [r[key] for r in rows if r[key] is not None]
        return statistics.median(values) if values else None
    print(json.dumps({"summary": True, "algorithm": algo, "game": game, "network": network,
                      "rollouts_per_push": rollouts, "mode": mode, "runs": len(group),
                      "solved": len(solved),
                      # Over every run: an unsolved one counts with its limit, so a median
                      # is never better than the runs that did not solve.
                      "median_seconds": median("seconds", group),
                      "median_env_steps": median("env_steps", group),
                      "median_steps_per_second": median("steps_per_second", group)}))
PY
