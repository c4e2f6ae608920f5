# Several replicas on one PostgreSQL database (docs/replicas.md):
#   kubectl apply -k deploy/k8s-replicas
# Over the single-replica base (deploy/k8s; a sibling folder, since kustomize refuses an overlay inside its base): the server Deployment at 3
# replicas with RollingUpdate (no shared volume: every replica is stateless,
# the runs live in PostgreSQL), a PodDisruptionBudget, readiness tied to the
# database connection (the health port says NOT_SERVING while the store is
# unavailable), and a PostgreSQL StatefulSet with its own volume. The
# credentials come from the Secret capture-postgres as environment variables
# (libpq's PGPASSWORD), never on a command line; the Secret is created
# beforehand and is not rendered here (secret.example.yaml), so applying the
# overlay never replaces it. For an external database (a managed
# PostgreSQL): drop postgres.yaml from `resources` and set the Secret's
# store-url to it with sslmode=verify-full and its CA (sslrootcert).
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: capture
resources:
  - ../k8s
  - postgres.yaml
  - pdb.yaml
patches:
  - path: deployment-patch.yaml
  # Recreate -> RollingUpdate: the strategy is replaced whole (a merge would keep Recreate's shape).
  - target: {kind: Deployment, name: capture-server}
    patch: |-
      - op: replace
        path: /spec/strategy
        value: {type: RollingUpdate, rollingUpdate: {maxUnavailable: 0, maxSurge: 1}}
  # The base's ReadWriteOnce SQLite volume is not used by the replicas.
  - patch: |-
      $patch: delete
      apiVersion: v1
      kind: PersistentVolumeClaim
      metadata:
        name: capture-data
