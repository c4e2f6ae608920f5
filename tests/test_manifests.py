#!/usr/bin/python3
"""Deployment manifests say what the docs promise: one Recreate replica with
gRPC probes on the plaintext health port, non-root, a drain-length grace
period; an Indexed Job driving capture-sim sweep --index; a compose file
health-checked through capturectl. Parsed with Debian's python3-yaml."""
import glob, os, shutil, subprocess, sys
import yaml

root = sys.argv[1]
docs = []
for f in sorted(glob.glob(os.path.join(root, "deploy/k8s/*.yaml"))):
    docs += [d for d in yaml.safe_load_all(open(f)) if d and d.get("kind") != "Kustomization"]
kinds = {(d["kind"], d["metadata"]["name"]) for d in docs if "metadata" in d}
for need in [("Deployment", "capture-server"), ("Service", "capture-server"), ("ConfigMap", "capture-dds"),
             ("Job", "capture-sweep"), ("PersistentVolumeClaim", "capture-data")]:
    assert need in kinds, f"missing {need}"
kust = yaml.safe_load(open(os.path.join(root, "deploy/k8s/kustomization.yaml")))
for r in kust["resources"]:
    assert os.path.exists(os.path.join(root, "deploy/k8s", r)), r

dep = next(d for d in docs if d["kind"] == "Deployment")
assert dep["spec"]["replicas"] == 1 and dep["spec"]["strategy"]["type"] == "Recreate"
pod = dep["spec"]["template"]["spec"]
assert pod["securityContext"]["runAsNonRoot"] is True
c = pod["containers"][0]
args = c["args"]
health_port = int(args[args.index("--health-listen") + 1].rsplit(":", 1)[1])
for probe in ("readinessProbe", "livenessProbe"):
    assert c[probe]["grpc"]["port"] == health_port, probe
drain = float(args[args.index("--drain-timeout") + 1])
assert pod["terminationGracePeriodSeconds"] > drain, "grace period must exceed the drain timeout"
assert c["securityContext"]["allowPrivilegeEscalation"] is False
assert "limits" in c["resources"] and "requests" in c["resources"]
assert any(v.get("persistentVolumeClaim", {}).get("claimName") == "capture-data" for v in pod["volumes"])

job = next(d for d in docs if d["kind"] == "Job")
assert job["spec"]["completionMode"] == "Indexed"
jc = job["spec"]["template"]["spec"]["containers"][0]
assert jc["command"] == ["capture-sim"] and jc["args"][0] == "sweep"
assert jc["args"][jc["args"].index("--index") + 1] == "$(JOB_COMPLETION_INDEX)"

compose = yaml.safe_load(open(os.path.join(root, "deploy/compose.yaml")))
srv = compose["services"]["server"]
assert "capturectl" in srv["healthcheck"]["test"] and "health" in srv["healthcheck"]["test"]
assert any(v.startswith("capture-data:") for v in srv["volumes"])
assert compose["services"]["watcher"]["depends_on"]["server"]["condition"] == "service_healthy"
dds = open(os.path.join(root, "deploy/cyclonedds-compose.xml")).read()
assert "<AllowMulticast>false</AllowMulticast>" in dds and 'Peer address="server"' in dds

df = open(os.path.join(root, "deploy/Dockerfile")).read()
for stage in ("AS build", "AS test", "AS runtime"):
    assert stage in df, stage
assert "scripts/deps.sh" in df and "USER capture" in df and 'ENTRYPOINT ["/usr/local/bin/capture-server"]' in df
assert '-LE "container|browser|fault|npm"' in df  # the npm registry is not reached at test time
api = {"Deployment": "apps/v1", "Service": "v1", "ConfigMap": "v1", "PersistentVolumeClaim": "v1", "Job": "batch/v1",
       "Namespace": "v1"}
for d in docs:
    assert d["apiVersion"] == api[d["kind"]], (d["kind"], d["apiVersion"])
# The kustomization as kubectl renders it (kubectl 1.32 on the machine image; no cluster is needed).
kubectl = shutil.which("kubectl")
if kubectl:
    out = subprocess.run([kubectl, "kustomize", os.path.join(root, "deploy/k8s")], check=True, capture_output=True, text=True).stdout
    rendered = [d for d in yaml.safe_load_all(out) if d]
    assert all(d["metadata"].get("namespace") == "capture" for d in rendered if d["kind"] != "Namespace")
    rdep = next(d for d in rendered if d["kind"] == "Deployment")
    assert rdep["spec"]["template"]["spec"]["containers"][0]["image"] == "capture:dev"
    assert any(d["kind"] == "ConfigMap" and d["metadata"]["name"] == "capture-sweep" for d in rendered)
    print(f"kubectl kustomize rendered {len(rendered)} objects")
else:
    print("kubectl absent: checked the raw manifests only")
print(f"manifests ok: {len(docs)} Kubernetes objects, compose, Dockerfile")

# The replicas overlay (deploy/k8s-replicas) and compose file (deploy/compose-replicas.yaml).
rdir = os.path.join(root, "deploy/k8s-replicas")
rkust = yaml.safe_load(open(os.path.join(rdir, "kustomization.yaml")))
assert "../k8s" in rkust["resources"], "the overlay builds on the base"
for r in rkust["resources"]:
    assert os.path.exists(os.path.join(rdir, r)), r


