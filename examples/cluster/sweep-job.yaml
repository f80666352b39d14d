# A sweep as a Kubernetes Indexed Job: each pod runs one deterministic slice of the same sweep
# (its JOB_COMPLETION_INDEX is 0-based, --shard is 1-based) and writes it to a shared volume;
# then `ngpc sweep merge /out/part-*.csv --csv /out/sweep.csv` joins the slices into exactly
# what the whole sweep writes. Build an image with `ngpc` on its PATH and the scenario files in
# /work (e.g. `cargo install --path .` in a Rust image), and a ReadWriteMany claim `ngpc-out`.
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
          env:
            - name: SLICES
              value: "8"  # keep equal to completions
          command: ["/bin/sh", "-c"]
          args:
            - >-
              ngpc sweep models/scenarios/coulomb-friction.toml
              --set plant.coulomb_n=0:0.5:21 --plant engine --plant model
              --shard $((JOB_COMPLETION_INDEX + 1))/$SLICES --threads 2
              --csv /out/part-$((JOB_COMPLETION_INDEX + 1)).csv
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
