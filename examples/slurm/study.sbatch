#!/bin/bash
# One task of a design study's job array: task I runs shard I of $STUDY into $OUT. With SHARDS
# set, the shard is $SLURM_ARRAY_TASK_ID/$SHARDS (so a resubmitted subset, --array=3,7, runs the
# right shards); without it finopt takes SLURM_ARRAY_TASK_ID − SLURM_ARRAY_TASK_MIN of
# SLURM_ARRAY_TASK_COUNT (a whole array). A task killed or timed out loses only the cells it was
# running: resubmit it and it skips the cells already in $OUT/shard-I.jsonl. Submit with
# examples/slurm/submit, or by hand:
#   sbatch --array=0-9 --export=ALL,SHARDS=10,STUDY=problems/studies/rays_spacing.toml,OUT=out/rays examples/slurm/study.sbatch
#SBATCH --job-name=finopt-study
#SBATCH --array=0-9
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=2
#SBATCH --time=02:00:00
#SBATCH --output=out/finopt-study-%A_%a.out
set -euo pipefail
: "${STUDY:?set STUDY to the study file}" "${OUT:?set OUT to the study directory}"
# Each cell's starts run in parallel on the task's CPUs.
export RAYON_NUM_THREADS="${SLURM_CPUS_PER_TASK:-1}"
exec "${FINOPT:-finopt}" study run "$STUDY" --out "$OUT" ${SHARDS:+--shard "$SLURM_ARRAY_TASK_ID/$SHARDS"}
