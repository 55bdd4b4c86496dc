# Headless: DNS returns every ready pod, and clients balance per call with gRPC's round_robin
# policy (TranslatorClient does; address it as dns:///vicx-server.vicx.svc.cluster.local:50051).
apiVersion: v1
kind: Service
metadata:
  name: vicx-server
  labels: {app: vicx-server}
spec:
  clusterIP: None
  selector: {app: vicx-server}
  ports:
    - {name: grpc, port: 50051, targetPort: grpc}
    - {name: metrics, port: 9464, targetPort: metrics}
