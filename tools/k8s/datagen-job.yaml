# Kubernetes Indexed Job: one pod per shard of a vtla dataset
# (docs/episode-format.md). Each pod runs `datagen ... --shard $INDEX/$COUNT`
# into a shared volume; a retried pod keeps the files already complete.
# When the Job has succeeded, merge the index once:
#   kubectl run vtla-index --rm -it --image=<your image> --overrides=... -- datagen index /data/panda
# (or run `datagen index DIR` wherever the volume is mounted).
#
# Replace the image and the volume claim; SHARDS must equal `completions`.
apiVersion: batch/v1
kind: Job
metadata:
  name: vtla-datagen
spec:
  completionMode: Indexed
  completions: 16
  parallelism: 16
  backoffLimitPerIndex: 3
  maxFailedIndexes: 4
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: datagen
          image: registry.example.invalid/vtla:latest
          command: ["/bin/sh", "-c"]
          args:
            - >-
              datagen --domain "$DOMAIN" --records "$RECORDS" --seed "$SEED"
              --out "$OUT" --jobs "$JOBS" --shard "$JOB_COMPLETION_INDEX/$SHARDS"
          env:
            - name: DOMAIN
              value: panda
            - name: RECORDS
              value: "59200"
            - name: SEED
              value: "0"
            - name: OUT
              value: /data/panda
            - name: SHARDS
              value: "16"
            - name: JOBS
              value: "8"
          resources:
            requests:
              cpu: "8"
              memory: 8Gi
            limits:
              memory: 8Gi
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: vtla-data
