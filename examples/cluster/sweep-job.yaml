# A sweep as a Kubernetes Indexed Job: each pod runs one deterministic slice of the same sweep
# (`--shard auto/8` reads the pod's JOB_COMPLETION_INDEX, 0-based, as slice index + 1 of 8: the
# Job's completions is not in the pods' environment, so N is written here and must equal
# `completions`) and writes it to a shared volume; then
# `ngpc sweep merge /out/part-*.csv --csv /out/sweep.csv` joins the slices into exactly what the
# whole sweep writes. tests/it/cluster.rs runs this container's command as the Job would, once
# per index with JOB_COMPLETION_INDEX set. Build an image with `ngpc` on its PATH and the
# scenario files in /work (e.g. `cargo install --path .` in a Rust image), and a ReadWriteMany
# claim `ngpc-out`.
apiVersion: batch/v1
kind: Job
metadata:
  name: ngpc-sweep
spec:
  completionMode: Indexed
  completions: 8          # N, the number of slices
  parallelism: 8
  backoffLimit: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: sweep
          image: ngpc-testbed:latest
          workingDir: /work
          command: ["/bin/sh", "-c"]
          args:
            - >-
              ngpc sweep models/scenarios/coulomb-friction.toml
              --set plant.coulomb_n=0:0.5:21 --plant engine --plant model
              --shard auto/8 --threads 2
              --csv ${OUT:-/out}/part-{shard}.csv
          resources:
            requests:
              cpu: "2"
              memory: 256Mi
          volumeMounts:
            - name: out
              mountPath: /out
      volumes:
        - name: out
          persistentVolumeClaim:
            claimName: ngpc-out
