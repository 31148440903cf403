#!/usr/bin/env bash
# What makes taxirl's PPO solve Taxi where Stable-Baselines3's does not (../shared/peers):
# `taxi train --algo ppo --in-process` with its defaults, then with one ingredient of the
# recipe taken away at a time, then with all of them taken away (SB3's setting: no masking,
# the one-hot input, raw rewards). Env steps to solved do not depend on the machine's load.
#
#   bash bench/ppo_ablation.sh [BUILD_DIR] [SEEDS] [GAME] [MAX_SECONDS] > OUT.jsonl
#   bash bench/ppo_ablation.sh build 3 classic 60 > bench/results/ppo-ablation.jsonl
#
# One JSON line per run: the setting, the seed, solved, env_steps, seconds and the final gap.
set -euo pipefail

BUILD_DIR=${1:-build}
SEEDS=${2:-3}
GAME=${3:-classic}
MAX_SECONDS=${4:-60}
TAXI="$BUILD_DIR/deploy/taxi"
[[ -x $TAXI ]] || { echo "ppo_ablation: build taxi in $BUILD_DIR first" >&2; exit 2; }

declare -A SETTINGS=(
  [defaults]=""
  [no-masking]="--masking off"
  [onehot-input]="--encoding onehot"
  [raw-rewards]="--reward-scale 1"
  [none-of-them]="--masking off --encoding onehot --reward-scale 1"
)
for setting in defaults no-masking onehot-input raw-rewards none-of-them; do
  read -r -a extra <<< "${SETTINGS[$setting]}"
  for seed in $(seq 1 "$SEEDS"); do
    "$TAXI" train --algo ppo --in-process --game "$GAME" --seed "$seed" --max-seconds "$MAX_SECONDS" \
      --max-steps 0 --json --quiet "${extra[@]}" |
      python3 -c '
import json, sys
report = json.load(sys.stdin)
print(json.dumps({"setting": sys.argv[1], "options": sys.argv[2], "game": sys.argv[3],
                  "seed": int(sys.argv[4]), "solved": report["solved"],
                  "env_steps": report["env_steps"], "seconds": report["seconds"],
                  "gap": report["gap"]}))' "$setting" "${SETTINGS[$setting]}" "$GAME" "$seed"
  done
done
