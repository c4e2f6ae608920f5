# PostgreSQL 15 for the replicas: one StatefulSet pod with its own volume.
# The Secret capture-postgres (password and store URL) is not part of this
# overlay, so `kubectl apply -k` never overwrites it: create it first, e.g.
#   kubectl -n capture create secret generic capture-postgres \
#     --from-literal=password="$(openssl rand -hex 16)" \
#     --from-literal=store-url='postgres://capture@capture-postgres:5432/capture?sslmode=disable'
# or fill in secret.example.yaml beside this file and apply it on its own.
# This PostgreSQL has no TLS configured: in-cluster traffic to it is plain
# (sslmode=disable says so; sslmode=prefer would not protect it either).
# The store URL carries no password: the server reads it from PGPASSWORD
# (libpq), so it is never on a command line or in a log.
apiVersion: v1
kind: Service
metadata:
  name: capture-postgres
spec:
  clusterIP: None
  selector: {app: capture-postgres}
  ports:
    - {name: postgres, port: 5432, targetPort: postgres}
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: capture-postgres
  labels: {app: capture-postgres}
spec:
  serviceName: capture-postgres
  replicas: 1
  selector:
    matchLabels: {app: capture-postgres}
  template:
    metadata:
      labels: {app: capture-postgres}
    spec:
      terminationGracePeriodSeconds: 60
      securityContext:
        runAsNonRoot: true
        runAsUser: 999
        runAsGroup: 999
        fsGroup: 999
        seccompProfile: {type: RuntimeDefault}
      containers:
        - name: postgres
          image: docker.io/library/postgres:15-bookworm
          env:
            - {name: POSTGRES_USER, value: capture}
            - {name: POSTGRES_DB, value: capture}
            - name: POSTGRES_PASSWORD
              valueFrom:
                secretKeyRef: {name: capture-postgres, key: password}
            - {name: PGDATA, value: /var/lib/postgresql/data/pgdata}
          ports:
            - {name: postgres, containerPort: 5432}
          readinessProbe:
            exec: {command: ["pg_isready", "-U", "capture", "-d", "capture", "-h", "127.0.0.1"]}
            periodSeconds: 5
          livenessProbe:
            exec: {command: ["pg_isready", "-U", "capture", "-d", "capture", "-h", "127.0.0.1"]}
            initialDelaySeconds: 30
            periodSeconds: 10
          resources:
            requests: {cpu: "1", memory: 512Mi}
            limits: {cpu: "2", memory: 2Gi}
          securityContext:
            allowPrivilegeEscalation: false
            capabilities: {drop: [ALL]}
          volumeMounts:
            - {name: pgdata, mountPath: /var/lib/postgresql/data}
            - {name: run, mountPath: /var/run/postgresql}
      volumes:
        - name: run
          emptyDir: {}
  volumeClaimTemplates:
    - metadata:
        name: pgdata
      spec:
        accessModes: [ReadWriteOnce]
        resources:
          requests:
            storage: 20Gi
