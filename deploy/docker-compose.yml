# taxirl on one machine: one learner and N workers from one image (deploy/Dockerfile).
#
#   docker-compose -f deploy/docker-compose.yml up -d --build --scale worker=3
#   docker-compose -f deploy/docker-compose.yml logs -f learner
#   docker-compose -f deploy/docker-compose.yml down          (-v also drops the checkpoints)
#
# Every option of taxi-learner and taxi-worker comes from a TAXIRL_* variable (SPEC 7):
# set them in the shell or in deploy/.env (see deploy/.env.example). A variable left empty
# means the program's own default; a bad value stops the container with exit status 2 and a
# message naming the option, shown by `docker-compose logs`.
#
# Secure by default (SPEC 6): the learner binds a network address, so CURVE is on. The
# one-shot `keys` service makes the key pairs once into the taxirl-keys volume (learner,
# worker, status; kept across `down`, remade after `down -v`); the learner lets in the
# worker key (every replica shares it) and the status key its health check uses.

x-taxirl-image: &taxirl-image
  image: ${TAXIRL_IMAGE:-taxirl:latest}
  build:
    context: ..
    dockerfile: deploy/Dockerfile
    args:
      BASE_IMAGE: ${TAXIRL_BASE_IMAGE:-debian:bookworm-slim}
      TAXIRL_NATIVE: ${TAXIRL_NATIVE:-OFF}
  # tini as PID 1: forwards SIGTERM to the program and reaps children.
  init: true

