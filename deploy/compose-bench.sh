#!/usr/bin/env bash
# Measures the deploy numbers of bench/RESULTS.md: the runtime image's size, cold
# start (from `docker-compose up` to the first gradient applied) and the steps/s of one fixed
# run under docker-compose with 2 workers against the same run as plain processes, with the
# same binaries (copied out of the image) and the same TAXIRL_* environment. Rounds
# alternate compose and plain so that the machine's load hits both alike.
#
#   bash deploy/compose-bench.sh [ROUNDS]      (default 3; needs dockerd and the image,
#                                               e.g. after deploy/container-test.sh)
set -euo pipefail
cd "$(dirname "$0")/.."

rounds=${1:-3}
image=${TAXIRL_IMAGE:-taxirl:latest}
project=taxirl-compose-bench
work=$(mktemp -d "${TMPDIR:-/tmp}/taxirl-compose-bench.XXXXXX")
: > "$work/empty.env"
# A fixed amount of work: 20 s of training after the first worker registers, not "until
# solved", so both sides measure the same thing.
run_env=(TAXIRL_GAME=classic TAXIRL_SEED=7 TAXIRL_JSON=true TAXIRL_STOP_WHEN_SOLVED=no
  TAXIRL_MAX_SECONDS=20 TAXIRL_QUIET=true)
compose=(env -i PATH="$PATH" HOME="${HOME:-/root}" TAXIRL_IMAGE="$image" "${run_env[@]}"
  docker-compose --env-file "$work/empty.env" -p "$project" -f deploy/docker-compose.yml)
pids=()
cleanup() {
  for pid in "${pids[@]}"; do kill -KILL "$pid" 2> /dev/null || true; done
  timeout 120 "${compose[@]}" down -v -t 5 > /dev/null 2>&1 || true
  rm -rf "$work"
}
trap cleanup EXIT

docker image inspect "$image" > /dev/null || {
  echo "no image $image: run deploy/container-test.sh first" >&2
  exit 1
}
echo "image $image: $(docker image inspect -f '{{.Size}}' "$image" | awk '{printf "%.1f MB", $1 / 1e6}')"
container=$(docker create "$image")
for program in taxi-learner taxi-worker; do
  docker cp "$container:/usr/local/bin/$program" "$work/$program" > /dev/null
done
docker rm "$container" > /dev/null

field() { sed -E "s/.*\"$1\":([0-9.e+]+).*/\1/"; }

plain_run() {
  local port=$((20000 + RANDOM % 20000))
  env -i PATH="$PATH" "${run_env[@]}" TAXIRL_BIND="tcp://127.0.0.1:$port" \
    timeout 120 "$work/taxi-learner" > "$work/plain.json" 2> "$work/plain.err" &
  local learner=$!
  pids=("$learner")
  for seed in 1 2; do
    env -i PATH="$PATH" TAXIRL_QUIET=true TAXIRL_CONNECT="tcp://127.0.0.1:$port" \
      TAXIRL_SEED="$seed$RANDOM" timeout 120 "$work/taxi-worker" > /dev/null 2>&1 &
    pids+=($!)
  done
  wait "${pids[@]}"
  pids=()
  grep -E '\{"algorithm"' "$work/plain.json" | tail -n 1 | field steps_per_second
}

compose_run() {
  timeout 120 "${compose[@]}" down -v -t 5 > /dev/null 2>&1 || true
  local up
  up=$(date +%s.%N)
  timeout 120 "${compose[@]}" up -d --no-build --scale worker=2 > /dev/null 2>&1
  local learner
  learner=$(timeout 60 "${compose[@]}" ps -q learner)
  timeout 120 docker wait "$learner" > /dev/null
  timeout 60 "${compose[@]}" logs --no-color -t learner > "$work/compose.log" 2>&1
  local first
  first=$(grep -E 'version [1-9][0-9]* \|' "$work/compose.log" | head -n 1 |
    grep -oE '[0-9]{4}-[0-9]{2}-[0-9]{2}T[0-9:.]+Z?' | head -n 1)
  timeout 120 "${compose[@]}" down -v -t 5 > /dev/null 2>&1
  # "steps/s cold-start-seconds"
  echo "$(grep -E '\{"algorithm"' "$work/compose.log" | tail -n 1 | field steps_per_second)" \
    "$(echo "$(date -d "$first" +%s.%N) - $up" | bc)"
}

printf '%-6s %16s %16s %8s %14s\n' round compose_steps/s plain_steps/s ratio cold_start_s
for round in $(seq "$rounds"); do
  read -r c cold < <(compose_run)
  p=$(plain_run)
  printf '%-6s %16.0f %16.0f %8.3f %14.2f\n' "$round" "$c" "$p" "$(echo "$c / $p" | bc -l)" \
    "$cold"
done
