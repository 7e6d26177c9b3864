# Scale the workers on the queue depth the server exports at /metrics (grainfrac_jobs{state}),
# read through Prometheus (which scrapes the server pod by its prometheus.io annotations).
# One pod per 4 queued-or-running jobs (a pod runs GRAINFRAC_CONCURRENCY=4); to zero when idle.
apiVersion: keda.sh/v1alpha1
kind: ScaledObject
metadata:
  name: grainfrac-worker
spec:
  scaleTargetRef:
    name: grainfrac-worker
  minReplicaCount: 0
  maxReplicaCount: 50
  pollingInterval: 15
  cooldownPeriod: 120
  triggers:
    - type: prometheus
      metadata:
        serverAddress: http://prometheus-server.monitoring.svc:9090
        query: sum(grainfrac_jobs{state=~"queued|running"})
        threshold: "4"