services:
  keys:
    <<: *taxirl-image
    command:
      - sh
      - -ec
      - >-
        cd /etc/taxirl/keys;
        for name in learner worker status; do
        test -f $$name.key || taxi keygen --quiet --out /etc/taxirl/keys --name $$name;
        done;
        cat worker.pub status.pub > allowed.pub
    volumes:
      - taxirl-keys:/etc/taxirl/keys
    restart: "no"
    healthcheck:
      disable: true

  learner:
    <<: *taxirl-image
    command: ["taxi-learner"]
    environment:
      # Fixed by this deployment: the endpoint the workers reach as learner:5555, and the
      # checkpoint and the run folder (config, metrics.jsonl, report.json) on the volume
      # that keeps them across restarts.
      TAXIRL_BIND: tcp://*:5555
      TAXIRL_CHECKPOINT: /var/lib/taxirl/learner.ckpt
      TAXIRL_RUN_DIR: /var/lib/taxirl/run
      TAXIRL_RESUME: ${TAXIRL_RESUME:-true}
      # CURVE on: the keys service's files. TAXIRL_INSECURE=true would allow plain TCP.
      TAXIRL_CURVE_KEY: /etc/taxirl/keys/learner.key
      TAXIRL_CURVE_ALLOWED: /etc/taxirl/keys/allowed.pub
      TAXIRL_INSECURE: ${TAXIRL_INSECURE:-}
      # Every other option of taxi-learner; empty means its default. Not here: --workers
      # (the count a launcher started; with --scale the learner counts registrations).
      # What is trained, the network, the optimiser, the learning rule.
      TAXIRL_ALGO: ${TAXIRL_ALGO:-}
      TAXIRL_GAME: ${TAXIRL_GAME:-}
      TAXIRL_RAINY: ${TAXIRL_RAINY:-}
      TAXIRL_STEP_REWARD: ${TAXIRL_STEP_REWARD:-}
      TAXIRL_DELIVERY_REWARD: ${TAXIRL_DELIVERY_REWARD:-}
      TAXIRL_ILLEGAL_REWARD: ${TAXIRL_ILLEGAL_REWARD:-}
      TAXIRL_TIME_LIMIT: ${TAXIRL_TIME_LIMIT:-}
      TAXIRL_GAMMA: ${TAXIRL_GAMMA:-}
      TAXIRL_SEED: ${TAXIRL_SEED:-}
      TAXIRL_ENCODING: ${TAXIRL_ENCODING:-}
      TAXIRL_HIDDEN: ${TAXIRL_HIDDEN:-}
      TAXIRL_ACTIVATION: ${TAXIRL_ACTIVATION:-}
      TAXIRL_OPTIMIZER: ${TAXIRL_OPTIMIZER:-}
      TAXIRL_LEARNING_RATE: ${TAXIRL_LEARNING_RATE:-}
      TAXIRL_LR_SCHEDULE: ${TAXIRL_LR_SCHEDULE:-}
      TAXIRL_LR_DECAY_STEPS: ${TAXIRL_LR_DECAY_STEPS:-}
      TAXIRL_RMSPROP_ALPHA: ${TAXIRL_RMSPROP_ALPHA:-}
      TAXIRL_RMSPROP_EPSILON: ${TAXIRL_RMSPROP_EPSILON:-}
      TAXIRL_ADAM_BETA1: ${TAXIRL_ADAM_BETA1:-}
      TAXIRL_ADAM_BETA2: ${TAXIRL_ADAM_BETA2:-}
      TAXIRL_ADAM_EPSILON: ${TAXIRL_ADAM_EPSILON:-}
      TAXIRL_GRAD_CLIP: ${TAXIRL_GRAD_CLIP:-}
      TAXIRL_T_MAX: ${TAXIRL_T_MAX:-}
      TAXIRL_A2C_ENVS: ${TAXIRL_A2C_ENVS:-}
      TAXIRL_A2C_STEPS: ${TAXIRL_A2C_STEPS:-}
      TAXIRL_VPG_EPISODES: ${TAXIRL_VPG_EPISODES:-}
      TAXIRL_VPG_BASELINE: ${TAXIRL_VPG_BASELINE:-}
      TAXIRL_ACTOR_ENVS: ${TAXIRL_ACTOR_ENVS:-}
      TAXIRL_UNROLL: ${TAXIRL_UNROLL:-}
      TAXIRL_RHO_BAR: ${TAXIRL_RHO_BAR:-}
      TAXIRL_C_BAR: ${TAXIRL_C_BAR:-}
      TAXIRL_PPO_EPOCHS: ${TAXIRL_PPO_EPOCHS:-}
      TAXIRL_PPO_MINIBATCHES: ${TAXIRL_PPO_MINIBATCHES:-}
      TAXIRL_PPO_CLIP: ${TAXIRL_PPO_CLIP:-}
      TAXIRL_GAE_LAMBDA: ${TAXIRL_GAE_LAMBDA:-}
      TAXIRL_PPO_NORMALIZE: ${TAXIRL_PPO_NORMALIZE:-}
      TAXIRL_ENTROPY_BETA: ${TAXIRL_ENTROPY_BETA:-}
      TAXIRL_VALUE_COEFFICIENT: ${TAXIRL_VALUE_COEFFICIENT:-}
      TAXIRL_REWARD_SCALE: ${TAXIRL_REWARD_SCALE:-}
      TAXIRL_MASKING: ${TAXIRL_MASKING:-}
      # When to stop.
      TAXIRL_MAX_STEPS: ${TAXIRL_MAX_STEPS:-}
      TAXIRL_MAX_SECONDS: ${TAXIRL_MAX_SECONDS:-}
      TAXIRL_EVAL_INTERVAL: ${TAXIRL_EVAL_INTERVAL:-}
      TAXIRL_STOP_WHEN_SOLVED: ${TAXIRL_STOP_WHEN_SOLVED:-}
      # The service: staleness bound, liveness, checkpoints, CURVE, output.
      TAXIRL_MAX_STALENESS: ${TAXIRL_MAX_STALENESS:-}
      TAXIRL_ROLLOUTS_PER_PUSH: ${TAXIRL_ROLLOUTS_PER_PUSH:-}
      TAXIRL_PUSHES_IN_FLIGHT: ${TAXIRL_PUSHES_IN_FLIGHT:-}
      TAXIRL_MAX_WEIGHTS_LAG: ${TAXIRL_MAX_WEIGHTS_LAG:-}
      TAXIRL_A2C_DEADLINE_MS: ${TAXIRL_A2C_DEADLINE_MS:-}
      TAXIRL_MAX_WORKERS: ${TAXIRL_MAX_WORKERS:-}
      TAXIRL_CANNOT_LEARN_SECONDS: ${TAXIRL_CANNOT_LEARN_SECONDS:-}
      TAXIRL_HEARTBEAT_MS: ${TAXIRL_HEARTBEAT_MS:-}
      TAXIRL_HEARTBEAT_LIVENESS: ${TAXIRL_HEARTBEAT_LIVENESS:-}
      TAXIRL_CHECKPOINT_INTERVAL: ${TAXIRL_CHECKPOINT_INTERVAL:-}
      TAXIRL_METRICS: ${TAXIRL_METRICS:-}
      TAXIRL_PROGRESS_INTERVAL: ${TAXIRL_PROGRESS_INTERVAL:-}
      TAXIRL_IO_THREADS: ${TAXIRL_IO_THREADS:-}
      TAXIRL_CPU: ${TAXIRL_CPU:-}
      TAXIRL_JSON: ${TAXIRL_JSON:-}
      TAXIRL_LOG_LEVEL: ${TAXIRL_LOG_LEVEL:-}
      TAXIRL_QUIET: ${TAXIRL_QUIET:-}
      # The live dashboard and /metrics: off unless set. Inside the container it must listen
      # on 0.0.0.0:8080 for the port below to reach it, which the learner allows only with
      # TAXIRL_HTTP_PUBLIC=true and its CURVE keys on.
      TAXIRL_HTTP: ${TAXIRL_HTTP:-}
      TAXIRL_HTTP_PUBLIC: ${TAXIRL_HTTP_PUBLIC:-}
    # The dashboard on the host's loopback only, http://127.0.0.1:8080/ (an empty
    # TAXIRL_HTTP_HOST_PORT picks a free host port: docker-compose port learner 8080).
    ports:
      - "127.0.0.1:${TAXIRL_HTTP_HOST_PORT-8080}:8080"
    volumes:
      - taxirl-runs:/var/lib/taxirl
      - taxirl-keys:/etc/taxirl/keys:ro
    depends_on:
      keys:
        condition: service_completed_successfully
    # A finished run (exit 0) stays finished; a crash restarts and resumes from the
    # checkpoint. Bad options (exit 2) are retried a few times, then left for the logs.
    restart: on-failure:5
    # Time to write the final checkpoint and tell the workers to stop.
    stop_grace_period: 30s
    # The image's HEALTHCHECK (`taxi status` over the learner's own protocol, with the
    # status key), spelled out so that the workers' wait below does not depend on the image.
    # Every 2 s: the first check decides when the workers start.
    healthcheck:
      test:
        - CMD
        - taxi
        - status
        - --connect
        - tcp://127.0.0.1:5555
        - --curve-key
        - /etc/taxirl/keys/status.key
        - --curve-server-key
        - /etc/taxirl/keys/learner.pub
      interval: 2s
      timeout: 4s
      start_period: 10s
      retries: 3
    deploy:
      resources:
        limits:
          cpus: "2.0"
          memory: 1G

  worker:
    <<: *taxirl-image
    # Every replica gets the same environment, so each draws its own seed (the learner logs
    # it at registration); a fixed TAXIRL_SEED would give N copies of one worker.
    command:
      - sh
      - -c
      - TAXIRL_SEED=$$(( $$(od -An -N4 -tu4 /dev/urandom) )) exec taxi-worker
    environment:
      # Workers find the learner by its service name.
      TAXIRL_CONNECT: tcp://learner:5555
      # Every other option of taxi-worker except --id (default: host and pid, unique per
      # replica); TAXIRL_WORKER_* where the learner has an option of the same name.
      TAXIRL_GRADIENT_ENCODING: ${TAXIRL_GRADIENT_ENCODING:-}
      # CURVE on: the worker key on the learner's list and the learner's public key.
      TAXIRL_CURVE_KEY: /etc/taxirl/keys/worker.key
      TAXIRL_CURVE_SERVER_KEY: /etc/taxirl/keys/learner.pub
      TAXIRL_GIVE_UP_AFTER: ${TAXIRL_GIVE_UP_AFTER:-}
      TAXIRL_NICE: ${TAXIRL_NICE:-}
      TAXIRL_CPU: ${TAXIRL_WORKER_CPU:-}
      TAXIRL_JSON: ${TAXIRL_WORKER_JSON:-}
      TAXIRL_LOG_LEVEL: ${TAXIRL_WORKER_LOG_LEVEL:-}
      TAXIRL_QUIET: ${TAXIRL_QUIET:-}
    volumes:
      - taxirl-keys:/etc/taxirl/keys:ro
    depends_on:
      learner:
        condition: service_healthy
    # A worker leaves by itself when the learner says training is over (exit 0); one that
    # fails is restarted and registers again.
    restart: on-failure:5
    # The image's check asks for a learner on this container's loopback: not here.
    healthcheck:
      disable: true
    deploy:
      replicas: ${TAXIRL_WORKERS:-2}
      resources:
        limits:
          cpus: "1.0"
          memory: 256M

volumes:
  taxirl-runs:
  taxirl-keys:
