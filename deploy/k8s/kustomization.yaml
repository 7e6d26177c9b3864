# kubectl apply -k deploy/k8s   (needs KEDA for keda-scaledobject.yaml and a Prometheus that
# scrapes the server; see README.md)
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: grainfrac
labels:
  - pairs:
      app.kubernetes.io/part-of: grainfrac
resources:
  - namespace.yaml
  - server.yaml
  - worker.yaml
  - keda-scaledobject.yaml
secretGenerator:
  - name: grainfrac-tokens
    # Replace both before applying (or generate them from files: see README.md).
    literals:
      - submitter-token=change-me-submitter
      - worker-token=change-me-worker
images:
  - name: grainfrac
    newName: registry.example.invalid/grainfrac
    newTag: latest
