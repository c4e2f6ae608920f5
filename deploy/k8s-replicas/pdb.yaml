# At most one replica is evicted at a time (node drains, upgrades): two keep
# serving and take over the evicted one's runs when its leases expire.
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: capture-server
spec:
  minAvailable: 2
  selector:
    matchLabels: {app: capture-server}
