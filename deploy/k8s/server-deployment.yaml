apiVersion: apps/v1
kind: Deployment
metadata:
  name: vicx-server
  labels: {app: vicx-server}
spec:
  replicas: 2
  selector:
    matchLabels: {app: vicx-server}
  template:
    metadata:
      labels: {app: vicx-server}
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9464"
        prometheus.io/path: /metrics
    spec:
      # Longer than --drain-ms + --grace-ms: SIGTERM drains (health NOT_SERVING) and then
      # finishes in-flight requests before the pod is killed.
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        fsGroup: 10001
      containers:
        - name: vicx-server
          image: vicx
          command: ["/usr/local/bin/vicx-server"]
          args: []
          envFrom:
            - configMapRef: {name: vicx-server-flags}
          ports:
            - {name: grpc, containerPort: 50051}
            - {name: metrics, containerPort: 9464}
          # Loading and verifying the store takes seconds to minutes: the startup probe gives
          # it time; readiness follows grpc.health.v1 for vicx.v1.Translator (NOT_SERVING while
          # loading or draining), liveness the server as a whole.
          startupProbe:
            grpc: {port: 50051, service: vicx.v1.Translator}
            periodSeconds: 5
            failureThreshold: 60
          readinessProbe:
            grpc: {port: 50051, service: vicx.v1.Translator}
            periodSeconds: 5
          livenessProbe:
            grpc: {port: 50051}
            periodSeconds: 10
            failureThreshold: 3
          resources:
            requests: {cpu: "2", memory: 2Gi}
            limits: {memory: 4Gi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}
          volumeMounts:
            - {name: store, mountPath: /data/store, readOnly: true}
            # Optional bearer token and TLS material: `kubectl -n vicx create secret generic
            # vicx-auth --from-file=token=... [--from-file=tls.crt=... --from-file=tls.key=...]`,
            # then set VICX_AUTH_TOKEN_FILE=/etc/vicx/auth/token (and VICX_TLS_CERT/KEY) in
            # the ConfigMap.
            - {name: auth, mountPath: /etc/vicx/auth, readOnly: true}
      volumes:
        - name: store
          persistentVolumeClaim: {claimName: vicx-store, readOnly: true}
        - name: auth
          secret:
            secretName: vicx-auth
            optional: true
