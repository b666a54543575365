#!/usr/bin/env bash
# Slurm array job: one task per shard of a vtla dataset (docs/episode-format.md).
#
#   sbatch --array=0-15 tools/slurm/datagen.sbatch            # 16 shards
#   # when every task has finished (or as a dependent job):
#   sbatch --dependency=afterok:<jobid> --wrap "target/release/datagen index $OUT"
#
# Every task runs the same command with --shard I/N; shard I makes the files
# k with k mod N == I, so tasks never write the same file. A task that is
# preempted or fails can simply be resubmitted: complete files are kept, and
# a different configuration in $OUT is refused. Set OUT on a shared file system.
#SBATCH --job-name=vtla-datagen
#SBATCH --cpus-per-task=8
#SBATCH --mem=8G
#SBATCH --time=24:00:00
#SBATCH --output=logs/datagen-%A_%a.out
set -euo pipefail

DOMAIN="${DOMAIN:-panda}"
RECORDS="${RECORDS:-59200}"
SEED="${SEED:-0}"
OUT="${OUT:?set OUT to the dataset directory (shared file system)}"
DATAGEN="${DATAGEN:-target/release/datagen}"
SHARDS="${SLURM_ARRAY_TASK_COUNT:?submit with --array=0-(N-1)}"
SHARD="${SLURM_ARRAY_TASK_ID:?submit with --array}"

mkdir -p logs
"$DATAGEN" --domain "$DOMAIN" --records "$RECORDS" --seed "$SEED" \
    --out "$OUT" --jobs "${SLURM_CPUS_PER_TASK:-1}" --shard "$SHARD/$SHARDS" \
    ${DATAGEN_ARGS:-}
