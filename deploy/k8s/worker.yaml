# Workers are stateless: scale them freely (kubectl scale); they join and leave at any time
# and spread over the nodes.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: taxirl-worker
  labels:
    app.kubernetes.io/name: taxirl
    app.kubernetes.io/component: worker
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: taxirl
      app.kubernetes.io/component: worker
  template:
    metadata:
      labels:
        app.kubernetes.io/name: taxirl
        app.kubernetes.io/component: worker
    spec:
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      topologySpreadConstraints:
        - maxSkew: 1
          topologyKey: kubernetes.io/hostname
          whenUnsatisfiable: ScheduleAnyway
          labelSelector:
            matchLabels:
              app.kubernetes.io/name: taxirl
              app.kubernetes.io/component: worker
      containers:
        - name: worker
          image: taxirl
          imagePullPolicy: IfNotPresent
          # Every replica gets the same options, so each draws its own seed (the learner
          # logs it); "$$" is Kubernetes' escape for "$".
          command:
            - sh
            - -c
            - TAXIRL_SEED=$$(( $$(od -An -N4 -tu4 /dev/urandom) )) exec taxi-worker
          envFrom:
            - configMapRef:
                name: taxirl-worker-options
          # No probes: a worker serves nothing, and one that lost the learner retries with
          # back-off by itself; restarting it would not help.
          resources:
            requests:
              cpu: "1"
              memory: 64Mi
            limits:
              cpu: "1"
              memory: 256Mi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: keys
              mountPath: /etc/taxirl/keys
              readOnly: true
      volumes:
        # The worker key and the learner's public key (README, Deploy).
        - name: keys
          secret:
            secretName: taxirl-keys
            defaultMode: 0440
