#!/usr/bin/env bash
# End to end: seconds and env steps until solved, steps/s, the share of
# time workers wait on the learner, and the CPU the run cost, for each game, worker count
# and rollouts per push, over seeds; "0 workers" is `taxi train --in-process`.
#
#   bench/e2e_bench.sh [BUILD_DIR] [SEEDS] [GAMES] [WORKER_COUNTS] [ROLLOUTS_PER_PUSH]
#   bench/e2e_bench.sh build 5 "classic three" "0 1 2 4" "1 8 32"
#   WORKER_ARGS="--pushes-in-flight 2" bench/e2e_bench.sh build 5 classic 2
#   LEARNER_ARGS="--learning-rate 2.8e-3" bench/e2e_bench.sh build 5 classic "0 2"  # learner and in-process
#   PIN=off bench/e2e_bench.sh build 5 classic 2     # processes not pinned
#   NICE=0 bench/e2e_bench.sh build 5 classic 2      # workers at the learner's priority
#   FIXED_SECONDS=3 bench/e2e_bench.sh build 3 classic "0 2"  # steady steps/s: 3 s, no stop when solved
#
# Each distributed run is one taxi-learner and N taxi-worker processes on a private ipc://
# endpoint, as `taxi train --workers N` starts them, with the default options but
# --rollouts-per-push; worker k of seed s gets seed 1000*s+k. As taxi train pins them (PIN=on,
# the default), the learner runs on the last processor and worker k on processor k-1 modulo
# their number, and the workers run NICE (default 5, as taxi train's --worker-nice) steps below
# the learner's priority. "seconds" is the learner's:
# from the first worker's registration to the solved exact check, exact checks included
# (in-process: from the start of training). "cpu_seconds" is user+system CPU of every
# process of the run (getrusage through /usr/bin/time), the figure to trust on a loaded
# machine; "learner_cpu_us_per_step" is the learner process's CPU (in-process: the whole run's)
# per env step, exact checks included; "learner_us_per_push" is the learner's own CPU per
# push (its log). Prints one
# JSON object per run, then one summary object per (game, workers, rollouts) with medians.
set -euo pipefail

BUILD_DIR=${1:-build}
SEEDS=${2:-5}
GAMES=${3:-"classic three"}
WORKER_COUNTS=${4:-"0 1 2 4"}
ROLLOUTS=${5:-"default"}
read -r -a WORKER_OPTIONS <<< "${WORKER_ARGS:-}"  # more options for every taxi-worker
read -r -a LEARNER_OPTIONS <<< "${LEARNER_ARGS:-}"  # more options for taxi-learner and --in-process
PIN=${PIN:-on}
NICE=${NICE:-5}
LIMITS=(--max-steps 5000000 --max-seconds 120)
[[ -n ${FIXED_SECONDS:-} ]] && LIMITS=(--max-seconds "$FIXED_SECONDS" --stop-when-solved no)
PROCESSORS=$(nproc)
pin_to() { [[ $PIN == on && $PROCESSORS -gt 1 ]] && echo "--cpu $1"; true; }
LEARNER="$BUILD_DIR/learner/taxi-learner"
WORKER="$BUILD_DIR/worker/taxi-worker"
TAXI="$BUILD_DIR/deploy/taxi"
[[ -x $LEARNER && -x $WORKER && -x $TAXI ]] || { echo "e2e_bench: build taxi, taxi-learner and taxi-worker in $BUILD_DIR first" >&2; exit 2; }
[[ -x /usr/bin/time ]] || { echo "e2e_bench: needs /usr/bin/time (apt-get install time)" >&2; exit 2; }

FOLDER=$(mktemp -d /tmp/taxirl-e2e-XXXXXX)
PIDS=()
cleanup() {
  for pid in "${PIDS[@]}"; do kill -KILL "$pid" 2>/dev/null || true; done
  wait 2>/dev/null || true
  rm -rf "$FOLDER"
}
trap cleanup EXIT

