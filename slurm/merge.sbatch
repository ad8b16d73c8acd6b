#!/bin/bash
# Merge the shard archives of a job array (slurm/sweep-array.sbatch) into one archive.
# Submit it to run after the array:
#
#   jid=$(SWEEP=my.toml sbatch --parsable --array=0-7 slurm/sweep-array.sbatch)
#   SWEEP=my.toml sbatch --dependency=afterok:$jid slurm/merge.sbatch
#
# afterok runs it only if every array task exited 0 (all cases done); with
# afterany it merges whatever the shards hold, failed cases included.
# An existing OUTPUT is replaced (merge --force): it is made from the shards only.
#
# Environment (the same SWEEP / OUTPUT_DIR as for the array, so that the defaults agree):
#   COFSWEEP    the binary; default: cofsweep from PATH, else build/src/app/cofsweep of
#               the repository the job was submitted from (SLURM_SUBMIT_DIR = the repo
#               root or its slurm/ folder)
#   SWEEP       used only for the default names below
#   OUTPUT_DIR  folder of the shard archives shard-*.h5; default: <SWEEP file name
#               without .toml>-shards, or cofsweep-default-shards, in the submit directory
#   OUTPUT      merged archive; default: <SWEEP file name without .toml>.h5, or
#               cofsweep-default.h5, in the submit directory
#
# Exit code: that of cofsweep merge; 2 if the binary or the shards are not found.
#
# Defaults, each overridden by the same option on the sbatch command line:
#SBATCH --job-name=cofsweep-merge
#SBATCH --ntasks=1
#SBATCH --time=00:30:00
#SBATCH --output=cofsweep-merge-%j.out
set -euo pipefail

log() { printf 'merge.sbatch: %s\n' "$*" >&2; }

submit_dir="${SLURM_SUBMIT_DIR:-$PWD}"
if [[ -z "${COFSWEEP:-}" ]]; then
    if command -v cofsweep >/dev/null 2>&1; then
        COFSWEEP=$(command -v cofsweep)
    else
        for candidate in "$submit_dir/build/src/app/cofsweep" "$submit_dir/../build/src/app/cofsweep"; do
            if [[ -x "$candidate" ]]; then COFSWEEP=$candidate; break; fi
        done
    fi
fi
if [[ -z "${COFSWEEP:-}" || ! -x "$COFSWEEP" ]]; then
    log "error: no cofsweep binary (set COFSWEEP, put cofsweep on PATH or submit from the repository root)"
    exit 2
fi

SWEEP="${SWEEP:-}"
if [[ -n "$SWEEP" ]]; then
    default_name=$(basename "$SWEEP" .toml)
else
    default_name=cofsweep-default
fi
OUTPUT_DIR="${OUTPUT_DIR:-$submit_dir/$default_name-shards}"
OUTPUT="${OUTPUT:-$submit_dir/$default_name.h5}"

shopt -s nullglob
shards=("$OUTPUT_DIR"/shard-*.h5)
if ((${#shards[@]} == 0)); then
    log "error: no shard archives $OUTPUT_DIR/shard-*.h5"
    exit 2
fi
log "merging ${#shards[@]} shards of $OUTPUT_DIR into $OUTPUT"

# The merge is serial and short: no mpirun.
rc=0
"$COFSWEEP" merge --force -o "$OUTPUT" "${shards[@]}" || rc=$?
log "cofsweep merge exited with $rc"
exit "$rc"
