# The reference store (vicx index build), read-only for the servers: fill it once, e.g. with a
# Job running `vicx collect` + `vicx index build`, or copy a store in.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: vicx-store
spec:
  accessModes: [ReadOnlyMany]
  resources:
    requests:
      storage: 2Gi