RUNS="$FOLDER/runs.jsonl"
TIME_FORMAT="%U %S"
for game in $GAMES; do
  for workers in $WORKER_COUNTS; do
    for rollouts in $ROLLOUTS; do
      rollout_args=()
      [[ $rollouts != default ]] && rollout_args=(--rollouts-per-push "$rollouts")
      for seed in $(seq 1 "$SEEDS"); do
        rm -f "$FOLDER"/*.time "$FOLDER"/*.json "$FOLDER"/*.err
        if [[ $workers == 0 ]]; then
          /usr/bin/time -o "$FOLDER/learner.time" -f "$TIME_FORMAT" \
            "$TAXI" train --in-process --json --game "$game" --seed "$seed" "${LIMITS[@]}" "${LEARNER_OPTIONS[@]}" \
            > "$FOLDER/learner.json" 2> "$FOLDER/learner.err" || true
        else
          endpoint="ipc://$FOLDER/l.sock"
          PIDS=()
          /usr/bin/time -o "$FOLDER/learner.time" -f "$TIME_FORMAT" \
            "$LEARNER" --quiet --log-level info --progress-interval 0 --json --bind "$endpoint" \
            --game "$game" --seed "$seed" "${LIMITS[@]}" \
            --workers "$workers" "${rollout_args[@]}" "${LEARNER_OPTIONS[@]}" $(pin_to $((PROCESSORS - 1))) > "$FOLDER/learner.json" 2> "$FOLDER/learner.err" &
          PIDS+=("$!")
          for k in $(seq 1 "$workers"); do
            /usr/bin/time -o "$FOLDER/w$k.time" -f "$TIME_FORMAT" \
              "$WORKER" --quiet --log-level warn --json --nice "$NICE" --connect "$endpoint" --id "w$k" \
              --seed $((1000 * seed + k)) --give-up-after 30 "${WORKER_OPTIONS[@]}" $(pin_to $(((k - 1) % PROCESSORS))) > "$FOLDER/w$k.json" 2> "$FOLDER/w$k.err" &
            PIDS+=("$!")
          done
          wait "${PIDS[@]}" || true
        fi
        python3 - "$FOLDER" "$workers" "$game" "$seed" "$rollouts" "${WORKER_ARGS:-}" "$PIN" "$NICE" "${LEARNER_ARGS:-}" >> "$RUNS" <<'PY'
import glob, json, re, sys
folder, workers, game, seed, rollouts = sys.argv[1], int(sys.argv[2]), sys.argv[3], int(sys.argv[4]), sys.argv[5]
worker_args, pin, nice, learner_args = sys.argv[6], sys.argv[7], int(sys.argv[8]), sys.argv[9]
learner = json.loads(open(f"{folder}/learner.json").read().strip().splitlines()[-1])
cpu_of = lambda t: sum(map(float, open(t).read().split()[-2:]))
cpu = sum(cpu_of(t) for t in glob.glob(f"{folder}/*.time"))
learner_cpu = cpu_of(f"{folder}/learner.time")
run = {"game": game, "workers": workers, "rollouts_per_push": rollouts, "seed": seed,
       "solved": learner["solved"], "seconds": learner["seconds"], "env_steps": learner["env_steps"],
       "updates": learner["updates"], "steps_per_second": learner["steps_per_second"],
       "cpu_seconds": round(cpu, 3), "cpu_us_per_step": round(1e6 * cpu / max(learner["env_steps"], 1), 3),
       "learner_cpu_us_per_step": round(1e6 * learner_cpu / max(learner["env_steps"], 1), 3)}
if learner_args:
    run["learner_args"] = learner_args
if workers > 0:
    run["worker_args"] = worker_args
    run["pin"] = pin
    run["nice"] = nice
    ws = [json.loads(open(f"{folder}/w{k}.json").read().strip().splitlines()[-1]) for k in range(1, workers + 1)]
    run["worker_waiting_share"] = round(sum(w["seconds_waiting"] for w in ws) / max(sum(w["seconds"] for w in ws), 1e-9), 3)
    run["rejected_stale"] = learner["rejected_stale"]
    cost = re.search(r"([0-9.]+) us CPU per push; exact checks [0-9.]+ s \(([0-9.]+)%", open(f"{folder}/learner.err").read())
    if cost:
        run["learner_us_per_push"] = float(cost.group(1))
        run["exact_check_share"] = float(cost.group(2)) / 100
print(json.dumps(run))
PY
        tail -1 "$RUNS"
      done
    done
  done
done

python3 - "$RUNS" <<'PY'
import json, statistics, sys
runs = [json.loads(line) for line in open(sys.argv[1])]
groups = {}
for run in runs:
    groups.setdefault((run["game"], run["workers"], run["rollouts_per_push"], run.get("worker_args", ""),
                       run.get("pin", ""), run.get("nice", 0), run.get("learner_args", "")), []).append(run)
def median(group, key):
    values = [r[key] for r in group if key in r]
    return statistics.median(values) if values else None
for (game, workers, rollouts, worker_args, pin, nice, learner_args), group in groups.items():
    print(json.dumps({"summary": True, "game": game, "workers": workers, "rollouts_per_push": rollouts,
                      "worker_args": worker_args, "pin": pin, "nice": nice, "learner_args": learner_args,
                      "runs": len(group), "solved": sum(r["solved"] for r in group),
                      "median_seconds": round(median(group, "seconds"), 3),
                      "max_seconds": round(max(r["seconds"] for r in group), 3),
                      "median_env_steps": int(median(group, "env_steps")),
                      "median_steps_per_second": int(median(group, "steps_per_second")),
                      "median_cpu_us_per_step": median(group, "cpu_us_per_step"),
                      "median_learner_cpu_us_per_step": median(group, "learner_cpu_us_per_step"),
                      "median_learner_us_per_push": median(group, "learner_us_per_push"),
                      "median_exact_check_share": median(group, "exact_check_share"),
                      "median_worker_waiting_share": median(group, "worker_waiting_share")}))
PY
