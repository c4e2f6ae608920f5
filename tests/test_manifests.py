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
assert '-LE "container|browser|fault"' in df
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