def check_replicas(objs, rendered):
    by = {(d["kind"], d["metadata"]["name"]): d for d in objs}
    dep = by[("Deployment", "capture-server")]
    assert dep["spec"]["replicas"] == 3
    if rendered:
        assert dep["spec"]["strategy"]["type"] == "RollingUpdate"
        assert dep["spec"]["strategy"]["rollingUpdate"]["maxUnavailable"] == 0
        assert ("PersistentVolumeClaim", "capture-data") not in by, "the replicas share no SQLite volume"
    pod = dep["spec"]["template"]["spec"]
    c = next(c for c in pod["containers"] if c["name"] == "server")
    args, env = c["args"], {e["name"]: e for e in c.get("env", [])}
    # The store from the Secret through the environment; the password never on the command line.
    assert not any(a.startswith("--store") or "postgres://" in a for a in args), args
    assert env["CAPTURE_STORE"]["valueFrom"]["secretKeyRef"]["name"] == "capture-postgres"
    assert env["PGPASSWORD"]["valueFrom"]["secretKeyRef"] == {"name": "capture-postgres", "key": "password"}
    assert "fieldRef" in env["CAPTURE_REPLICA_ID"]["valueFrom"]
    health_port = int(args[args.index("--health-listen") + 1].rsplit(":", 1)[1])
    assert c["readinessProbe"]["grpc"]["port"] == health_port and "service" not in c["readinessProbe"]["grpc"]
    # Liveness asks the "liveness" service, SERVING while the database is down (readiness is not).
    assert c["livenessProbe"]["grpc"] == {"port": health_port, "service": "liveness"}
    if rendered:
        assert pod["terminationGracePeriodSeconds"] > float(args[args.index("--drain-timeout") + 1])
        assert pod["securityContext"]["runAsNonRoot"] is True
        assert c["image"] == "capture:dev"
        vols = {v["name"]: v for v in pod["volumes"]}
        assert "emptyDir" in vols["data"] and not any("persistentVolumeClaim" in v for v in pod["volumes"])
    pdb = by[("PodDisruptionBudget", "capture-server")]
    assert pdb["apiVersion"] == "policy/v1" and pdb["spec"]["minAvailable"] == 2
    assert pdb["spec"]["selector"]["matchLabels"] == {"app": "capture-server"}
    sts = by[("StatefulSet", "capture-postgres")]
    assert sts["apiVersion"] == "apps/v1" and sts["spec"]["serviceName"] == "capture-postgres"
    assert sts["spec"]["volumeClaimTemplates"][0]["spec"]["accessModes"] == ["ReadWriteOnce"]
    pc = sts["spec"]["template"]["spec"]["containers"][0]
    penv = {e["name"]: e for e in pc["env"]}
    assert penv["POSTGRES_PASSWORD"]["valueFrom"]["secretKeyRef"]["name"] == "capture-postgres"
    assert "pg_isready" in pc["readinessProbe"]["exec"]["command"]
    assert sts["spec"]["template"]["spec"]["securityContext"]["runAsNonRoot"] is True
    if rendered:
        # apply -k must never overwrite the Secret the operator created (docs/replicas.md).
        assert not any(k[0] == "Secret" for k in by), "the overlay renders no Secret"
    else:
        sec = by[("Secret", "capture-postgres")]  # secret.example.yaml
        assert "password" in sec["stringData"] and "@" in sec["stringData"]["store-url"]
        assert ":" not in sec["stringData"]["store-url"].split("//", 1)[1].split("@", 1)[0], "no password in the store URL"
        assert "sslmode=prefer" not in sec["stringData"]["store-url"], "prefer protects nothing: say disable or verify-full"
    assert ("Service", "capture-postgres") in by


assert "secret.example.yaml" not in rkust["resources"] and "secretGenerator" not in rkust
raw = []
for f in ("postgres.yaml", "pdb.yaml", "secret.example.yaml"):
    raw += [d for d in yaml.safe_load_all(open(os.path.join(rdir, f))) if d]
patch = yaml.safe_load(open(os.path.join(rdir, "deployment-patch.yaml")))
check_replicas(raw + [patch], rendered=False)
if kubectl:
    out = subprocess.run([kubectl, "kustomize", rdir], check=True, capture_output=True, text=True).stdout
    rendered = [d for d in yaml.safe_load_all(out) if d]
    assert all(d["metadata"].get("namespace") == "capture" for d in rendered if d["kind"] != "Namespace")
    assert "$patch" not in out and "$retainKeys" not in out
    check_replicas(rendered, rendered=True)
    print(f"kubectl kustomize rendered the replicas overlay: {len(rendered)} objects")

rc = yaml.safe_load(open(os.path.join(root, "deploy/compose-replicas.yaml")))
assert "postgres" in rc["services"] and "pg_isready" in rc["services"]["postgres"]["healthcheck"]["test"]
rs = rc["services"]["server"]
assert rs["deploy"]["replicas"] >= 2
assert rs["depends_on"]["postgres"]["condition"] == "service_healthy"
assert rs["environment"]["CAPTURE_STORE"].startswith("postgres://") and "PGPASSWORD" in rs["environment"]
assert not any("postgres://" in a or a == "--store" for a in rs["command"])
assert "capturectl" in rs["healthcheck"]["test"]
assert "libpq5" in df
print("replicas overlay and compose ok")
