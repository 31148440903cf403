#!/usr/bin/env bash
# The real container test: makes the local base image, builds the taxirl image,
# runs `docker-compose up` with a learner and 2 workers on the classic game, scales to 3
# workers mid-run and sees the learner count them, waits for the learner's report (solved),
# checks that CURVE is on (workers train with keys, the health check passes, a client with
# another key is refused), checks that a bad TAXIRL_* value stops the learner with exit status 2 and a message in
# `docker-compose logs`, and ends with `docker-compose down -v`.
#
# Starts dockerd when none is running and stops it again at the end; when dockerd cannot
# start here the test is skipped with a message and exit status 0. Every step runs under a
# timeout; the whole test prints its time. Needs root (dockerd, debootstrap).
#
#   bash deploy/container-test.sh
#
# Environment: TAXIRL_IMAGE (default taxirl:latest), TAXIRL_BASE_IMAGE (default
# local/debian:bookworm-slim, made by deploy/make-base-image.sh), KEEP_LOGS=1 keeps the
# work folder with the logs.
set -euo pipefail
cd "$(dirname "$0")/.."

started=$SECONDS
image=${TAXIRL_IMAGE:-taxirl:latest}
base_image=${TAXIRL_BASE_IMAGE:-local/debian:bookworm-slim}
project=taxirl-container-test
work=$(mktemp -d "${TMPDIR:-/tmp}/taxirl-container-test.XXXXXX")
dockerd_pid=""
compose_up=0

log() { echo "[container-test] $*"; }
elapsed() { echo "$((SECONDS - started)) s"; }
fail() {
  echo "[container-test] FAILED: $*" >&2
  exit 1
}

# docker-compose with the test's project name and a clean environment: only the variables
# of run_env reach the compose file (no deploy/.env, no TAXIRL_* of the shell), and the
# dashboard's host port is a free one, not 8080. `use_env` sets run_env and rebuilds the
# command.
use_env() {
  run_env=("$@")
  compose=(env -i PATH="$PATH" HOME="${HOME:-/root}" ${DOCKER_HOST:+DOCKER_HOST="$DOCKER_HOST"}
    TAXIRL_IMAGE="$image" TAXIRL_HTTP_HOST_PORT= "${run_env[@]}"
    docker-compose --env-file "$work/empty.env" -p "$project" -f deploy/docker-compose.yml)
}
use_env
: > "$work/empty.env"

