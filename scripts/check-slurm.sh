#!/usr/bin/env bash
# The Slurm path of `cohpack sweep` on a real Slurm: a single-node cluster of its own (munged,
# slurmctld, slurmd started here as root, without systemd, from a slurm.conf written into a
# temporary folder), the job array of `cohpack sweep --slurm` for the three small scenes of
# tests/data/slurm/ submitted to it, and the results compared with a plain `cohpack sweep` of
# the same scenes: the final states must be bit-identical (one thread per run in both).
# Three tasks are stopped mid-run, and each must resume from its checkpoint:
#   - one requeued from outside (`scontrol requeue`, as an administrator or preemption does);
#   - one sent SIGUSR1 on its batch shell only (`scancel --batch --signal=USR1`), which is what
#     the script's `#SBATCH --signal=B:USR1@120` does before the time limit: the script's trap
#     checkpoints the run and requeues the task itself;
#   - one cancelled (`scancel`): it must stay cancelled (not requeue itself); it is then
#     resubmitted (`sbatch --array=2`), as a user would.
# Installs Debian's slurm-wlm and munge when they are missing (apt-get). Every daemon it starts
# is stopped on exit. Exit 0 when every check passed, 1 on a mismatch, 2 on bad usage.
#
# Usage (as root): bash scripts/check-slurm.sh [BUILD_DIR]      (default: build)
#   KEEP=1 keeps the temporary folder (logs, runs) also when the check passed.
set -euo pipefail

root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build}
cohpack=$(realpath "$build/cohpack" 2>/dev/null || true)
scenes=$root/tests/data/slurm
started=$(date +%s)

say() { printf '[check-slurm %3ds] %s\n' "$(($(date +%s) - started))" "$*"; }
die() {
  say "FAILED: $*" >&2
  exit 1
}

if [[ $(id -u) != 0 ]]; then
  echo "check-slurm: run as root (it starts munged, slurmctld and slurmd)" >&2
  exit 2
fi
if [[ ! -x $cohpack ]]; then
  echo "check-slurm: no cohpack binary at $build/cohpack: build first, or name the build folder" >&2
  exit 2
fi

# --- Slurm and munge, from Debian, when missing -------------------------------------------------
need=(munged mungekey slurmctld slurmd sbatch scontrol squeue sinfo scancel)
missing() {
  for tool in "${need[@]}"; do command -v "$tool" >/dev/null || return 0; done
  return 1
}
if missing; then
  say "installing slurm-wlm and munge (apt-get)"
  # Installing must not start the system's own munge/slurm services: this script runs its own.
  policy=/usr/sbin/policy-rc.d
  made_policy=false
  if [[ ! -e $policy ]]; then
    printf '#!/bin/sh\nexit 101\n' >"$policy"
    chmod 755 "$policy"
    made_policy=true
  fi
  apt_install() {
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends slurm-wlm munge
  }
  installed=true
  apt_install >/dev/null || { apt-get update -q >/dev/null && apt_install >/dev/null; } ||
    installed=false
  [[ $made_policy == true ]] && rm -f "$policy"
  [[ $installed == true ]] || die "apt-get could not install slurm-wlm and munge (see its output)"
  missing && die "apt-get installed slurm-wlm and munge, but ${need[*]} are still not all on PATH"
fi
say "$(slurmctld -V), $(munged -V 2>&1 | awk '{print $1; exit}')"

