# Options of taxi-learner and taxi-worker as TAXIRL_* variables (SPEC 7); an empty value
# means the program's default. Any other option can be added the same way:
# `taxi-learner --help` lists them all (deploy/docker-compose.yml passes every one). A bad value
# stops the container with exit status 2 and a message naming the option
# (`kubectl -n taxirl logs`). Apply again and restart the Deployments to change them.
apiVersion: v1
kind: ConfigMap
metadata:
  name: taxirl-learner-options
  labels:
    app.kubernetes.io/name: taxirl
    app.kubernetes.io/component: learner
data:
  TAXIRL_BIND: "tcp://*:5555"
  # The checkpoint and the run folder (config, metrics.jsonl, report.json) on the claim.
  TAXIRL_CHECKPOINT: /var/lib/taxirl/learner.ckpt
  TAXIRL_RUN_DIR: /var/lib/taxirl/run
  TAXIRL_RESUME: "true"
  # CURVE on (SPEC 6): the files of the taxirl-keys Secret (README, Deploy). The learner
  # lets in the worker key and the status key of its probes.
  TAXIRL_CURVE_KEY: /etc/taxirl/keys/learner.key
  TAXIRL_CURVE_ALLOWED: /etc/taxirl/keys/allowed.pub
  TAXIRL_ALGO: a3c
  TAXIRL_GAME: three
  TAXIRL_RAINY: ""
  TAXIRL_GAMMA: "0.99"
  TAXIRL_SEED: "1"
  TAXIRL_LEARNING_RATE: ""
  TAXIRL_T_MAX: ""
  TAXIRL_ACTOR_ENVS: ""
  TAXIRL_UNROLL: ""
  TAXIRL_RHO_BAR: ""
  TAXIRL_C_BAR: ""
  TAXIRL_PPO_EPOCHS: ""
  TAXIRL_PPO_MINIBATCHES: ""
  TAXIRL_PPO_CLIP: ""
  TAXIRL_GAE_LAMBDA: ""
  TAXIRL_PPO_NORMALIZE: ""
  TAXIRL_ENTROPY_BETA: ""
  TAXIRL_MAX_STEPS: ""
  TAXIRL_MAX_SECONDS: ""
  TAXIRL_STOP_WHEN_SOLVED: ""
  TAXIRL_MAX_STALENESS: ""
  TAXIRL_ROLLOUTS_PER_PUSH: ""
  TAXIRL_PUSHES_IN_FLIGHT: ""
  TAXIRL_MAX_WEIGHTS_LAG: ""
  TAXIRL_A2C_DEADLINE_MS: ""
  TAXIRL_MAX_WORKERS: ""
  TAXIRL_CANNOT_LEARN_SECONDS: ""
  TAXIRL_CHECKPOINT_INTERVAL: ""
  TAXIRL_JSON: ""
  # The dashboard and /metrics (the pod's port http, scraped by Prometheus): the learner
  # serves them on the pod's address only as 0.0.0.0:8080 with TAXIRL_HTTP_PUBLIC "true"
  # and its CURVE keys; empty: off.
  TAXIRL_HTTP: ""
  TAXIRL_HTTP_PUBLIC: ""
  TAXIRL_LOG_LEVEL: ""
---
apiVersion: v1
kind: ConfigMap
metadata:
  name: taxirl-worker-options
  labels:
    app.kubernetes.io/name: taxirl
    app.kubernetes.io/component: worker
data:
  # The learner's Service. No seed or id: each replica picks its own.
  TAXIRL_CONNECT: tcp://learner:5555
  TAXIRL_CURVE_KEY: /etc/taxirl/keys/worker.key
  TAXIRL_CURVE_SERVER_KEY: /etc/taxirl/keys/learner.pub
  TAXIRL_GIVE_UP_AFTER: ""
  TAXIRL_LOG_LEVEL: ""
