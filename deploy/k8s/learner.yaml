# The learner holds the one global model: exactly one replica, and Recreate so that an old
# and a new learner never train side by side on the same checkpoint.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: taxirl-runs
  labels:
    app.kubernetes.io/name: taxirl
    app.kubernetes.io/component: learner
spec:
  accessModes: ["ReadWriteOnce"]
  resources:
    requests:
      storage: 1Gi
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: taxirl-learner
  labels:
    app.kubernetes.io/name: taxirl
    app.kubernetes.io/component: learner
spec:
  replicas: 1
  strategy:
    type: Recreate
  selector:
    matchLabels:
      app.kubernetes.io/name: taxirl
      app.kubernetes.io/component: learner
  template:
    metadata:
      labels:
        app.kubernetes.io/name: taxirl
        app.kubernetes.io/component: learner
      # Prometheus scrapes the learner's /metrics (served when TAXIRL_HTTP is set).
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "8080"
        prometheus.io/path: /metrics
    spec:
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      # Time to write the final checkpoint and tell the workers to stop.
      terminationGracePeriodSeconds: 30
      containers:
        - name: learner
          image: taxirl
          imagePullPolicy: IfNotPresent
          command: ["taxi-learner"]
          envFrom:
            - configMapRef:
                name: taxirl-learner-options
          ports:
            - name: taxirl
              containerPort: 5555
              protocol: TCP
            - name: http
              containerPort: 8080
              protocol: TCP
          # The same health command as the image's HEALTHCHECK: the learner answers over
          # its own protocol, to the status key on its list.
          readinessProbe:
            exec:
              command:
                - taxi
                - status
                - --connect
                - tcp://127.0.0.1:5555
                - --curve-key
                - /etc/taxirl/keys/status.key
                - --curve-server-key
                - /etc/taxirl/keys/learner.pub
            periodSeconds: 5
            timeoutSeconds: 4
            failureThreshold: 2
          livenessProbe:
            exec:
              command:
                - taxi
                - status
                - --connect
                - tcp://127.0.0.1:5555
                - --curve-key
                - /etc/taxirl/keys/status.key
                - --curve-server-key
                - /etc/taxirl/keys/learner.pub
            initialDelaySeconds: 15
            periodSeconds: 10
            timeoutSeconds: 4
            failureThreshold: 3
          resources:
            requests:
              cpu: "1"
              memory: 256Mi
            limits:
              cpu: "2"
              memory: 1Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: runs
              mountPath: /var/lib/taxirl
            - name: keys
              mountPath: /etc/taxirl/keys
              readOnly: true
      volumes:
        - name: runs
          persistentVolumeClaim:
            claimName: taxirl-runs
        # Made once with the commands in README's Deploy section; readable by fsGroup only.
        - name: keys
          secret:
            secretName: taxirl-keys
            defaultMode: 0440
---
# Workers reach the learner as tcp://learner:5555, as in docker-compose.
apiVersion: v1
kind: Service
metadata:
  name: learner
  labels:
    app.kubernetes.io/name: taxirl
    app.kubernetes.io/component: learner
spec:
  selector:
    app.kubernetes.io/name: taxirl
    app.kubernetes.io/component: learner
  ports:
    - name: taxirl
      port: 5555
      targetPort: taxirl
      protocol: TCP
    - name: http
      port: 8080
      targetPort: http
      protocol: TCP
---
# Only the workers may talk to the learner; its read-only dashboard and /metrics (port
# http, when on) are open to the cluster's Prometheus.
apiVersion: networking.k8s.io/v1
kind: NetworkPolicy
metadata:
  name: taxirl-learner
  labels:
    app.kubernetes.io/name: taxirl
    app.kubernetes.io/component: learner
spec:
  podSelector:
    matchLabels:
      app.kubernetes.io/name: taxirl
      app.kubernetes.io/component: learner
  policyTypes: ["Ingress"]
  ingress:
    - from:
        - podSelector:
            matchLabels:
              app.kubernetes.io/name: taxirl
              app.kubernetes.io/component: worker
      ports:
        - port: 5555
          protocol: TCP
    - ports:
        - port: 8080
          protocol: TCP