cleanup() {
  local status=$?
  set +e
  if [ "$compose_up" = 1 ]; then
    timeout 60 "${compose[@]}" logs --no-color -t > "$work/compose.log" 2>&1
    timeout 120 "${compose[@]}" down -v -t 10 > "$work/down.log" 2>&1 ||
      echo "[container-test] warning: docker-compose down -v failed (see $work/down.log)" >&2
  fi
  if [ -n "$dockerd_pid" ]; then
    log "stopping the dockerd it started (pid $dockerd_pid)"
    kill -TERM "$dockerd_pid" 2> /dev/null
    for _ in $(seq 60); do kill -0 "$dockerd_pid" 2> /dev/null || break; sleep 0.5; done
    kill -KILL "$dockerd_pid" 2> /dev/null
  fi
  if [ "$status" -ne 0 ] || [ "${KEEP_LOGS:-0}" = 1 ]; then
    echo "[container-test] logs kept in $work" >&2
    [ -f "$work/compose.log" ] && tail -n 40 "$work/compose.log" >&2
  else
    rm -rf "$work"
  fi
  echo "[container-test] total time: $(elapsed)"
  exit "$status"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

# Runs one step under a timeout: step NAME SECONDS COMMAND...
step() {
  local name=$1 seconds=$2 step_start=$SECONDS
  shift 2
  log "$name ..."
  if ! timeout "$seconds" "$@" > "$work/$name.log" 2>&1; then
    tail -n 30 "$work/$name.log" >&2
    fail "$name (timeout ${seconds} s; log $work/$name.log)"
  fi
  log "$name: ok ($((SECONDS - step_start)) s)"
}

# Waits until COMMAND succeeds: wait_for WHAT SECONDS COMMAND...
wait_for() {
  local what=$1 deadline=$((SECONDS + $2))
  shift 2
  until "$@" > /dev/null 2>&1; do
    [ "$SECONDS" -lt "$deadline" ] || fail "timed out waiting for $what"
    sleep 0.5
  done
}

# --- 1. Tools and dockerd ------------------------------------------------------------------
if [ "$(id -u)" -ne 0 ]; then
  log "SKIPPED: needs root to run dockerd and debootstrap"
  exit 0
fi
step install-tools 900 bash deploy/install-deps.sh docker.io debootstrap
# Debian's docker CLI has BuildKit built in; another docker first on PATH may need buildx.
docker_build=(docker build)
if ! docker buildx version > /dev/null 2>&1 && [ -x /usr/bin/docker ]; then
  docker_build=(/usr/bin/docker build)
fi

if ! timeout 20 docker info > /dev/null 2>&1; then
  log "starting dockerd"
  dockerd -p "$work/dockerd.pid" > "$work/dockerd.log" 2>&1 &
  dockerd_pid=$!
  deadline=$((SECONDS + 60))
  until timeout 10 docker info > /dev/null 2>&1; do
    if ! kill -0 "$dockerd_pid" 2> /dev/null || [ "$SECONDS" -ge "$deadline" ]; then
      tail -n 15 "$work/dockerd.log"
      log "SKIPPED: dockerd cannot start on this machine (log above)"
      kill -KILL "$dockerd_pid" 2> /dev/null || true
      dockerd_pid=""
      exit 0
    fi
    sleep 0.5
  done
  log "dockerd is up ($(elapsed))"
fi

# --- 2. Images -----------------------------------------------------------------------------
step base-image 900 bash deploy/make-base-image.sh "$base_image"
step build-image 1200 env DOCKER_BUILDKIT=1 "${docker_build[@]}" -f deploy/Dockerfile \
  --build-arg BASE_IMAGE="$base_image" -t "$image" .
size=$(docker image inspect -f '{{.Size}}' "$image")
log "image $image: $((size / 1000000)) MB"

# --- 3. A learner and 2 workers, scaled to 3 mid-run --------------------------------------
# The classic game; the first exact check after the start comes after 100,000 pushes (the
# learner checks every eval-interval / rollouts-per-push = 1,600,000 / 16 of them: about a
# minute on a quiet machine, minutes on a loaded one), so the run lasts long enough to add a
# worker and ask the learner for its count; the learner stops at the first solved check.
# With a much shorter interval the learner can finish before the health check, and the
# scale-up's `compose up` then starts it again.
use_env TAXIRL_GAME=classic TAXIRL_SEED=7 TAXIRL_JSON=true TAXIRL_EVAL_INTERVAL=1600000 \
  TAXIRL_MAX_SECONDS=900
timeout 120 "${compose[@]}" down -v -t 5 > /dev/null 2>&1 || true
compose_up=1
up_time=$(date +%s.%N)
step compose-up 180 "${compose[@]}" up -d --no-build --scale worker=2
learner=$(timeout 60 "${compose[@]}" ps -q learner)
[ -n "$learner" ] || fail "no learner container"

learner_logs() { timeout 60 "${compose[@]}" logs --no-color learner 2>&1; }
alive() { learner_logs | grep -qE "registered.*, $1 alive"; }
wait_for "the learner to count 2 workers" 120 alive 2
log "the learner counts 2 workers ($(elapsed))"
step scale-to-3 120 "${compose[@]}" up -d --no-build --no-recreate --scale worker=3
wait_for "the learner to count 3 workers" 120 alive 3
log "the learner counts 3 workers ($(elapsed))"
# CURVE is on: the health check passes (the status key is on the learner's list).
health=$(docker inspect -f '{{.State.Health.Status}}' "$learner")
[ "$health" = healthy ] || fail "the learner's health check says $health with CURVE on"
# The learner's own count, asked inside its container as the health check does, with the
# status key (the container's TAXIRL_JSON=true makes it one JSON object).
keys=/etc/taxirl/keys
status=$(timeout 30 docker exec "$learner" taxi status --quiet --connect tcp://127.0.0.1:5555 \
  --curve-key $keys/status.key --curve-server-key $keys/learner.pub) ||
  fail "taxi status in the learner container failed: $status"
log "taxi status in the learner container: $status"
echo "$status" | grep -q '"workers_alive":3' || fail "taxi status does not count 3 workers"
# A client with a key of its own, not on the list, gets no answer: CURVE refuses it.
if timeout 30 docker exec "$learner" sh -c "taxi keygen --quiet --out /tmp/stranger --name x &&
    taxi status --quiet --timeout-ms 2000 --connect tcp://127.0.0.1:5555 \
      --curve-key /tmp/stranger/x.key --curve-server-key $keys/learner.pub" > /dev/null 2>&1; then
  fail "a client whose key is not on the list was answered"
fi
log "a client with another key is refused"

wait_for "the learner to finish" 900 \
  sh -c "[ \"\$(docker inspect -f '{{.State.Status}}' $learner)\" = exited ]"
exit_code=$(docker inspect -f '{{.State.ExitCode}}' "$learner")
learner_logs > "$work/learner.log"
report=$(grep -E '^[^{]*\{"algorithm"' "$work/learner.log" | tail -n 1 | sed 's/^[^{]*//')
log "learner exit status $exit_code, report: $report"
[ "$exit_code" = 0 ] || fail "the learner exited with $exit_code"
echo "$report" | grep -q '"solved":true' || fail "the learner's report does not say solved"
echo "$report" | grep -q '"game":"classic"' || fail "the report is not for the classic game"
workers=$(echo "$report" | sed -E 's/.*"workers":([0-9]+).*/\1/')
[ "$workers" -ge 3 ] || fail "the report counts $workers workers, wanted 3"
grep -qE 'progress|version [0-9]+ \|' "$work/learner.log" || fail "no progress line in the logs"

# Cold start: from `docker-compose up` to the first progress line with a gradient applied.
first=$(timeout 60 "${compose[@]}" logs --no-color -t learner 2>&1 |
  grep -E 'version [1-9][0-9]* \|' | head -n 1 |
  grep -oE '[0-9]{4}-[0-9]{2}-[0-9]{2}T[0-9:.]+Z?' | head -n 1)
if [ -n "$first" ]; then
  cold=$(echo "$(date -d "$first" +%s.%N) - $up_time" | bc)
  log "cold start (up to first gradient applied): ${cold} s"
fi
wait_for "every worker to leave" 60 sh -c \
  "! docker ps -q --filter label=com.docker.compose.project=$project \
     --filter label=com.docker.compose.service=worker | grep -q ."
for container in $(timeout 60 "${compose[@]}" ps -q worker); do
  code=$(docker inspect -f '{{.State.ExitCode}}' "$container")
  [ "$code" = 0 ] || fail "worker $container exited with $code"
done
log "3 workers left by themselves with status 0"
step compose-down 120 "${compose[@]}" down -v -t 10

# --- 4. A bad TAXIRL_* value stops the learner with exit status 2 -------------------------
use_env TAXIRL_GAME=chess
step compose-up-bad 120 "${compose[@]}" up -d --no-build learner
learner=$(timeout 60 "${compose[@]}" ps -q learner)
# restart: on-failure:5 retries it; once it has stopped for good its exit status is the
# program's (while it is running again after a retry, docker reports 0).
wait_for "the learner with a bad option to stop retrying" 90 sh -c \
  "[ \"\$(docker inspect -f '{{.State.Status}}' $learner)\" = exited ]"
exit_code=$(docker inspect -f '{{.State.ExitCode}}' "$learner")
learner_logs > "$work/bad.log"
[ "$exit_code" = 2 ] || fail "TAXIRL_GAME=chess: exit status $exit_code, wanted 2"
grep TAXIRL_GAME "$work/bad.log" | grep chess | grep -q classic ||
  fail "TAXIRL_GAME=chess: no message naming the variable and what it accepts in the logs"
log "TAXIRL_GAME=chess: exit status 2, logs: $(grep -m1 TAXIRL_GAME "$work/bad.log")"
step compose-down-bad 120 "${compose[@]}" down -v -t 5
compose_up=0

log "PASSED ($(elapsed))"
