#!/bin/bash
# Real Slurm tests of slurm/sweep.sbatch, slurm/sweep-array.sbatch and slurm/merge.sbatch
# (slurm-wlm and munge from Debian): a private Slurm cluster on loopback,
# controller and node daemons started here, jobs submitted with sbatch.
#
#   bash tests/slurm/run_slurm_tests.sh COFSWEEP_BINARY REPO_ROOT
#
#   1. one node with CPUs=$(nproc):
#      (a) sweep.sbatch, nproc + 1 ranks: 6 done cases of tests/data/tiny-sweep.toml
#      (r) sweep.sbatch requeued mid-run with scontrol requeue: the restart resumes
#      (t) sweep.sbatch reaching its time limit (--signal=B:USR1@N): the script stops the
#          sweep, requeues the job, and the restart resumes and finishes
#      (c) sweep-array.sbatch --array=0-2, then merge.sbatch --dependency=afterok:<array>:
#          6 done cases with the same tau_steady as (a)
#   2. two nodes n1, n2 with CPUs=1 each:
#      (b) sweep.sbatch -N 2 -n 2: 6 done cases, same tau_steady as (a), rank 0 and
#          rank 1 on different nodes (SLURMD_NODENAME of each rank)
#
# Needs root (installs slurm-wlm and munge if missing, runs the daemons). Stops exactly
# the daemons it started, by the pids in their pid files, also on failure; munged only
# if it started it. Exit code 0 if everything passed, 1 otherwise. The temporary folder
# (configs, daemon and job logs, archives) is removed after a pass, kept after a failure
# or with COFSWEEP_SLURM_TEST_KEEP=1.
set -euo pipefail

if (($# != 2)); then
    echo "usage: $0 COFSWEEP_BINARY REPO_ROOT" >&2
    exit 2
fi
BIN=$(realpath "$1")
REPO=$(realpath "$2")
SWEEP_CFG=$REPO/tests/data/tiny-sweep.toml
# Upper bound for one job (they take 10-30 s); the whole test takes about two minutes
# on 2 cores. All waits together stay within BUDGET seconds, so that the cleanup runs
# before ctest's 900 s timeout kills the script (SIGKILL: no trap, daemons left over).
JOB_TIMEOUT=150
BUDGET=720
t_start=$SECONDS
NCPU=$(nproc)

failures=0
pass() { echo "PASS: $*"; }
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }
# A broken set-up makes the rest meaningless: stop (the EXIT trap cleans up).
die() { echo "FAIL: $*"; exit 1; }
info() { echo "--- $*"; }

[[ -x "$BIN" ]] || die "no executable cofsweep at $1"
[[ -f "$SWEEP_CFG" && -f "$REPO/slurm/sweep.sbatch" ]] || die "$REPO is not the cofsweep repository (no tests/data/tiny-sweep.toml or slurm/sweep.sbatch)"
[[ $EUID == 0 ]] || die "must run as root: it installs slurm-wlm and munge and runs slurmctld, slurmd and munged"

# Inherited Slurm variables (ctest itself running inside a Slurm job, say) would point
# sbatch at another cluster or add options; the scripts' own inputs would leak into the
# jobs through sbatch's default --export=ALL.
for v in $(compgen -e); do
    case $v in
        SLURM_* | SBATCH_* | SALLOC_* | SRUN_* | SQUEUE_* | SINFO_*) unset "$v" ;;
    esac
done
unset COFSWEEP SWEEP OUTPUT OUTPUT_DIR EXTRA_ARGS MPIRUN MPIRUN_ARGS DEBUG

# ---------------------------------------------------------------- packages and munge
if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null ||
   ! command -v sbatch >/dev/null || ! command -v munged >/dev/null || ! command -v unmunge >/dev/null; then
    info "installing slurm-wlm and munge"
    apt-get update -qq || die "apt-get update failed"
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge >/dev/null ||
        die "apt-get install slurm-wlm munge failed"
fi
command -v mpirun >/dev/null || die "no mpirun on PATH (Open MPI is a build dependency of cofsweep)"

