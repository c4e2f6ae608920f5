# The server as three stateless replicas of one PostgreSQL store. A rolling
# update never takes a replica down before its successor is ready; a replica
# stopped (or lost) mid-run leaves its runs' leases to expire, and another
# replica runs them again from the start (docs/replicas.md).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: capture-server
spec:
  replicas: 3
  template:
    spec:
      affinity:
        podAntiAffinity:
          preferredDuringSchedulingIgnoredDuringExecution:
            - weight: 100
              podAffinityTerm:
                topologyKey: kubernetes.io/hostname
                labelSelector:
                  matchLabels: {app: capture-server}
      containers:
        - name: server
          # --store and the replica id from the environment (CAPTURE_STORE,
          # CAPTURE_REPLICA_ID); the password through libpq's PGPASSWORD.
          args: ["--listen", "0.0.0.0:50051", "--health-listen", "0.0.0.0:50052",
                 "--data-dir", "/var/lib/capture/data", "--workers", "2", "--max-queue", "256",
                 "--dds-domain", "0", "--dds-config", "/etc/capture/cyclonedds.xml",
                 "--drain-timeout", "20", "--lease-seconds", "10", "--log-format", "json"]
          env:
            - name: CAPTURE_STORE
              valueFrom:
                secretKeyRef: {name: capture-postgres, key: store-url}
            - name: PGPASSWORD
              valueFrom:
                secretKeyRef: {name: capture-postgres, key: password}
            - name: CAPTURE_REPLICA_ID
              valueFrom:
                fieldRef: {fieldPath: metadata.name}
          # Ready only while the database answers: the health port reports
          # NOT_SERVING when the store is unavailable, so the Service sends no
          # calls to a replica that cannot store them.
          readinessProbe:
            grpc: {port: 50052}
            periodSeconds: 5
            failureThreshold: 2
          # Alive is not ready: a database outage must not restart every
          # replica. The "liveness" service stays SERVING while the process
          # works, whatever the store's state.
          livenessProbe:
            grpc: {port: 50052, service: liveness}
            initialDelaySeconds: 10
            periodSeconds: 10
            failureThreshold: 3
          volumeMounts:
            - $patch: replace
            - {name: data, mountPath: /var/lib/capture}
            - {name: dds, mountPath: /etc/capture/cyclonedds.xml, subPath: cyclonedds.xml, readOnly: true}
            - {name: tmp, mountPath: /tmp}
      volumes:
        - $patch: replace
        - name: data
          emptyDir: {}
        - name: dds
          configMap: {name: capture-dds}
        - name: tmp
          emptyDir: {}
