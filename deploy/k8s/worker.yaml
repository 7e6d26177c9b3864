# Workers: a Deployment scaled by KEDA on queue depth (keda-scaledobject.yaml). Each pod runs
# one realization per requested core; on scale-down SIGTERM lets running realizations finish
# within GRAINFRAC_GRACE_S or hands them back, inside terminationGracePeriodSeconds.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: grainfrac-worker
spec:
  replicas: 0
  selector:
    matchLabels:
      app.kubernetes.io/name: grainfrac-worker
  template:
    metadata:
      labels:
        app.kubernetes.io/name: grainfrac-worker
    spec:
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
      terminationGracePeriodSeconds: 120
      containers:
        - name: worker
          image: grainfrac
          command: ["grainfrac-worker", "--log-format", "json"]
          env:
            - name: GRAINFRAC_SERVER
              value: http://grainfrac-server:8080
            - name: GRAINFRAC_WORKER_TOKEN
              valueFrom:
                secretKeyRef: {name: grainfrac-tokens, key: worker-token}
            - name: GRAINFRAC_WORKER_NAME
              valueFrom:
                fieldRef: {fieldPath: metadata.name}
            - name: GRAINFRAC_CONCURRENCY
              value: "4"
            - name: GRAINFRAC_GRACE_S
              value: "90"
          resources:
            requests: {cpu: "4", memory: 2Gi}
            limits: {cpu: "4", memory: 4Gi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
