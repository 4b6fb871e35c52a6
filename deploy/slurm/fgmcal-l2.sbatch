#!/bin/bash
# The mission's daily L2 files on a Slurm cluster: one array task per day.
#
#   sbatch --array=0-N deploy/slurm/fgmcal-l2.sbatch --tree IN --out-tree OUT --probes a --from D1 --to D2 [fgmcal l2 options]
#
# Array task k does the day D1 + k (a task past D2 exits 0) by running the
# same command a single machine runs, `fgmcal l2 --tree ... --from DAY --to
# DAY -j 1`, so a day's file does not depend on where it was made. To resume an
# interrupted reprocessing, submit the same command again: days whose output is
# newer than all of their inputs are skipped. FGMCAL names the binary (default:
# `fgmcal` on PATH); a task's log is fgmcal-l2-<job>_<task>.log.
#SBATCH --job-name=fgmcal-l2
#SBATCH --cpus-per-task=1
#SBATCH --output=fgmcal-l2-%A_%a.log
set -euo pipefail

fgmcal=${FGMCAL:-fgmcal}
args=("$@")
from="" to=""
for ((i = 0; i < ${#args[@]}; i++)); do
  case "${args[i]}" in
    --from) from=${args[i + 1]:-} ;;
    --to) to=${args[i + 1]:-} ;;
  esac
done
if [[ -z $from || -z $to ]]; then
  echo "fgmcal-l2.sbatch: needs --from YYYY-MM-DD and --to YYYY-MM-DD" >&2
  exit 2
fi
k=${SLURM_ARRAY_TASK_ID:-0}
day=$(date -u -d "$from + $k day" +%F)
if (($(date -u -d "$day" +%s) > $(date -u -d "$to" +%s))); then
  echo "fgmcal-l2.sbatch: task $k: $day is after --to $to, nothing to do"
  exit 0
fi
# The task's day replaces the range; one day is one process.
rest=()
for ((i = 0; i < ${#args[@]}; i++)); do
  case "${args[i]}" in
    --from | --to | -j | --jobs) ((i += 1)) ;;
    *) rest+=("${args[i]}") ;;
  esac
done
echo "fgmcal-l2.sbatch: task $k on $(hostname): $day"
exec "$fgmcal" l2 "${rest[@]}" --from "$day" --to "$day" -j 1