ROOT=$(mktemp -d /tmp/cofsweep-slurm-test.XXXXXX)
chmod 755 "$ROOT"
STARTED=()          # "pid:command" of every daemon started here, for the cleanup
ALL_STARTED=()      # the same, never pruned: checked for leftovers at the end
SLURM_DIR=""        # the running cluster's folder, for scancel in the cleanup
started_munged=0
WAIT_PID=""         # a background sbatch --wait, killed by the cleanup

# Stop one daemon by its recorded pid; the command name guards against a reused pid.
stop_pid() {
    local pid=$1 comm=$2 i
    [[ -e /proc/$pid ]] || return 0
    [[ "$(cat "/proc/$pid/comm" 2>/dev/null)" == "$comm" ]] || return 0
    kill -TERM "$pid" 2>/dev/null || return 0
    for ((i = 0; i < 100; i++)); do
        [[ -e /proc/$pid ]] || return 0
        sleep 0.2
    done
    echo "warning: $comm (pid $pid) ignored SIGTERM for 20 s, sending SIGKILL"
    kill -KILL "$pid" 2>/dev/null || true
}

stop_cluster() {
    [[ -n "$SLURM_DIR" ]] || return 0
    local i entry keep=()
    # Cancel what is left (a failed or timed-out test) so that no slurmstepd or job
    # outlives the daemons; the cluster is private, so every job on it is ours.
    local jobs=()
    mapfile -t jobs < <(squeue -h -o %A 2>/dev/null || true)
    if ((${#jobs[@]})); then
        timeout 10 scancel --full "${jobs[@]}" 2>/dev/null || true
        for ((i = 0; i < 30; i++)); do
            [[ -z "$(squeue -h -o %A 2>/dev/null)" ]] && break
            sleep 1
        done
    fi
    # Node daemons first, then the controller, each by the pid recorded at start.
    for comm in slurmd slurmctld; do
        for entry in "${STARTED[@]}"; do
            [[ "${entry#*:}" == "$comm" ]] && stop_pid "${entry%%:*}" "$comm"
        done
    done
    for entry in "${STARTED[@]}"; do
        [[ "${entry#*:}" == munged ]] && keep+=("$entry")
    done
    STARTED=("${keep[@]}")
    SLURM_DIR=""
}

cleanup() {
    local rc=$? entry left=0
    set +e
    [[ -n "$WAIT_PID" ]] && kill -TERM "$WAIT_PID" 2>/dev/null
    stop_cluster
    if ((started_munged)); then
        for entry in "${STARTED[@]}"; do
            [[ "${entry#*:}" == munged ]] && stop_pid "${entry%%:*}" munged
        done
    fi
    for entry in "${ALL_STARTED[@]}"; do
        if [[ -e /proc/${entry%%:*} && "$(cat "/proc/${entry%%:*}/comm" 2>/dev/null)" == "${entry#*:}" ]]; then
            if [[ "${entry#*:}" != munged ]] || ((started_munged)); then
                echo "FAIL: ${entry#*:} (pid ${entry%%:*}) still running after the cleanup"
                left=1
            fi
        fi
    done
    ((left)) && rc=1
    if ((rc == 0)) && [[ "${COFSWEEP_SLURM_TEST_KEEP:-0}" != 1 ]]; then
        rm -rf "$ROOT"
    else
        echo "logs and archives kept in $ROOT"
    fi
    echo "total time: $((SECONDS - t_start)) s"
    exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

# The jobs run a copy: a rebuild of the tree while the test runs must not mix two
# versions of the binary, whose results would differ (the checks compare runs).
mkdir "$ROOT/bin"
cp "$BIN" "$ROOT/bin/cofsweep"
BIN=$ROOT/bin/cofsweep

# Wait for a daemon's pid file and record the pid at once, so that the cleanup can
# stop it even if the next step fails.
record_pidfile() {
    local file=$1 comm=$2 log=$3 i pid
    for ((i = 0; i < 100; i++)); do
        if [[ -s "$file" ]]; then
            pid=$(<"$file")
            if [[ -e /proc/$pid && "$(cat "/proc/$pid/comm" 2>/dev/null)" == "$comm" ]]; then
                STARTED+=("$pid:$comm")
                ALL_STARTED+=("$pid:$comm")
                return 0
            fi
        fi
        sleep 0.2
    done
    [[ -f "$log" ]] && tail -n 20 "$log"
    die "$comm did not start (no live pid in $file)"
}

if munge -n </dev/null 2>/dev/null | unmunge >/dev/null 2>&1; then
    info "munged is running already: using it, leaving it running"
else
    if [[ ! -s /etc/munge/munge.key ]]; then
        info "creating /etc/munge/munge.key"
        mkdir -p /etc/munge
        (umask 077 && dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none)
        id munge >/dev/null 2>&1 && chown munge:munge /etc/munge/munge.key
        chmod 0400 /etc/munge/munge.key
    fi
    # Without systemd nothing creates the socket folder; munged refuses to start without it.
    mkdir -p /run/munge /var/lib/munge /var/log/munge
    id munge >/dev/null 2>&1 && chown munge:munge /run/munge
    # --force: run as root with the key owned by munge and remove a stale socket.
    munged --force --pid-file="$ROOT/munged.pid" --log-file="$ROOT/munged.log"
    started_munged=1
    record_pidfile "$ROOT/munged.pid" munged "$ROOT/munged.log"
    for ((i = 0; i < 50; i++)); do
        munge -n </dev/null 2>/dev/null | unmunge >/dev/null 2>&1 && break
        sleep 0.2
    done
    munge -n </dev/null | unmunge >/dev/null || die "munged started but munge | unmunge fails"
    info "started munged (pid ${STARTED[-1]%%:*})"
fi

# ---------------------------------------------------------------- ports and clusters
# A TCP port in any state on this machine (listening, connected, TIME_WAIT), from
# /proc so that neither ss nor netstat is needed.
port_in_use() {
    local want=$1 f sl laddr rest
    for f in /proc/net/tcp /proc/net/tcp6; do
        [[ -r $f ]] || continue
        while read -r sl laddr rest; do
            [[ $sl == sl ]] && continue
            ((16#${laddr##*:} == want)) && return 0
        done <"$f"
    done
    return 1
}
declare -A TAKEN=()
# Random free ports below the Linux ephemeral range (32768-60999), so that no outgoing
# connection takes one between the check and the daemon's bind, and a second run (or
# one still in TIME_WAIT) does not collide.
pick_port() {
    local p i
    for ((i = 0; i < 500; i++)); do
        p=$((10000 + RANDOM % 22000))
        [[ -n "${TAKEN[$p]:-}" ]] && continue
        port_in_use "$p" && continue
        TAKEN[$p]=1
        PORT=$p
        return 0
    done
    die "no free TCP port found"
}

# start_cluster DIR CPUS_PER_NODE NODE...: write DIR/slurm.conf, start the controller
# and one slurmd per node, wait until all nodes are idle.
start_cluster() {
    local dir=$1 cpus=$2 host i n mem
    shift 2
    local nodes=("$@")
    host=$(hostname -s)
    mkdir -p "$dir/state"
    # Configured memory above the real one drains the node; give each node a share.
    mem=$(awk '/^MemTotal:/ {print int($2 / 1024)}' /proc/meminfo)
    mem=$((mem / (2 * ${#nodes[@]})))
    ((mem > 4000)) && mem=4000
    pick_port
    local ctld_port=$PORT
    {
        echo "ClusterName=cofsweeptest"
        echo "SlurmctldHost=$host"
        echo "SlurmctldPort=$ctld_port"
        echo "AuthType=auth/munge"
        echo "CredType=cred/munge"
        # A requeued job waits cred_expire seconds (default 120) before it may start again.
        echo "AuthInfo=cred_expire=10"
        echo "ProctrackType=proctrack/linuxproc"
        echo "TaskPlugin=task/none"
        echo "SelectType=select/cons_tres"
        echo "SelectTypeParameters=CR_Core"
        echo "SlurmUser=root"
        echo "SlurmdUser=root"
        echo "ReturnToService=2"
        echo "MpiDefault=none"
        echo "JobAcctGatherType=jobacct_gather/none"
        echo "AccountingStorageType=accounting_storage/none"
        echo "MailProg=/bin/true"
        # Reject impossible requests at submission instead of leaving them pending
        # forever; cancel a job whose dependency can never be met (the merge after a
        # failed array) instead of leaving it pending. (kill_invalid_depend has moved
        # from SchedulerParameters, where Slurm 22.05 silently ignores it.)
        echo "EnforcePartLimits=ALL"
        echo "DependencyParameters=kill_invalid_depend"
        # A requeued job becomes eligible by time, not by an event, so only the periodic
        # scheduler passes start it: run them every 2 s instead of every 60 and 30 s.
        echo "SchedulerParameters=sched_interval=2,bf_interval=2"
        # sbatch --wait polls after 2, 8 and then every 32 s unless MinJobAge (how long
        # a finished job stays visible, default 300 s) is below 17 s: with 16 it polls
        # every 8 s, and a finished job stays visible to scontrol for at least 16 s,
        # long enough to read its state and exit code right after sbatch returns.
        echo "MinJobAge=16"
        echo "KillWait=10"
        echo "StateSaveLocation=$dir/state"
        echo "SlurmdSpoolDir=$dir/spool-%n"
        echo "SlurmctldPidFile=$dir/slurmctld.pid"
        echo "SlurmdPidFile=$dir/slurmd-%n.pid"
        echo "SlurmctldLogFile=$dir/slurmctld.log"
        echo "SlurmdLogFile=$dir/slurmd-%n.log"
        echo "SlurmctldDebug=info"
        echo "SlurmdDebug=info"
        for n in "${nodes[@]}"; do
            pick_port
            echo "NodeName=$n NodeHostname=$host Port=$PORT CPUs=$cpus RealMemory=$mem"
        done
        echo "PartitionName=debug Nodes=$(IFS=,; echo "${nodes[*]}") Default=YES MaxTime=INFINITE State=UP OverSubscribe=YES"
    } >"$dir/slurm.conf"
    for n in "${nodes[@]}"; do mkdir -p "$dir/spool-$n"; done
    export SLURM_CONF=$dir/slurm.conf
    SLURM_DIR=$dir

    slurmctld -f "$SLURM_CONF" || die "slurmctld failed to start (see $dir/slurmctld.log)"
    record_pidfile "$dir/slurmctld.pid" slurmctld "$dir/slurmctld.log"
    for n in "${nodes[@]}"; do
        slurmd -f "$SLURM_CONF" -N "$n" || die "slurmd -N $n failed to start (see $dir/slurmd-$n.log)"
        record_pidfile "$dir/slurmd-$n.pid" slurmd "$dir/slurmd-$n.log"
    done

    local out=""
    for ((i = 0; i < 60; i++)); do
        out=$(sinfo -h -N -o '%N %t' 2>/dev/null || true)
        if (($(grep -c ' idle$' <<<"$out") == ${#nodes[@]})); then
            info "cluster up in $dir: $(tr '\n' ' ' <<<"$out")(controller port $ctld_port)"
            return 0
        fi
        sleep 1
    done
    echo "$out"
    tail -n 20 "$dir/slurmctld.log"
    die "the nodes ${nodes[*]} did not become idle within 60 s"
}

# ---------------------------------------------------------------- job helpers
# LIMIT = seconds for the next wait: JOB_TIMEOUT, less if the budget is nearly used up.
job_limit() {
    LIMIT=$((t_start + BUDGET - SECONDS))
    ((LIMIT > JOB_TIMEOUT)) && LIMIT=$JOB_TIMEOUT
    ((LIMIT >= 10)) || die "the time budget of $BUDGET s is used up"
}

# A field of scontrol show job, empty if the job is unknown (without accounting a
# finished job is visible for MinJobAge only).
job_field() { scontrol show job -o "$1" 2>/dev/null | head -n 1 | grep -o "\b$2=[^ ]*" | cut -d= -f2- || true; }

# run_wait LABEL SBATCH_ARGS...: sbatch --wait; sets JOB_ID and JOB_OK (1 if sbatch
# returned 0 and the job COMPLETED with exit code 0:0: sbatch --wait also returns 0 for
# a job cancelled while pending).
run_wait() {
    local label=$1 rc=0 out
    shift
    job_limit
    # In the background with wait: bash runs a trap only after the foreground command
    # has finished, so an INT or TERM would otherwise wait for the job.
    timeout "$LIMIT" sbatch --wait --parsable "$@" >"$ROOT/sbatch.out" &
    WAIT_PID=$!
    wait "$WAIT_PID" || rc=$?
    WAIT_PID=""
    out=$(<"$ROOT/sbatch.out")
    JOB_ID=${out%%;*}
    JOB_ID=${JOB_ID%%$'\n'*}
    JOB_OK=0
    if ((rc == 124)); then
        fail "$label: job $JOB_ID did not finish within $LIMIT s"
    elif [[ -z "$JOB_ID" ]]; then
        fail "$label: sbatch failed (exit $rc)"
    else
        local state code
        state=$(job_field "$JOB_ID" JobState)
        code=$(job_field "$JOB_ID" ExitCode)
        if ((rc == 0)) && [[ "$state" == COMPLETED && "$code" == 0:0 ]]; then
            JOB_OK=1
        else
            fail "$label: job $JOB_ID: sbatch --wait exit $rc, JobState=$state ExitCode=$code"
        fi
    fi
}

# wait_finished JOB TIMEOUT: wait until the job has finished (or left the controller).
wait_finished() {
    local id=$1 limit=$2 t=$SECONDS state
    while ((SECONDS - t < limit)); do
        state=$(job_field "$id" JobState)
        case $state in
            COMPLETED | FAILED | CANCELLED | TIMEOUT | NODE_FAIL | OUT_OF_MEMORY | BOOT_FAIL | DEADLINE | PREEMPTED | "") return 0 ;;
        esac
        sleep 1
    done
    return 1
}

# Never fails: it is called after a failed check, as the last command of a || list.
show_log() {
    if [[ -f "$1" ]]; then
        echo "    --- $1:"
        sed 's/^/    | /' "$1" | tail -n "${2:-40}" || true
    else
        echo "    --- $1: missing"
    fi
}

# "case_id status tau_steady_pa" per case of an archive, columns found by name.
cases_of() {
    "$BIN" summary --csv "$1" 2>/dev/null | awk -F, '
        NR == 1 { for (i = 1; i <= NF; i++) c[$i] = i
                  if (!c["case_id"] || !c["status"] || !c["tau_steady_pa"]) { print "no case_id/status/tau_steady_pa columns"; exit 1 }
                  next }
        { print $c["case_id"], $c["status"], $c["tau_steady_pa"] }'
}

# check_done LABEL ARCHIVE N: the archive has N cases, all done.
check_done() {
    local label=$1 archive=$2 want=$3 rows total ndone
    if [[ ! -s "$archive" ]]; then
        fail "$label: no archive $archive"
        return 1
    fi
    if ! rows=$(cases_of "$archive"); then
        fail "$label: cofsweep summary --csv $archive failed: $rows"
        return 1
    fi
    total=$(grep -c . <<<"$rows" || true)
    ndone=$(awk '$2 == "done"' <<<"$rows" | grep -c . || true)
    if ((total == want && ndone == want)); then
        pass "$label: $archive has $ndone/$want cases done"
        return 0
    fi
    fail "$label: $archive has $ndone done of $total cases, want $want done"
    sed 's/^/    | /' <<<"$rows"
    return 1
}

# check_same_tau LABEL ARCHIVE REFERENCE: equal case_id and tau_steady_pa columns.
check_same_tau() {
    local label=$1 a=$2 ref=$3 d ra rr
    if ! rr=$(cases_of "$ref") || [[ -z "$rr" ]] || ! ra=$(cases_of "$a") || [[ -z "$ra" ]]; then
        fail "$label: cannot compare tau_steady_pa of $a with run (a): an archive is missing or unreadable"
        return 0
    fi
    if d=$(diff <(awk '{print $1, $3}' <<<"$rr") <(awk '{print $1, $3}' <<<"$ra")); then
        pass "$label: case_id and tau_steady_pa equal to run (a) ($(grep -c . <<<"$ra") cases)"
    else
        fail "$label: tau_steady_pa differs from run (a):"
        sed 's/^/    | /' <<<"$d"
    fi
}

case "$BIN$REPO$ROOT" in *,*) die "paths with commas cannot be passed through sbatch --export" ;; esac
JOBENV="ALL,COFSWEEP=$BIN,SWEEP=$SWEEP_CFG"

# ================================================================ cluster 1: one node
C1=$ROOT/one-node
start_cluster "$C1" "$NCPU" n1
W=$C1/work
mkdir -p "$W"

# (a) one sweep on one node: nproc workers + the master on nproc cores (--overcommit:
# two tasks on one core; sbatch's --oversubscribe would leave the job pending).
info "(a) sweep.sbatch on one node, $((NCPU + 1)) ranks"
t=$SECONDS
run_wait "(a) sweep.sbatch" -n $((NCPU + 1)) --overcommit --chdir "$W" -o "$W/a.out" \
    --export="$JOBENV,OUTPUT=$W/a.h5" "$REPO/slurm/sweep.sbatch"
if ((JOB_OK)); then pass "(a) sweep.sbatch: job $JOB_ID completed with exit code 0 in $((SECONDS - t)) s"; fi
check_done "(a) sweep.sbatch" "$W/a.h5" 6 || show_log "$W/a.out"
if grep -Eq "6 cases, $NCPU workers?," "$W/a.out"; then
    pass "(a) sweep.sbatch: $((NCPU + 1)) ranks = SLURM_NTASKS (master + $NCPU workers)"
else
    fail "(a) sweep.sbatch: the log does not show $NCPU workers"
    show_log "$W/a.out"
fi

# (r) requeue in the middle of a sweep: the restarted job finds the archive and resumes.
# One worker, so that the sweep (about 10 s) is still running when it is requeued.
info "(r) sweep.sbatch requeued mid-run"
t=$SECONDS
rid=$(sbatch --parsable -n 2 --chdir "$W" -o "$W/r.out" --export="$JOBENV,OUTPUT=$W/r.h5" "$REPO/slurm/sweep.sbatch") ||
    die "(r) sbatch failed"
rid=${rid%%;*}
for ((i = 0; i < 120; i++)); do
    grep -Eq '[1-5]/6 done' "$W/r.out" 2>/dev/null && break
    [[ "$(job_field "$rid" JobState)" =~ ^(PENDING|CONFIGURING|RUNNING)$ ]] || break
    sleep 0.5
done
if ! grep -Eq '[1-5]/6 done' "$W/r.out" 2>/dev/null; then
    fail "(r) job $rid ($(job_field "$rid" JobState)) finished no case within 60 s"
    show_log "$W/r.out"
else
    scontrol requeue "$rid" || fail "(r) scontrol requeue $rid failed"
    job_limit
    if ! wait_finished "$rid" "$LIMIT"; then
        fail "(r) requeued job $rid did not finish within $LIMIT s"
    fi
    restarts=$(job_field "$rid" Restarts)
    state=$(job_field "$rid" JobState)
    code=$(job_field "$rid" ExitCode)
    resumed=$(grep -Eo 'resuming: [0-9]+ done already' "$W/r.out" | grep -Eo '[0-9]+' || true)
    if [[ "$state" == COMPLETED && "$code" == 0:0 && "$restarts" == 1 && -n "$resumed" ]] &&
       ((resumed >= 1 && resumed < 6)) && grep -q 'exists: resuming' "$W/r.out"; then
        pass "(r) requeued job $rid restarted once, resumed with $resumed of 6 cases done, completed (exit 0) in $((SECONDS - t)) s"
    else
        fail "(r) requeued job $rid: JobState=$state ExitCode=$code Restarts=$restarts, resumed with '${resumed}' cases done"
        show_log "$W/r.out"
    fi
    check_done "(r) requeued sweep" "$W/r.h5" 6 && check_same_tau "(r) requeued sweep" "$W/r.h5" "$W/a.h5"
fi

# (t) a job that reaches its time limit requeues itself and resumes: a 2-minute limit,
# SIGUSR1 to the batch script 80 s before it (Slurm sends it at its next periodic time
# check after that point, so 10..40 s into the job), a sweep of 30 cases that takes
# longer than that with one worker. The script stops the sweep cleanly and calls
# scontrol requeue; the restart gets a longer limit here, so that it is not stopped
# again, and must resume (not start over) and finish.
info "(t) sweep.sbatch at its time limit requeues itself and resumes"
t=$SECONDS
tid=$(sbatch --parsable -n 2 --time=2 --signal=B:USR1@80 --chdir "$W" -o "$W/t.out" \
    --export="$JOBENV,OUTPUT=$W/t.h5,EXTRA_ARGS=--set sweep.seeds=15" "$REPO/slurm/sweep.sbatch") ||
    die "(t) sbatch failed"
tid=${tid%%;*}
for ((i = 0; i < 240; i++)); do
    grep -q 'requeued job' "$W/t.out" 2>/dev/null && break
    [[ "$(job_field "$tid" JobState)" =~ ^(PENDING|CONFIGURING|RUNNING|COMPLETING|REQUEUED)$ ]] || break
    sleep 0.5
done
if ! grep -q 'requeued job' "$W/t.out" 2>/dev/null; then
    fail "(t) job $tid ($(job_field "$tid" JobState)) did not requeue itself within 120 s"
    show_log "$W/t.out"
else
    scontrol update JobId="$tid" TimeLimit=10 || fail "(t) scontrol update TimeLimit of the requeued job $tid failed"
    job_limit
    if ! wait_finished "$tid" "$LIMIT"; then
        fail "(t) requeued job $tid did not finish within $LIMIT s"
    fi
    restarts=$(job_field "$tid" Restarts)
    state=$(job_field "$tid" JobState)
    code=$(job_field "$tid" ExitCode)
    resumed=$(grep -Eo 'resuming: [0-9]+ done already' "$W/t.out" | grep -Eo '[0-9]+' || true)
    if [[ "$state" == COMPLETED && "$code" == 0:0 && "$restarts" == 1 && -n "$resumed" ]] &&
       ((resumed >= 1 && resumed < 30)) && grep -q 'time limit near (SIGUSR1)' "$W/t.out"; then
        pass "(t) job $tid stopped at its time limit, requeued itself, resumed with $resumed of 30 cases done, completed in $((SECONDS - t)) s"
    else
        fail "(t) job $tid: JobState=$state ExitCode=$code Restarts=$restarts, resumed with '${resumed}' cases done"
        show_log "$W/t.out"
    fi
    check_done "(t) time-limited sweep" "$W/t.h5" 30 || show_log "$W/t.out"
fi

# (c) job array of 3 shards, then the merge after it (afterok). Two ranks per shard,
# sharing the cores (--oversubscribe: jobs share cores; the partition allows it).
info "(c) sweep-array.sbatch --array=0-2, merge.sbatch --dependency=afterok"
t=$SECONDS
aid=$(sbatch --parsable --array=0-2 -n 2 --oversubscribe --chdir "$W" -o "$W/array-%a.out" \
    --export="$JOBENV,OUTPUT_DIR=$W/shards" "$REPO/slurm/sweep-array.sbatch") || die "(c) sbatch of the array failed"
aid=${aid%%;*}
run_wait "(c) merge.sbatch" --dependency="afterok:$aid" --chdir "$W" -o "$W/merge.out" \
    --export="$JOBENV,OUTPUT_DIR=$W/shards,OUTPUT=$W/merged.h5" "$REPO/slurm/merge.sbatch"
((JOB_OK)) && pass "(c) merge.sbatch: job $JOB_ID ran after array $aid and completed with exit code 0 in $((SECONDS - t)) s"
# The merge ran under afterok, so Slurm saw every task exit 0; each task's log must
# also show its own shard and exit code (the records may be purged by now, MinJobAge).
for k in 0 1 2; do
    if grep -q -- "cofsweep run --shard $k/3 exited with 0" "$W/array-$k.out" 2>/dev/null; then
        check_done "(c) array task $k (shard $k/3)" "$W/shards/shard-$k.h5" 2
    else
        fail "(c) array task ${aid}_$k did not run shard $k/3 to exit code 0"
        show_log "$W/array-$k.out"
    fi
done
check_done "(c) merged archive" "$W/merged.h5" 6 || show_log "$W/merge.out"
check_same_tau "(c) merged archive" "$W/merged.h5" "$W/a.h5"

stop_cluster
info "one-node cluster stopped"

# ================================================================ cluster 2: two nodes
C2=$ROOT/two-nodes
start_cluster "$C2" 1 n1 n2
W2=$C2/work
mkdir -p "$W2"

# (b) one sweep over two nodes, one rank each: rank 0 (master) on one, rank 1 (worker)
# on the other. DEBUG=1 makes every rank print SLURMD_NODENAME, which the slurmstepd
# of the node that started its Open MPI daemon sets, and mpirun print its map.
# Both "nodes" are this machine, so Open MPI would bind each node's first rank to the
# same core; binding is pointless here.
info "(b) sweep.sbatch on two nodes, -N 2 -n 2"
t=$SECONDS
run_wait "(b) sweep.sbatch -N 2" -N 2 -n 2 --chdir "$W2" -o "$W2/b.out" \
    --export="$JOBENV,OUTPUT=$W2/b.h5,DEBUG=1,OMPI_MCA_hwloc_base_binding_policy=none" "$REPO/slurm/sweep.sbatch"
((JOB_OK)) && pass "(b) sweep.sbatch -N 2: job $JOB_ID on $(job_field "$JOB_ID" NodeList) completed with exit code 0 in $((SECONDS - t)) s"
check_done "(b) sweep.sbatch -N 2" "$W2/b.h5" 6 || show_log "$W2/b.out"
check_same_tau "(b) sweep.sbatch -N 2" "$W2/b.h5" "$W/a.h5"
node0=$(sed -n 's|^sweep.sbatch: rank 0/2 on node \([^ ]*\) .*|\1|p' "$W2/b.out" 2>/dev/null || true)
node1=$(sed -n 's|^sweep.sbatch: rank 1/2 on node \([^ ]*\) .*|\1|p' "$W2/b.out" 2>/dev/null || true)
map_nodes=$(grep -Eo 'Data for node: n[12][[:space:]]+Num slots: 1[[:space:]]+Max slots: 0[[:space:]]+Num procs: 1' "$W2/b.out" 2>/dev/null |
    awk '{print $4}' | sort | tr '\n' ' ' || true)
if [[ -n "$node0" && -n "$node1" && "$node0" != "$node1" && "$node0 $node1" =~ ^(n1\ n2|n2\ n1)$ &&
      "$map_nodes" == "n1 n2 " ]] && grep -q '6 cases, 1 worker' "$W2/b.out"; then
    pass "(b) placement: rank 0 (master) on $node0, rank 1 (worker) on $node1; mpirun's map: one process on each of n1, n2"
else
    fail "(b) placement: rank 0 on '${node0}', rank 1 on '${node1}', map nodes '${map_nodes}'"
    show_log "$W2/b.out"
fi
# Independent of what the job prints: mpirun starts its daemons with srun (step 0 of
# the job), so each node's own slurmd must have launched a task of that step.
for n in n1 n2; do
    if grep -q "launch task StepId=$JOB_ID.0 " "$C2/slurmd-$n.log" 2>/dev/null; then
        pass "(b) placement: slurmd of $n launched step $JOB_ID.0 (mpirun's daemon on $n)"
    else
        fail "(b) placement: slurmd of $n did not launch step $JOB_ID.0"
        show_log "$C2/slurmd-$n.log" 20
    fi
done

stop_cluster
info "two-node cluster stopped"

if ((failures)); then
    echo "FAIL: $failures check(s) failed"
    exit 1
fi
echo "PASS: all Slurm tests"
