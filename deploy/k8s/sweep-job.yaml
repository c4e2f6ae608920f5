# A parameter sweep as a Kubernetes Indexed Job: completion K runs point K
# (capture-sim sweep --index K), results land on a shared volume, and a
# final `capture-sim sweep-merge /results` gathers sweep.csv.
#   kubectl apply -k deploy/k8s && kubectl apply -n capture -f deploy/k8s/sweep-job.yaml
# Set completions to the sweep's point count (capture-sim prints it; 16 here; the shipped
# campaign scenarios/campaigns/paper_45deg_free_shape_uncertain.json: 200, one sample with both solvers each).
apiVersion: batch/v1
kind: Job
metadata:
  name: capture-sweep
spec:
  completionMode: Indexed
  completions: 16
  parallelism: 8
  backoffLimitPerIndex: 2
  template:
    spec:
      restartPolicy: Never
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        fsGroup: 10001
        seccompProfile: {type: RuntimeDefault}
      containers:
        - name: point
          image: capture:dev
          command: ["capture-sim"]
          args: ["sweep", "/config/sweep.json", "--out", "/results/sweep", "--index", "$(JOB_COMPLETION_INDEX)"]
          resources:
            requests: {cpu: "1", memory: 256Mi}
            limits: {cpu: "1", memory: 1Gi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}
          volumeMounts:
            - {name: config, mountPath: /config, readOnly: true}
            - {name: results, mountPath: /results}
      volumes:
        - name: config
          configMap: {name: capture-sweep}
        - name: results
          persistentVolumeClaim: {claimName: capture-sweep-results}
