#!/bin/bash
# One cofsweep sweep as a Slurm job array: array task K of N runs the cases with
# index % N == K (cofsweep run --shard K/N) into OUTPUT_DIR/shard-K.h5; slurm/merge.sbatch
# then combines the shards into one archive.
#
#   jid=$(SWEEP=my.toml sbatch --parsable --array=0-7 slurm/sweep-array.sbatch)
#   SWEEP=my.toml sbatch --dependency=afterok:$jid slurm/merge.sbatch
#
# The array must be 0..N-1 with step 1 (--array=0-7, throttling with %M is fine), so
# that the task ids are exactly the shards 0..N-1. Each array task is an ordinary MPI
# job of its own: mpirun starts SLURM_NTASKS ranks (rank 0 master, the rest workers;
# ask for cores + 1 with --overcommit to keep every core busy). A shard whose archive
# exists already is continued with --resume, so requeued tasks, or the whole array
# submitted again, pick up where they stopped (finished shards exit at once). A task
# that reaches its time limit requeues itself (SIGUSR1 from --signal, 120 s before it:
# the shard is stopped cleanly, scontrol requeue, and it resumes when it starts again).
#
# Environment (sbatch exports the submitting shell's environment by default):
#   COFSWEEP    the binary; default: cofsweep from PATH, else build/src/app/cofsweep of
#               the repository the job was submitted from (SLURM_SUBMIT_DIR = the repo
#               root or its slurm/ folder). It must be visible on every node.
#   SWEEP       sweep config (TOML); empty: the built-in default sweep. Every task of the
#               array must see the same config.
#   OUTPUT_DIR  folder of the shard archives; default: <SWEEP file name without .toml>-shards,
#               or cofsweep-default-shards without SWEEP, in the submit directory
#   EXTRA_ARGS  more arguments for `cofsweep run`, split at white space
#   MPIRUN      mpirun to use (default: mpirun); MPIRUN_ARGS more arguments for it
#   DEBUG       1: print Open MPI's process map and one line per rank with its node
#
# Exit code: that of cofsweep run for this shard (0 all done, 1 some cases failed,
# 2 bad input, 3 interrupted); 2 if the binary is not found or not run as an array.
#
# Defaults, each overridden by the same option on the sbatch command line:
#SBATCH --job-name=cofsweep-shard
#SBATCH --array=0-3
#SBATCH --ntasks=2
#SBATCH --time=01:00:00
#SBATCH --output=cofsweep-%A_%a.out
#SBATCH --open-mode=append
#SBATCH --requeue
#SBATCH --signal=B:USR1@120
set -euo pipefail

export OMPI_ALLOW_RUN_AS_ROOT="${OMPI_ALLOW_RUN_AS_ROOT:-1}"
export OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="${OMPI_ALLOW_RUN_AS_ROOT_CONFIRM:-1}"

log() { printf 'sweep-array.sbatch: %s\n' "$*" >&2; }

if [[ -z "${SLURM_ARRAY_TASK_ID:-}" || -z "${SLURM_ARRAY_TASK_COUNT:-}" ]]; then
    log "error: not an array task (submit with sbatch --array=0-<N-1>)"
    exit 2
fi
# With --array=1-4 or --array=0-6:2 the task ids are not the shards 0..N-1 and some
# cases would never run; refuse instead of producing an incomplete sweep.
if [[ "${SLURM_ARRAY_TASK_MIN:-0}" != 0 || "${SLURM_ARRAY_TASK_STEP:-1}" != 1 ||
      "${SLURM_ARRAY_TASK_MAX:-$((SLURM_ARRAY_TASK_COUNT - 1))}" != $((SLURM_ARRAY_TASK_COUNT - 1)) ]]; then
    log "error: the array must be 0-<N-1> with step 1 (got ids ${SLURM_ARRAY_TASK_MIN:-?}-${SLURM_ARRAY_TASK_MAX:-?}:${SLURM_ARRAY_TASK_STEP:-?}, $SLURM_ARRAY_TASK_COUNT tasks)"
    exit 2
fi
shard="$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT"

# sbatch runs a copy of this script from the spool directory, so "next to the script"
# has to mean relative to where it was submitted from.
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
mkdir -p "$OUTPUT_DIR"
output="$OUTPUT_DIR/shard-$SLURM_ARRAY_TASK_ID.h5"

read -r -a extra <<<"${EXTRA_ARGS:-}"
read -r -a mpirun_args <<<"${MPIRUN_ARGS:-}"

args=(run --shard "$shard" -o "$output")
if [[ -n "$SWEEP" ]]; then args+=("$SWEEP"); fi
explicit=0
for a in "${extra[@]}"; do [[ "$a" == --force || "$a" == --resume ]] && explicit=1; done
if [[ -s "$output" && $explicit == 0 ]]; then
    log "shard archive $output exists: resuming"
    args+=(--resume)
fi
args+=("${extra[@]}")

ntasks="${SLURM_NTASKS:-${SLURM_NPROCS:-1}}"
log "array job ${SLURM_ARRAY_JOB_ID:-?} task $SLURM_ARRAY_TASK_ID = shard $shard, job ${SLURM_JOB_ID:-?} (restart ${SLURM_RESTART_COUNT:-0}) on ${SLURM_JOB_NODELIST:-$(hostname)}: $ntasks ranks"
log "$COFSWEEP ${args[*]}"

cmd=("$COFSWEEP")
if [[ "${DEBUG:-0}" == 1 ]]; then
    mpirun_args+=(--display-map)
    # shellcheck disable=SC2016  # expanded by each rank's sh, not here
    cmd=(sh -c 'echo "sweep-array.sbatch: rank ${OMPI_COMM_WORLD_RANK:-?}/${OMPI_COMM_WORLD_SIZE:-?} on node ${SLURMD_NODENAME:-?} (host $(hostname), pid $$)" >&2; exec "$0" "$@"' "$COFSWEEP")
fi

# In the background, so that the time-limit signal is handled at once (bash runs a trap
# only after a foreground command has finished).
time_limit=0
mpirun_pid=""
on_time_limit() {
    time_limit=1
    log "time limit near (SIGUSR1): stopping the sweep to requeue the job"
    if [[ -n "$mpirun_pid" ]]; then kill -TERM "$mpirun_pid" 2>/dev/null || true; fi
}
trap on_time_limit USR1
rc=0
"${MPIRUN:-mpirun}" -n "$ntasks" "${mpirun_args[@]}" "${cmd[@]}" "${args[@]}" &
mpirun_pid=$!
# wait returns early when a trapped signal arrives: wait again while mpirun runs.
until wait "$mpirun_pid"; do
    rc=$?
    kill -0 "$mpirun_pid" 2>/dev/null || break
    rc=0
done
log "cofsweep run --shard $shard exited with $rc"
if ((time_limit)); then
    if scontrol requeue "${SLURM_JOB_ID:-}"; then
        log "requeued job ${SLURM_JOB_ID:-}: it resumes the sweep when it starts again"
        exit 0
    fi
    log "error: scontrol requeue ${SLURM_JOB_ID:-} failed; submit the same command again to resume the sweep"
fi
exit "$rc"
