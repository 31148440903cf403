#!/usr/bin/env bash
# taxirl's PPO against the PyTorch A2C a user would run instead (bench/peers/a2c_torch.py),
# in one run on one machine: wall seconds and env steps until the exact greedy score is
# solved (gap < 0.01). For each game and seed 1..SEEDS it runs
#   BUILD_DIR/deploy/taxi train --algo ppo --in-process (its defaults, at most 60 s)
# and then the peer with the same game and seed (its default budget, 120 s of training),
# alternating, so that a change in the machine's load hits both. Each run appends one JSON
# line to OUT.jsonl (program, game, seed, the load average at its start as `uptime` shows
# it, its CPU seconds, the normalised keys solved / seconds_to_solved /
# env_steps_to_solved, and the program's own report under "report"); at the end a table
# per game and program of this invocation's runs.
#
#   bash bench/ppo_vs_peer.sh BUILD_DIR SEEDS GAMES OUT.jsonl
#   bash bench/ppo_vs_peer.sh build 5 "classic three" bench/results/ppo-vs-a2c-torch.jsonl
#
# Take figures only on a quiet machine (load average well under 1 before starting, no build
# running): both programs are timed by the wall clock. Needs Debian's python3-torch (and
# libopenblas0-pthread, which this script loads for the peer alone: torch is several times
# slower on Debian's reference BLAS) and taxirl's Python module in BUILD_DIR/python.
# Timing differences to keep in mind: taxirl's `seconds` includes its exact checks and
# runs its default 2 in-process actors; the peer's excludes its checks and uses one thread.
set -euo pipefail

if [[ $# -ne 4 ]]; then
  echo "usage: bash bench/ppo_vs_peer.sh BUILD_DIR SEEDS GAMES OUT.jsonl" >&2
  exit 2
fi
BUILD_DIR=$1
SEEDS=$2
GAMES=$3
OUT=$4
TAXI="$BUILD_DIR/deploy/taxi"
PEER="$(dirname "$0")/peers/a2c_torch.py"
PYTHON=/usr/bin/python3
OPENBLAS_DIR=/usr/lib/x86_64-linux-gnu/openblas-pthread

[[ -x $TAXI ]] || { echo "ppo_vs_peer: no $TAXI; build taxi in $BUILD_DIR first" >&2; exit 2; }
PYTHONPATH="$BUILD_DIR/python" "$PYTHON" -c "import taxirl, torch" 2> /dev/null || {
  echo "ppo_vs_peer: $PYTHON cannot import taxirl (from $BUILD_DIR/python) and torch" \
    "(apt-get install python3-torch libopenblas0-pthread)" >&2
  exit 2
}
# One thread, as the recipe was measured: torch.set_num_threads(1) does not reach OpenBLAS's
# own threads, which numpy's and torch's small products would otherwise spread over the cores.
peer_env=(PYTHONPATH="$BUILD_DIR/python" OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1)
if [[ -d $OPENBLAS_DIR ]]; then
  peer_env+=(LD_LIBRARY_PATH="$OPENBLAS_DIR${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}")
else
  echo "ppo_vs_peer: warning: no $OPENBLAS_DIR, the peer runs on the reference BLAS" >&2
fi

FOLDER=$(mktemp -d /tmp/taxirl-ppo-vs-peer-XXXXXX)
trap 'rm -rf "$FOLDER"' EXIT
RUNS="$FOLDER/runs.jsonl"
mkdir -p "$(dirname "$OUT")"

# run PROGRAM GAME SEED COMMAND...: runs COMMAND, appends its line to RUNS and OUT.
run() {
  "$PYTHON" - "$@" <<'PY' | tee -a "$OUT" >> "$RUNS"
import json, os, resource, subprocess, sys, time
program, game, seed, *command = sys.argv[1:]
load = os.getloadavg()  # what `uptime` prints: 1, 5 and 15 minutes
before = resource.getrusage(resource.RUSAGE_CHILDREN)
start = time.perf_counter()
finished = subprocess.run(command, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                          stderr=subprocess.PIPE, text=True)
process_seconds = time.perf_counter() - start
after = resource.getrusage(resource.RUSAGE_CHILDREN)
if finished.returncode != 0:
    sys.stderr.write(f"ppo_vs_peer: {program} exited {finished.returncode}:\n"
                     f"{finished.stderr[-2000:]}")
lines = finished.stdout.strip().splitlines()
report = json.loads(lines[-1]) if lines else {}
solved = bool(report.get("solved"))
if program == "taxirl_ppo":  # its report's seconds and env steps stop at the solving check
    to_solved = (report.get("seconds"), report.get("env_steps")) if solved else (None, None)
else:
    to_solved = (report.get("seconds_to_solved"), report.get("env_steps_to_solved"))
print(json.dumps({"program": program, "game": game, "seed": int(seed),
                  "load_average": [round(x, 2) for x in load], "exit_code": finished.returncode,
                  "solved": solved, "seconds_to_solved": to_solved[0],
                  "env_steps_to_solved": to_solved[1], "seconds": report.get("seconds"),
                  "env_steps": report.get("env_steps"),
                  "process_seconds": round(process_seconds, 3),
                  "cpu_seconds": round(after.ru_utime + after.ru_stime
                                       - before.ru_utime - before.ru_stime, 3),
                  "report": report}))
PY
  tail -1 "$RUNS" >&2
}

for game in $GAMES; do
  for seed in $(seq 1 "$SEEDS"); do
    run taxirl_ppo "$game" "$seed" "$TAXI" train --algo ppo --game "$game" --seed "$seed" \
      --in-process --json --quiet --max-seconds 60 --run-dir "$FOLDER/ppo-$game-$seed"
    run a2c_torch "$game" "$seed" env "${peer_env[@]}" "$PYTHON" "$PEER" --game "$game" \
      --seed "$seed"
  done
done

"$PYTHON" - "$RUNS" <<'PY'
import json, math, statistics, sys
runs = [json.loads(line) for line in open(sys.argv[1])]

def median(rows, key):
    # An unsolved run counts as never solved (infinite), so a median is never flattered.
    return statistics.median(r[key] if r["solved"] else math.inf for r in rows)

def shown(value, digits):
    return "-" if math.isinf(value) else f"{value:,.{digits}f}"

print("| game | program | solved | median s to solved | median env steps to solved "
      "| median CPU s per run | peer s / taxirl s |")
print("|---|---|---|---|---|---|---|")
for game in dict.fromkeys(r["game"] for r in runs):
    medians = {}
    for program in ("taxirl_ppo", "a2c_torch"):
        rows = [r for r in runs if r["game"] == game and r["program"] == program]
        medians[program] = median(rows, "seconds_to_solved")
        ratio = ""
        if program == "a2c_torch":
            ratio = ("-" if math.isinf(medians["taxirl_ppo"])
                     else shown(medians["a2c_torch"] / medians["taxirl_ppo"], 1))
        print(f"| {game} | {program} | {sum(r['solved'] for r in rows)} of {len(rows)} "
              f"| {shown(medians[program], 2)} | {shown(median(rows, 'env_steps_to_solved'), 0)} "
              f"| {statistics.median(r['cpu_seconds'] for r in rows):.2f} | {ratio} |")
PY
