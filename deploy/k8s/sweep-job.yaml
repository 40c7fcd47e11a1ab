# A climb sweep as a Kubernetes Indexed Job: pod I of `completions` runs shard I into
# /data/out/shard-I on a shared (ReadWriteMany) volume; `climb sweep` reads
# JOB_COMPLETION_INDEX, and CLIMB_SHARD_COUNT must equal `completions`.
#   kubectl apply -f deploy/k8s/sweep-job.yaml
#   kubectl wait --for=condition=complete job/climb-sweep --timeout=24h
#   then, in any pod with the volume:
#   climb sweep merge /data/out/shard-* --out /data/out/merged && climb sweep report /data/out/merged
# The image must hold `climb` and the repository (scenes, urdf, assets) at /climb; the sweep
# file (here the shipped example) comes from the image. A pod that is retried skips the runs its shard finished.
apiVersion: batch/v1
kind: Job
metadata:
  name: climb-sweep
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimitPerIndex: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: sweep
          image: climb:latest
          workingDir: /climb
          env:
            - name: CLIMB_SHARD_COUNT
              value: "8"
          command: ["sh", "-c"]
          args:
            - exec climb sweep /climb/sweeps/pegboard_noise.toml
              --out "/data/out/shard-${JOB_COMPLETION_INDEX}" --jobs 1
          resources:
            requests:
              cpu: "1"
              memory: 512Mi
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: climb-sweep-data
