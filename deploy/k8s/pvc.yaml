apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: capture-data
spec:
  accessModes: [ReadWriteOnce]
  resources:
    requests:
      storage: 10Gi
---
# Sweep results, shared by the Job's pods (needs a ReadWriteMany class).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: capture-sweep-results
spec:
  accessModes: [ReadWriteMany]
  resources:
    requests:
      storage: 20Gi
