# The oracle video planner (a stand-in for a video model); replace with your model's endpoint.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: vicx-videogen
  labels: {app: vicx-videogen}
spec:
  replicas: 2
  selector:
    matchLabels: {app: vicx-videogen}
  template:
    metadata:
      labels: {app: vicx-videogen}
    spec:
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
      containers:
        - name: vicx-videogen
          image: vicx
          command: ["/usr/local/bin/vicx-videogen"]
          args: ["--listen", "0.0.0.0:50061", "--profile", "generative", "--max-concurrent", "2"]
          ports:
            - {name: grpc, containerPort: 50061}
          readinessProbe:
            grpc: {port: 50061, service: vicx.v1.VideoPlanner}
            periodSeconds: 5
          livenessProbe:
            grpc: {port: 50061}
            periodSeconds: 10
          resources:
            requests: {cpu: "2", memory: 1Gi}
            limits: {memory: 2Gi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}
