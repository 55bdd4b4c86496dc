# vicx-server flags as VICX_<FLAG> environment variables (see `vicx-server --help`).
apiVersion: v1
kind: ConfigMap
metadata:
  name: vicx-server-flags
data:
  VICX_MODEL: /opt/vicx/models/v2t-icon-cpu
  # Full-scene requests (what a video model sends) are cut out by the learned arm segmenter.
  VICX_SEGMENTER: /opt/vicx/models/arm-segmenter
  VICX_STORE: /data/store
  VICX_LISTEN: 0.0.0.0:50051
  VICX_METRICS_LISTEN: 0.0.0.0:9464
  VICX_MAX_BATCH_WINDOWS: "8"
  VICX_MODEL_THREADS: "2"
  VICX_MAX_IN_FLIGHT: "64"
  # One evaluation pod (one address) at most a quarter of the slots; decoded frames within 1 GiB
  # of the pod's 4 GiB limit.
  VICX_MAX_IN_FLIGHT_PER_CLIENT: "16"
  VICX_MAX_DECODED_MB: "1024"
  VICX_DRAIN_MS: "5000"
  VICX_GRACE_MS: "10000"
