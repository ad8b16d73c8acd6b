#!/bin/bash
# One cofsweep sweep as one Slurm job, on one node or several.
#
#   sbatch slurm/sweep.sbatch                                  # built-in default sweep
#   SWEEP=configs/cof-sweep.toml sbatch -n 9 --overcommit slurm/sweep.sbatch
#   SWEEP=my.toml OUTPUT=/scratch/my.h5 sbatch -N 4 -n 129 --overcommit slurm/sweep.sbatch  # 4 x 32 cores
#
# mpirun starts one MPI rank per Slurm task (ranks = SLURM_NTASKS): rank 0 hands out
# the cases and writes the archive, ranks 1.. run them. The master needs almost no CPU,
# so ask for cores + 1 tasks and let Slurm put two tasks on one core with --overcommit
# (-O); sbatch's --oversubscribe is about sharing nodes between jobs and does not allow it.
#
# If OUTPUT exists already the sweep is continued with --resume (done cases are kept),
# so a requeued job (--requeue below; scontrol requeue, preemption, node failure) or the
# same command submitted again picks up where the last one stopped.
#
# A job that reaches its time limit requeues itself: Slurm sends this script SIGUSR1
# (--signal below: 120 s before the limit, or up to a minute earlier), the script stops
# the sweep cleanly (SIGTERM to mpirun: done cases committed, running ones back to
# pending) and calls scontrol requeue; the job starts again and resumes. Cases that
# were running when it stopped continue from the checkpoint they wrote on the SIGTERM
# (in their shear; before the end of their consolidation they run again from the start).
#
# Environment (sbatch exports the submitting shell's environment by default):
#   COFSWEEP    the binary; default: cofsweep from PATH, else build/src/app/cofsweep of
#               the repository the job was submitted from (SLURM_SUBMIT_DIR = the repo
#               root or its slurm/ folder). It must be visible on every node.
#   SWEEP       sweep config (TOML); empty: the built-in default sweep
#   OUTPUT      archive; default: <SWEEP file name without .toml>.h5, or
#               cofsweep-default.h5 without SWEEP, in the submit directory
#   EXTRA_ARGS  more arguments for `cofsweep run`, split at white space
#               (e.g. "--set seed=7 --quiet"); --force here replaces the archive instead
#   MPIRUN      mpirun to use (default: mpirun); MPIRUN_ARGS more arguments for it
#   DEBUG       1: print Open MPI's process map and one line per rank with its node
#               (SLURMD_NODENAME), to check the placement
#
# Exit code: that of cofsweep run (0 all done, 1 some cases failed, 2 bad input,
# 3 interrupted); 2 if the binary is not found.
#
# Defaults, each overridden by the same option on the sbatch command line:
#SBATCH --job-name=cofsweep
#SBATCH --ntasks=2
#SBATCH --time=01:00:00
#SBATCH --output=cofsweep-%j.out
#SBATCH --open-mode=append
#SBATCH --requeue
#SBATCH --signal=B:USR1@120
set -euo pipefail

# Open MPI refuses to start as root without these (containers, CI); harmless otherwise.
export OMPI_ALLOW_RUN_AS_ROOT="${OMPI_ALLOW_RUN_AS_ROOT:-1}"
export OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="${OMPI_ALLOW_RUN_AS_ROOT_CONFIRM:-1}"

log() { printf 'sweep.sbatch: %s\n' "$*" >&2; }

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
OUTPUT="${OUTPUT:-$submit_dir/$default_name.h5}"

read -r -a extra <<<"${EXTRA_ARGS:-}"
read -r -a mpirun_args <<<"${MPIRUN_ARGS:-}"

args=(run -o "$OUTPUT")
if [[ -n "$SWEEP" ]]; then args+=("$SWEEP"); fi
# Continue an existing archive (a requeued or resubmitted job) unless the caller asked
# for --force or --resume already; -s so that an empty file from a job killed at its
# very start does not count as an archive.
explicit=0
for a in "${extra[@]}"; do [[ "$a" == --force || "$a" == --resume ]] && explicit=1; done
if [[ -s "$OUTPUT" && $explicit == 0 ]]; then
    log "archive $OUTPUT exists: resuming"
    args+=(--resume)
fi
args+=("${extra[@]}")

ntasks="${SLURM_NTASKS:-${SLURM_NPROCS:-1}}"
if ((ntasks > 1)); then roles="rank 0 master, $((ntasks - 1)) worker rank(s)"; else roles="one rank: runs the cases itself"; fi
log "job ${SLURM_JOB_ID:-none} (restart ${SLURM_RESTART_COUNT:-0}) on ${SLURM_JOB_NODELIST:-$(hostname)}: $ntasks MPI ranks, $roles"
log "$COFSWEEP ${args[*]}"

cmd=("$COFSWEEP")
if [[ "${DEBUG:-0}" == 1 ]]; then
    mpirun_args+=(--display-map)
    # Each rank names its node: SLURMD_NODENAME comes from the slurmstepd that started
    # the rank's Open MPI daemon, so it is the node the rank really runs on.
    # shellcheck disable=SC2016  # expanded by each rank's sh, not here
    cmd=(sh -c 'echo "sweep.sbatch: rank ${OMPI_COMM_WORLD_RANK:-?}/${OMPI_COMM_WORLD_SIZE:-?} on node ${SLURMD_NODENAME:-?} (host $(hostname), pid $$)" >&2; exec "$0" "$@"' "$COFSWEEP")
fi

# mpirun inside an allocation takes the node list and the slots per node from Slurm
# and starts its daemons on the other nodes with srun.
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
log "cofsweep run exited with $rc"
if ((time_limit)); then
    if scontrol requeue "${SLURM_JOB_ID:-}"; then
        log "requeued job ${SLURM_JOB_ID:-}: it resumes the sweep when it starts again"
        exit 0
    fi
    log "error: scontrol requeue ${SLURM_JOB_ID:-} failed; submit the same command again to resume the sweep"
fi
exit "$rc"
