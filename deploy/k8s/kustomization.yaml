apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: capture
resources:
  - namespace.yaml
  - configmap.yaml
  - pvc.yaml
  - deployment.yaml
  - service.yaml
configMapGenerator:
  - name: capture-sweep
    files: [sweep.json=sweep-example.json]
generatorOptions:
  disableNameSuffixHash: true
images:
  - name: capture
    newName: capture
    newTag: dev
