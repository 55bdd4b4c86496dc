# VICX on Kubernetes: `kubectl apply -k deploy/k8s` (edit the image and the store volume first).
# The translation service scales horizontally behind a headless Service; clients balance
# across its pods themselves (gRPC round robin over the DNS records), since one long-lived
# HTTP/2 connection through a ClusterIP would pin every call of a client to one pod.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: vicx
resources:
  - namespace.yaml
  - configmap.yaml
  - store-pvc.yaml
  - server-deployment.yaml
  - server-service.yaml
  - server-hpa.yaml
  - videogen-deployment.yaml
  - videogen-service.yaml
  - eval-results-pvc.yaml
  - eval-job.yaml
  - eval-merge-job.yaml
images:
  - name: vicx
    newName: vicx
    newTag: latest
