# The merge of a luch render's shards (shards-job.yaml), as a second Job applied once the shards
# Job is Complete (`kubectl wait --for=condition=complete job/luch-shards`): it merges
# $DATA/$OUT/parts/part-00000-of-NNNNN.lpart ... part-(N-1) into $DATA/$OUT/$IMAGE and writes
# $DATA/$OUT/merge-stats.json. Every part is named, so a missing one is an error naming the
# shard. SHARDS, OUT and the volume must agree with shards-job.yaml (check_manifests.py checks).
apiVersion: batch/v1
kind: Job
metadata:
  name: luch-merge
  labels:
    app.kubernetes.io/name: luch
    app.kubernetes.io/component: merge
spec:
  completions: 1
  parallelism: 1
  backoffLimit: 2
  ttlSecondsAfterFinished: 86400
  template:
    metadata:
      labels:
        app.kubernetes.io/name: luch
        app.kubernetes.io/component: merge
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: luch:0.1.0
          imagePullPolicy: IfNotPresent
          env:
            - name: LUCH
              value: /usr/local/bin/luch
            - name: DATA
              value: /data
            - name: OUT # = shards-job.yaml's OUT
              value: renders/cornell
            - name: SHARDS # = shards-job.yaml's SHARDS
              value: "4"
            - name: IMAGE # .exr, .png or .lpart (a part that can be merged again)
              value: image.exr
            - name: MERGE_ARGS # more `luch merge` arguments (e.g. --allow-gaps), split on spaces
              value: ""
          command:
            - /bin/sh
            - -c
            - |
              set -eu
              dir=$DATA/$OUT
              set --
              missing=""
              i=0
              while [ "$i" -lt "$SHARDS" ]; do
                p=$(printf '%s/parts/part-%05d-of-%05d.lpart' "$dir" "$i" "$SHARDS")
                if [ -f "$p" ]; then set -- "$@" "$p"; else missing="$missing $i"; fi
                i=$((i + 1))
              done
              if [ -n "$missing" ]; then
                case " $MERGE_ARGS " in
                  *" --allow-gaps "*) echo "luch merge: --allow-gaps: shards$missing missing" ;;
                  *) echo "luch merge: parts of shards$missing missing in $dir/parts" >&2; exit 1 ;;
                esac
              fi
              echo "luch merge of $# parts -> $dir/$IMAGE"
              # shellcheck disable=SC2086
              "$LUCH" merge "$@" --out "$dir/$IMAGE" --stats "$dir/merge-stats.json" $MERGE_ARGS
          resources:
            requests:
              cpu: "1"
              memory: 2Gi
            limits:
              cpu: "1"
              memory: 4Gi
          volumeMounts:
            - name: farm
              mountPath: /data
      volumes:
        - name: farm
          persistentVolumeClaim:
            claimName: luch-farm
