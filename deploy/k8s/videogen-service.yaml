apiVersion: v1
kind: Service
metadata:
  name: vicx-videogen
  labels: {app: vicx-videogen}
spec:
  clusterIP: None
  selector: {app: vicx-videogen}
  ports:
    - {name: grpc, port: 50061, targetPort: grpc}
