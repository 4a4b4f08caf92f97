# The shards of one luch render as a Kubernetes Indexed Job: pod I (its $JOB_COMPLETION_INDEX,
# 0..completions-1) runs `luch render SCENE --shard I/SHARDS --spp SPP`, i.e. samples
# [floor(I*SPP/SHARDS), floor((I+1)*SPP/SHARDS)) of every pixel, into
# $DATA/$OUT/parts/part-IIIII-of-NNNNN.lpart on the shared volume (luch writes it atomically).
# A failed index is retried alone (backoffLimitPerIndex) while the others go on; if the Job fails
# all the same, deleting and re-applying it renders only the shards whose parts are missing
# (SKIP_EXISTING). The merge is the second Job, merge-job.yaml, applied once this one is Complete
# (docs/distributed.md).
#
# To render something else, edit SCENE, OUT, SPP, SHARDS and LUCH_ARGS below, and keep
# completions equal to SHARDS (deploy/k8s/check_manifests.py checks that, and that merge-job.yaml
# agrees). The image is any image with luch at /usr/local/bin/luch and a POSIX /bin/sh.
apiVersion: batch/v1
kind: Job
metadata:
  name: luch-shards
  labels:
    app.kubernetes.io/name: luch
    app.kubernetes.io/component: shard
spec:
  completionMode: Indexed
  completions: 4 # = SHARDS
  parallelism: 4 # shards running at once (at most completions)
  # A failed shard is retried alone, up to 3 times, while the others go on. No maxFailedIndexes:
  # an index that fails 4 times does not stop the others (their parts are kept); the Job then
  # ends Failed with .status.failedIndexes naming the shards to re-run.
  backoffLimitPerIndex: 3
  ttlSecondsAfterFinished: 86400
  template:
    metadata:
      labels:
        app.kubernetes.io/name: luch
        app.kubernetes.io/component: shard
    spec:
      restartPolicy: Never # required by backoffLimitPerIndex; a retry is a new pod
      containers:
        - name: shard
          image: luch:0.1.0
          imagePullPolicy: IfNotPresent
          env:
            - name: LUCH
              value: /usr/local/bin/luch
            - name: DATA # the shared volume's mount point
              value: /data
            - name: SCENE # scene file, relative to DATA
              value: scenes/cornell.toml
            - name: OUT # this render's directory, relative to DATA
              value: renders/cornell
            - name: SPP # samples per pixel in all
              value: "64"
            - name: SHARDS # = spec.completions
              value: "4"
            - name: LUCH_ARGS # more `luch render` arguments, split on spaces
              value: ""
            - name: SKIP_EXISTING # "1": a shard whose part exists exits at once (re-applying
              value: "1" #          the Job after a failure renders only the missing shards)
            - name: THREADS # luch --threads: the container's CPU limit, rounded up
              valueFrom:
                resourceFieldRef:
                  containerName: shard
                  resource: limits.cpu
                  divisor: "1"
          command:
            - /bin/sh
            - -c
            - |
              set -eu
              I=$JOB_COMPLETION_INDEX
              dir=$DATA/$OUT
              part=$(printf '%s/parts/part-%05d-of-%05d.lpart' "$dir" "$I" "$SHARDS")
              mkdir -p "$dir/parts" "$dir/stats"
              if [ "$SKIP_EXISTING" = 1 ] && [ -f "$part" ]; then
                echo "luch shard $I/$SHARDS: $part exists (parts are written atomically): skipped"
                exit 0
              fi
              echo "luch shard $I/$SHARDS of $SCENE ($SPP spp in all), $THREADS threads -> $part"
              # LUCH_ARGS is split on spaces on purpose.
              # shellcheck disable=SC2086
              "$LUCH" render "$DATA/$SCENE" --shard "$I/$SHARDS" --spp "$SPP" \
                --threads "$THREADS" --quiet \
                --stats "$(printf '%s/stats/shard-%05d.json' "$dir" "$I")" \
                --out "$part" $LUCH_ARGS
          resources:
            requests:
              cpu: "2"
              memory: 2Gi
            limits:
              cpu: "2"
              memory: 4Gi
          volumeMounts:
            - name: farm
              mountPath: /data
      volumes:
        - name: farm
          persistentVolumeClaim:
            claimName: luch-farm
