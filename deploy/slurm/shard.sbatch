#!/usr/bin/env bash
# One shard of a luch render, as one task of a Slurm job array (deploy/slurm/submit.sh submits it).
#
#   sbatch --array=0-$((N-1)) shard.sbatch LUCH SCENE N SPP OUTDIR [EXTRA LUCH RENDER ARGS...]
#
# Task I renders samples [floor(I*SPP/N), floor((I+1)*SPP/N)) of every pixel of SCENE
# (`luch render --shard I/N --spp SPP`) into OUTDIR/parts/part-IIIII-of-NNNNN.lpart, which luch
# writes atomically: a part that exists is complete. A failed task is re-run alone with
# `sbatch --array=I shard.sbatch <the same arguments>` (deploy/slurm/rerun.sh does that).
# LUCH, SCENE and OUTDIR must be reachable from every compute node (a shared filesystem);
# sbatch runs this copy of the script from its spool, so it must not look for files beside itself.
#SBATCH --job-name=luch-shard
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
set -euo pipefail

if [ $# -lt 5 ]; then
    echo "usage: sbatch --array=0-(N-1) $0 LUCH SCENE N SPP OUTDIR [EXTRA LUCH RENDER ARGS...]" >&2
    exit 2
fi
LUCH=$1 SCENE=$2 SHARDS=$3 SPP=$4 OUTDIR=$5
shift 5

I=${SLURM_ARRAY_TASK_ID:-}
if [ -z "$I" ]; then
    echo "shard.sbatch: SLURM_ARRAY_TASK_ID is not set: submit with sbatch --array=0-$((SHARDS - 1))" >&2
    exit 2
fi
for v in "I=$I" "N=$SHARDS" "SPP=$SPP"; do
    case ${v#*=} in
    '' | *[!0-9]*)
        echo "shard.sbatch: ${v%%=*} must be a non-negative integer, not '${v#*=}'" >&2
        exit 2
        ;;
    esac
done
if [ "$I" -ge "$SHARDS" ]; then
    echo "shard.sbatch: array task $I is out of range for $SHARDS shards (0..$((SHARDS - 1)))" >&2
    exit 2
fi

part=$(printf '%s/parts/part-%05d-of-%05d.lpart' "$OUTDIR" "$I" "$SHARDS")
threads=${SLURM_CPUS_PER_TASK:-1}
mkdir -p "$OUTDIR/parts" "$OUTDIR/stats"
echo "luch shard $I/$SHARDS of $SCENE ($SPP spp in all) on $(hostname), $threads threads -> $part"
start=$(date +%s.%N)
"$LUCH" render "$SCENE" --shard "$I/$SHARDS" --spp "$SPP" --threads "$threads" --quiet \
    --stats "$(printf '%s/stats/shard-%05d.json' "$OUTDIR" "$I")" --out "$part" "$@"
end=$(date +%s.%N)
echo "luch shard $I/$SHARDS done in $(awk "BEGIN { printf \"%.2f\", $end - $start }") s: $(stat -c %s "$part") bytes"
