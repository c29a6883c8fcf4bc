# NOT TESTED HERE (no Kubernetes cluster was at hand): Indexed Jobs for a collection and a
# sweep. Each pod's JOB_COMPLETION_INDEX picks its shard or its run, as SLURM_ARRAY_TASK_ID does
# under Slurm (that path is tested: tests/cluster_test.py). The image is assumed to hold a build
# of this repository at /poce (scripts/build.sh), and /work a volume every pod shares.
# Afterwards: `shards manifest /work/data/PointGoal-phi0.6` once all 64 shards are in, and
# `sweep --out /work/runs --grid-file grid.toml --status`.
apiVersion: batch/v1
kind: Job
metadata:
  name: poce-collect
spec:
  completionMode: Indexed
  completions: 64        # = --shards
  parallelism: 16
  backoffLimit: 6
  template:
    spec:
      restartPolicy: OnFailure
      terminationGracePeriodSeconds: 120   # SIGTERM first: the shard stops cleanly, its retry makes it again
      containers:
        - name: collect
          image: poce-bullet:latest
          command: ["/poce/build/collector/collect", "--phi", "0.6", "--episodes", "6400", "--shards", "64",
                    "--seed", "0", "--out", "/work/data/PointGoal-phi0.6"]
          resources: {requests: {cpu: "1", memory: 1Gi}}
          volumeMounts: [{name: work, mountPath: /work}]
      volumes:
        - name: work
          persistentVolumeClaim: {claimName: poce-work}
---
apiVersion: batch/v1
kind: Job
metadata:
  name: poce-sweep
spec:
  completionMode: Indexed
  completions: 12        # = the runs sweep --list counts
  parallelism: 12
  backoffLimit: 24
  template:
    spec:
      restartPolicy: OnFailure
      terminationGracePeriodSeconds: 120   # SIGTERM: the run checkpoints (exit 130); the retry resumes it
      containers:
        - name: run
          image: poce-bullet:latest
          workingDir: /poce
          command: ["/usr/bin/python3", "/poce/tools/sweep.py", "--out", "/work/runs", "--grid-file", "/work/grid.toml"]
          env: [{name: SLURM_CPUS_PER_TASK, value: "2"}]   # each run's --threads
          resources: {requests: {cpu: "2", memory: 2Gi}}
          volumeMounts: [{name: work, mountPath: /work}]
      volumes:
        - name: work
          persistentVolumeClaim: {claimName: poce-work}
