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
  TAXIRL_CHECKPOINT: /var/lib/taxirl/learner.ckpt
  TAXIRL_RESUME: "true"
  TAXIRL_ALGO: a3c
  TAXIRL_GAME: three
  TAXIRL_RAINY: ""
  TAXIRL_GAMMA: "0.99"
  TAXIRL_SEED: "1"
  TAXIRL_LEARNING_RATE: ""
  TAXIRL_T_MAX: ""
  TAXIRL_ENTROPY_BETA: ""
  TAXIRL_MAX_STEPS: ""
  TAXIRL_MAX_SECONDS: ""
  TAXIRL_STOP_WHEN_SOLVED: ""
  TAXIRL_MAX_STALENESS: ""
  TAXIRL_ROLLOUTS_PER_PUSH: ""
  TAXIRL_MAX_WEIGHTS_LAG: ""
  TAXIRL_A2C_DEADLINE_MS: ""
  TAXIRL_CHECKPOINT_INTERVAL: ""
  TAXIRL_JSON: ""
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
  TAXIRL_GIVE_UP_AFTER: ""
  TAXIRL_OVERLAP: ""
  TAXIRL_LOG_LEVEL: ""
