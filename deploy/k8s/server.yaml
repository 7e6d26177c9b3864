# The server: exactly one replica (it owns the SQLite file), Recreate so an old and a new pod
# never open the file at once, the database on a ReadWriteOnce volume.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: grainfrac-db
spec:
  accessModes: ["ReadWriteOnce"]
  resources:
    requests:
      storage: 10Gi
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: grainfrac-server
spec:
  replicas: 1
  strategy:
    type: Recreate
  selector:
    matchLabels:
      app.kubernetes.io/name: grainfrac-server
  template:
    metadata:
      labels:
        app.kubernetes.io/name: grainfrac-server
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "8080"
        prometheus.io/path: /metrics
    spec:
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
      terminationGracePeriodSeconds: 30
      containers:
        - name: server
          image: grainfrac
          command: ["grainfrac-server", "--db", "/var/lib/grainfrac/grainfrac.sqlite", "--listen", "0.0.0.0:8080"]
          env:
            - name: GRAINFRAC_SUBMITTER_TOKEN
              valueFrom:
                secretKeyRef: {name: grainfrac-tokens, key: submitter-token}
            - name: GRAINFRAC_WORKER_TOKEN
              valueFrom:
                secretKeyRef: {name: grainfrac-tokens, key: worker-token}
            - name: GRAINFRAC_LEASE_S
              value: "60"
          ports:
            - name: http
              containerPort: 8080
          readinessProbe:
            httpGet: {path: /healthz, port: http}
            periodSeconds: 5
          livenessProbe:
            httpGet: {path: /healthz, port: http}
            periodSeconds: 20
            failureThreshold: 6
          resources:
            requests: {cpu: "1", memory: 512Mi}
            limits: {memory: 2Gi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
          volumeMounts:
            - name: db
              mountPath: /var/lib/grainfrac
      volumes:
        - name: db
          persistentVolumeClaim:
            claimName: grainfrac-db
---
apiVersion: v1
kind: Service
metadata:
  name: grainfrac-server
spec:
  selector:
    app.kubernetes.io/name: grainfrac-server
  ports:
    - name: http
      port: 8080
      targetPort: http