# --- a private cluster in a temporary folder ----------------------------------------------------
tmp=$(mktemp -d /tmp/cohpack-slurm.XXXXXX)
mkdir -p "$tmp"/{munge,state,spool,log,work}
pids=()  # the daemons started here, stopped in the reverse order
submitted=()  # the jobs submitted, cancelled on exit
steps_before=" $(pgrep -x slurmstepd | tr '\n' ' ' || true) "
new_steps() {
  local pid
  for pid in $(pgrep -x slurmstepd || true); do [[ $steps_before == *" $pid "* ]] || echo "$pid"; done
}
cleanup() {
  local code=$? k pid
  set +e
  for j in "${submitted[@]}"; do scancel "$j" 2>/dev/null; done
  for _ in $(seq 60); do
    [[ -z $(squeue -h 2>/dev/null) && -z $(new_steps) ]] && break
    sleep 0.5
  done
  for ((k = ${#pids[@]} - 1; k >= 0; k--)); do
    pid=${pids[k]}
    kill -TERM "$pid" 2>/dev/null
    for _ in $(seq 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -0 "$pid" 2>/dev/null && kill -KILL "$pid"
    wait "$pid" 2>/dev/null
  done
  # A step daemon of this cluster that outlived slurmd (none is expected).
  for pid in $(new_steps); do
    say "stopping a leftover slurmstepd $pid"
    kill -KILL "$pid"
  done
  if [[ $code == 0 && -z ${KEEP:-} ]]; then
    rm -rf "$tmp"
  else
    say "logs and runs kept in $tmp"
  fi
  exit "$code"
}
trap cleanup EXIT
trap 'exit 1' INT TERM

node=$(hostname -s)
# The memory slurmd finds, so that the node is not drained for claiming more than it has.
mem=$(slurmd -C 2>/dev/null | sed -n 's/.*RealMemory=\([0-9]*\).*/\1/p')
[[ -n $mem ]] || mem=$(($(awk '/^MemTotal/ {print $2}' /proc/meminfo) / 1024))
conf=$tmp/slurm.conf
export SLURM_CONF=$conf
cat >"$conf" <<EOF
# Written by cohpack scripts/check-slurm.sh: a one-node cluster for the check, run as root.
ClusterName=cohpack-check
SlurmctldHost=$node(127.0.0.1)
SlurmctldPort=16817
SlurmdPort=16818
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$tmp/munge/munge.socket
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/log/slurmctld.log
SlurmdLogFile=$tmp/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
SwitchType=switch/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
KillWait=30
MinJobAge=600
NodeName=$node NodeAddr=127.0.0.1 CPUs=2 RealMemory=$mem State=UNKNOWN
PartitionName=check Nodes=$node Default=YES MaxTime=INFINITE State=UP
EOF

# Waits up to $1 seconds for the command after it to succeed.
wait_for() {
  local limit=$1
  shift
  for _ in $(seq $((limit * 5))); do "$@" && return 0; sleep 0.2; done
  return 1
}

mungekey --create --keyfile="$tmp/munge/munge.key"
munged --force --foreground --socket="$tmp/munge/munge.socket" --key-file="$tmp/munge/munge.key" \
  --pid-file="$tmp/munge/munged.pid" --seed-file="$tmp/munge/munged.seed" \
  --log-file="$tmp/log/munged.log" >>"$tmp/log/munged.log" 2>&1 &
pids+=($!)
wait_for 10 test -S "$tmp/munge/munge.socket" || die "munged did not start (see $tmp/log/munged.log)"
slurmctld -D -c -f "$conf" >>"$tmp/log/slurmctld.log" 2>&1 &
pids+=($!)
slurmd -D -f "$conf" -N "$node" >>"$tmp/log/slurmd.log" 2>&1 &
pids+=($!)
node_idle() { [[ $(sinfo -h -n "$node" -o %T 2>/dev/null) == idle ]]; }
wait_for 60 node_idle ||
  die "node $node is not idle (sinfo: $(sinfo -h -N -o '%N %T %E' 2>&1)); see $tmp/log"
say "cluster up: node $node, CPUs=2, RealMemory=$mem MB, config $conf"

# --- the reference: the same scenes with cohpack sweep ------------------------------------------
scene_files=("$scenes"/*.toml)
say "reference: cohpack sweep of ${#scene_files[@]} scenes, 2 at a time x 1 thread"
"$cohpack" sweep "$scenes" --jobs 2 --threads-per-job 1 --runs "$tmp/runs-local" \
  >"$tmp/log/sweep-local.txt" ||
  die "the reference sweep failed: $(tail -5 "$tmp/log/sweep-local.txt")"
say "reference done"

# --- the job array ------------------------------------------------------------------------------
cd "$tmp/work"
"$cohpack" sweep "$scenes" --slurm job.sh --threads-per-job 1 --time 0:30:00 \
  --runs "$tmp/runs-slurm" >/dev/null
names=()
while read -r f; do
  names+=("$(sed -n 's/^name = "\(.*\)"$/\1/p' "$f")")
done < <(sed -n "s/^  '\(.*\.toml\)'$/\1/p" job.sh)
((${#names[@]} == 3)) || die "job.sh lists ${#names[@]} scenes, expected 3"
job=$(sbatch --parsable job.sh)
submitted+=("$job")
say "submitted array job $job: tasks 0-2 = ${names[*]}"

field() { scontrol -o show job "$1" 2>/dev/null | sed -n "s/.* $2=\([^ ]*\).*/\1/p"; }
running_with_checkpoint() {
  [[ $(field "$1" JobState) == RUNNING && -e $2/checkpoint.bin && ! -e $2/summary.json ]]
}
pending() { [[ $(field "$1" JobState) == PENDING ]]; }
queued() { squeue -h -j "$1" 2>/dev/null | grep -q .; }
# Once task $1 runs and has a checkpoint, runs the command after it on the task.
stop_midrun() {
  local k=$1 task=$job"_"$1 out=$tmp/runs-slurm/${names[$1]}
  shift
  wait_for 120 running_with_checkpoint "$task" "$out" ||
    die "task $task did not run with a checkpoint in $out (state $(field "$task" JobState))"
  "$@" "$task"
  say "task $task (${names[$k]}): '$*' at t = $(tail -1 "$out/timeseries.csv" | cut -d, -f1) s"
}
# A requeued task waits ~2 min before it may start again: make it eligible now.
requeued() {
  wait_for 60 pending "$1" || die "task $1 was not requeued (state $(field "$1" JobState))"
  scontrol update JobId="$1" StartTime=now
  say "task $1: requeued; StartTime=now"
}
# As an administrator or preemption does: Slurm signals every process of the task and requeues it.
stop_midrun 0 scontrol requeue
requeued "$job"_0
# As `--signal=B:USR1@120` does before the time limit: the script checkpoints and requeues itself.
stop_midrun 1 scancel --batch --signal=USR1
requeued "$job"_1
# As a user does: the task must end for good (not requeue itself); a resubmission resumes it.
stop_midrun 2 scancel
wait_for 60 eval '! queued '"$job"'_2 || pending '"$job"'_2' || die "task ${job}_2 did not end"
[[ $(field "$job"_2 JobState) == CANCELLED ]] ||
  die "task ${job}_2 was cancelled but is $(field "$job"_2 JobState): the script requeued it"
say "task ${job}_2: cancelled, not requeued"

wait_for 600 eval '! queued '"$job" || die "the array did not finish in 10 min: $(squeue 2>&1)"
say "array job $job finished"
job2=$(sbatch --parsable --array=2 job.sh)
submitted+=("$job2")
say "resubmitted task 2 as array job $job2"
wait_for 300 eval '! queued '"$job2" || die "job $job2 did not finish in 5 min: $(squeue 2>&1)"
say "array job $job2 finished"

# --- the checks ---------------------------------------------------------------------------------
fail=0
bad() {
  say "MISMATCH: $*"
  fail=1
}
# Task $1 of job $2 (its final attempt), expected to have restarted $3 times.
check_task() {
  local k=$1 task=$2_$1 restarts=$3 name=${names[$1]} st ec rs a b resumed
  st=$(field "$task" JobState) ec=$(field "$task" ExitCode) rs=$(field "$task" Restarts)
  [[ $st == COMPLETED && $ec == 0:0 ]] || bad "task $task ($name): JobState=$st ExitCode=$ec"
  [[ $rs == "$restarts" ]] || bad "task $task ($name): Restarts=$rs, expected $restarts"
  a=$tmp/runs-local/$name/final_state.csv b=$tmp/runs-slurm/$name/final_state.csv
  if [[ ! -e $b ]]; then
    bad "$name: no $b"
  elif ! cmp -s "$a" "$b"; then
    bad "$name: $b differs from the reference $a"
  fi
  resumed=$(grep -o 'resumed at step [0-9]* (t = [^)]*)' "$tmp/runs-slurm/$name/log.txt" || true)
  say "task $task $name: $st, exit $ec, restarts $rs, $(grep -o '"stop_reason": "[a-z_]*"' \
    "$tmp/runs-slurm/$name/summary.json"), ${resumed:-not resumed}, final_state.csv" \
    "$(cmp -s "$a" "$b" && echo identical || echo DIFFERENT)"
}
check_task 0 "$job" 1
check_task 1 "$job" 1
check_task 2 "$job2" 0
for k in 0 1 2; do
  name=${names[$k]}
  n=$(grep -c "resumed at step" "$tmp/runs-slurm/$name/log.txt" || true)
  if ((k < 2)); then
    ((n == 1)) || bad "$name: its log.txt says it resumed $n times, expected once"
    # The first attempt's lines too: the log of a requeued task is appended to.
    log=cohpack-${job}_$k.log
    if ! grep -q "start $name (new)" "$log" || ! grep -q "start $name (resume)" "$log"; then
      bad "$log does not hold both the first and the resumed attempt of $name"
    fi
  else
    ((n == 1)) || bad "$name: its log.txt says it resumed $n times, expected once (resubmitted)"
    grep -q "start $name (resume)" "cohpack-${job2}_2.log" ||
      bad "cohpack-${job2}_2.log: the resubmitted task did not resume $name"
  fi
done
if ((fail)); then
  say "the Slurm runs do not match cohpack sweep's: see $tmp"
  exit 1
fi
say "passed: 3 of 3 Slurm tasks bit-identical to cohpack sweep; resumed after scontrol requeue," \
  "after the time-limit signal, and after scancel and resubmission"
