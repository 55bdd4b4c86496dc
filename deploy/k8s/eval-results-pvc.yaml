apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: vicx-eval-results
spec:
  accessModes: [ReadWriteMany]
  resources:
    requests:
      storage: 1Gi
