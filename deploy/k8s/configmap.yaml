# vicx-server flags as VICX_<FLAG> environment variables (see `vicx-server --help`).
apiVersion: v1
kind: ConfigMap
metadata:
  name: vicx-server-flags
data:
  VICX_MODEL: /opt/vicx/models/v2t-icon-cpu
  VICX_STORE: /data/store
  VICX_LISTEN: 0.0.0.0:50051
  VICX_METRICS_LISTEN: 0.0.0.0:9464
  VICX_MAX_BATCH_WINDOWS: "8"
  VICX_MODEL_THREADS: "2"
  VICX_MAX_IN_FLIGHT: "64"
  VICX_DRAIN_MS: "5000"
  VICX_GRACE_MS: "10000"
