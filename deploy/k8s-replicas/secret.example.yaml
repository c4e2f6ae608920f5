# An example of the Secret capture-postgres the replicas overlay expects
# (docs/replicas.md). NOT in kustomization.yaml's resources, so that
# `kubectl apply -k deploy/k8s-replicas` never replaces the real one. Copy it
# outside the repository, set a real password, then
#   kubectl -n capture apply -f my-secret.yaml
# The in-cluster PostgreSQL of postgres.yaml has no TLS: sslmode=disable
# states it (sslmode=prefer gives no protection against an active attacker
# either). For a database outside the cluster use sslmode=verify-full with
# sslrootcert=<its CA> (the CA mounted into the server pods).
apiVersion: v1
kind: Secret
metadata:
  name: capture-postgres
  namespace: capture
type: Opaque
stringData:
  password: change-me-before-deploying
  store-url: postgres://capture@capture-postgres:5432/capture?sslmode=disable
