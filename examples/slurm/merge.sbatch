#!/bin/bash
# The merge job of a design study: runs once every array task has succeeded
# (sbatch --dependency=afterok:<array job id>); writes $TABLE (CSV), $PLOT (SVG) and the best
# gait of every cell under $OUT/gaits. Exit 4 lists the cells missing.
#SBATCH --job-name=finopt-merge
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --time=00:10:00
#SBATCH --output=out/finopt-merge-%j.out
set -euo pipefail
: "${OUT:?set OUT to the study directory}"
exec "${FINOPT:-finopt}" study merge "$OUT" --out "${TABLE:-$OUT/table.csv}" --plot "${PLOT:-$OUT/table.svg}" --gaits "$OUT/gaits"
