apiVersion: v1
kind: Service
metadata:
  name: capture-server
spec:
  selector: {app: capture-server}
  ports:
    - {name: grpc, port: 50051, targetPort: grpc}
---
# Headless, for DDS unicast discovery (peers resolve to the pod IP).
apiVersion: v1
kind: Service
metadata:
  name: capture-server-dds
spec:
  clusterIP: None
  selector: {app: capture-server}
  ports:
    - {name: dds-discovery, port: 7400, protocol: UDP}
