# Joins the shards' run logs into one and writes the tables (run after vicx-eval completes:
# kubectl wait --for=condition=complete job/vicx-eval, then apply or re-create this Job).
apiVersion: batch/v1
kind: Job
metadata:
  name: vicx-eval-merge
spec:
  completions: 1
  backoffLimit: 2
  template:
    spec:
      restartPolicy: Never
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        fsGroup: 10001
      containers:
        - name: merge
          image: vicx
          command: ["/usr/local/bin/vicx"]
          args:
            - eval
            - merge
            - --inputs
            - /results/shard-0/runs.jsonl,/results/shard-1/runs.jsonl,/results/shard-2/runs.jsonl,/results/shard-3/runs.jsonl
            - --out
            - /results/merged
          volumeMounts:
            - {name: results, mountPath: /results}
      volumes:
        - name: results
          persistentVolumeClaim: {claimName: vicx-eval-results}
