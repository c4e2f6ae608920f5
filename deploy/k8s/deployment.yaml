# One replica: the SQLite store lives on a ReadWriteOnce volume, so two pods
# must never run at once (Recreate, not RollingUpdate).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: capture-server
  labels: {app: capture-server}
spec:
  replicas: 1
  strategy: {type: Recreate}
  selector:
    matchLabels: {app: capture-server}
  template:
    metadata:
      labels: {app: capture-server}
    spec:
      # Longer than --drain-timeout: SIGTERM -> NOT_SERVING -> drain -> exit.
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile: {type: RuntimeDefault}
      containers:
        - name: server
          image: capture
          args: ["--listen", "0.0.0.0:50051", "--health-listen", "0.0.0.0:50052",
                 "--data-dir", "/var/lib/capture/data", "--workers", "2", "--max-queue", "256",
                 "--dds-domain", "0", "--dds-config", "/etc/capture/cyclonedds.xml",
                 "--drain-timeout", "20", "--log-format", "json"]
          ports:
            - {name: grpc, containerPort: 50051}
            - {name: health, containerPort: 50052}
          # Native gRPC probes cannot do TLS or tokens: they use the plaintext health-only port.
          readinessProbe:
            grpc: {port: 50052}
            periodSeconds: 5
          livenessProbe:
            grpc: {port: 50052}
            initialDelaySeconds: 10
            periodSeconds: 10
            failureThreshold: 3
          resources:
            requests: {cpu: "2", memory: 512Mi}
            limits: {cpu: "2", memory: 2Gi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}
          volumeMounts:
            - {name: data, mountPath: /var/lib/capture}
            - {name: dds, mountPath: /etc/capture/cyclonedds.xml, subPath: cyclonedds.xml, readOnly: true}
            - {name: tmp, mountPath: /tmp}
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: capture-data}
        - name: dds
          configMap: {name: capture-dds}
        - name: tmp
          emptyDir: {}
