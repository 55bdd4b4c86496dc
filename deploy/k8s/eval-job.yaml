# The batch evaluation: one pod per shard of the grid (`vicx eval --shard I/N`, I = the
# completion index). A pod that dies is retried and resumes its shard's run log.
apiVersion: batch/v1
kind: Job
metadata:
  name: vicx-eval
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  backoffLimit: 12
  template:
    spec:
      restartPolicy: Never
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        fsGroup: 10001
      containers:
        - name: eval
          image: vicx
          command: ["/bin/sh", "-c"]
          args:
            - >-
              exec /usr/local/bin/vicx eval --quiet --workers 2
              --shard "${JOB_COMPLETION_INDEX}/4"
              --server dns:///vicx-server.vicx.svc.cluster.local:50051
              --planner grpc://vicx-videogen.vicx.svc.cluster.local:50061
              --prompts /opt/vicx/models/prompts
              --out "/results/shard-${JOB_COMPLETION_INDEX}"
          resources:
            requests: {cpu: "2", memory: 2Gi}
          volumeMounts:
            - {name: results, mountPath: /results}
      volumes:
        - name: results
          persistentVolumeClaim: {claimName: vicx-eval-results}
