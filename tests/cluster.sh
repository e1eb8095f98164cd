#!/usr/bin/env bash
# deploy/slurm/submit.sh and deploy/parallel/render.sh run for real: starts a throw-away
# single-node Slurm cluster (munged, slurmctld, slurmd in the foreground under a temporary
# directory, on free ports) and an sshd on localhost, then checks that
#   - a job array of shards and its merge job give the single-process render bit for bit;
#   - when one shard task fails, the merge job does not run, `phongrt merge` names the missing
#     shard, and submitting only that one (--only) completes the image, bit for bit;
#   - a batch of scene files renders one scene per array task;
#   - GNU parallel on local cores, after a failed shard and --only, and over ssh with
#     --transfer (no shared paths) gives the same bits.
# Stops every daemon it started by the PID it recorded. Run by .ci/run after `cargo test`;
# installs Debian's slurmctld slurmd slurm-client munge parallel openssh-server rsync when
# missing (needs root, as slurmd and sshd do).
#
#   bash tests/cluster.sh
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
say() { echo "cluster: [${SECONDS} s] $*"; }
fail() {
    echo "cluster: FAILED: $*" >&2
    exit 1
}

if ((EUID != 0)); then
    command -v sudo >/dev/null || fail "needs root (slurmd and sshd) or sudo"
    exec sudo -E bash "$0" "$@"
fi
packages=(slurmctld slurmd slurm-client munge parallel openssh-server rsync)
if ! command -v slurmctld >/dev/null || ! command -v parallel >/dev/null ||
    ! command -v rsync >/dev/null || ! [[ -x /usr/sbin/sshd ]] || ! command -v munged >/dev/null; then
    export DEBIAN_FRONTEND=noninteractive
    apt-get install -y -q --no-install-recommends "${packages[@]}" >/dev/null ||
        { apt-get update -q >/dev/null && apt-get install -y -q --no-install-recommends "${packages[@]}" >/dev/null; }
fi
cargo build --release --quiet
phongrt=$root/target/release/phongrt

work=$(mktemp -d)
pids=()
stop_daemons() {
    local pid
    for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
    for pid in "${pids[@]}"; do wait "$pid" 2>/dev/null || true; done
    rm -rf "$work"
}
trap stop_daemons EXIT
# Starts "$@" in the background with its output in $work/log/NAME.log and records its PID.
start() {
    local name=$1
    shift
    "$@" >"$work/log/$name.log" 2>&1 &
    pids+=($!)
}
free_port() {
    local port
    while :; do
        port=$((20000 + RANDOM % 40000))
        (echo >"/dev/tcp/127.0.0.1/$port") 2>/dev/null || { echo "$port"; return; }
    done
}
# Waits up to $1 seconds for the command after it to succeed.
wait_for() {
    local seconds=$1 tries
    shift
    for ((tries = 0; tries < seconds * 10; tries++)); do
        if "$@" >/dev/null 2>&1; then return 0; fi
        sleep 0.1
    done
    return 1
}

# --- the cluster ---
host=$(hostname)
mkdir -p "$work"/{log,state,spool/"$host",munge}
mungekey --create --keyfile="$work/munge/munge.key"
start munged munged --foreground --force --socket="$work/munge/socket" \
    --key-file="$work/munge/munge.key" --pid-file="$work/munge/munged.pid" \
    --seed-file="$work/munge/seed" --log-file="$work/log/munged.file.log"
wait_for 10 test -S "$work/munge/socket" || fail "munged did not start: $(cat "$work/log/munged.log")"
cat >"$work/slurm.conf" <<EOF
ClusterName=phongrt-ci
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$(free_port)
SlurmdPort=$(free_port)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$work/munge/socket
CredType=cred/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool/%n
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SlurmdParameters=config_overrides
SchedulerParameters=batch_sched_delay=0
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
ReturnToService=2
MinJobAge=600
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
NodeName=$host NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=ci Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$work/slurm.conf
start slurmctld slurmctld -D -f "$SLURM_CONF"
start slurmd slurmd -D -f "$SLURM_CONF"
node_idle() { sinfo -h -o %T | grep -qx idle; }
wait_for 30 node_idle || fail "the node never became idle: $(tail -5 "$work"/log/slurm*.log)"
say "single-node Slurm cluster up (daemons ${pids[*]})"

# Waits for jobs $1 (comma-separated) to leave the queue.
wait_jobs() {
    local jobs=$1 tries
    for ((tries = 0; tries < 1200; tries++)); do
        [[ -n $(squeue -h -j "$jobs" -o %i 2>/dev/null) ]] || return 0
        sleep 0.1
    done
    fail "jobs $jobs still queued after 120 s: $(squeue)"
}
job_state() { scontrol show job "$1" | grep -o 'JobState=[A-Z_]*' | head -1 | cut -d= -f2; }
# Submits with deploy/slurm/submit.sh "$@", waits, and prints "ARRAY MERGE".
submit_and_wait() {
    local output array merge
    output=$(deploy/slurm/submit.sh "$@") || fail "submit.sh $*"
    echo "$output" >&2
    array=$(grep -o '^array job [0-9]*' <<<"$output" | grep -o '[0-9]*$') || fail "no array job id"
    merge=$(grep -o '^merge job [0-9]*' <<<"$output" | grep -o '[0-9]*$' || true)
    wait_jobs "$array${merge:+,$merge}"
    echo "$array $merge"
}

# --- what the cluster must reproduce ---
scene=$root/scenes/meshes.ron
options=(--size 160x120 --max-samples 16 --threshold 0.02)
"$phongrt" render "$scene" "${options[@]}" -o "$work/whole.exr" -o "$work/whole.png" >/dev/null
export PHONGRT=$phongrt
# A phongrt that fails as shard 2 of 4 would on a broken node.
cat >"$work/broken-node.sh" <<EOF
#!/bin/sh
for a in "\$@"; do [ "\$a" = 2/4 ] && { echo "broken node: shard 2/4 lost" >&2; exit 1; }; done
exec "$phongrt" "\$@"
EOF
chmod +x "$work/broken-node.sh"

# 1. A job array of shards and its merge job.
mkdir "$work/slurm"
ids=$(submit_and_wait "$scene" "$work/slurm/meshes.exr" 4 "${options[@]}")
read -r array merge <<<"$ids"
[[ $(job_state "$merge") == COMPLETED ]] || fail "merge job $merge: $(job_state "$merge")"
cmp "$work/whole.exr" "$work/slurm/meshes.exr" || fail "the merged EXR differs from the single-process render"
say "submit.sh: array $array (4 shards) + merge $merge = the single-process EXR, bit for bit"

# 2. One shard task fails; merge names it; only that one is submitted again.
mkdir "$work/retry"
out=$work/retry/meshes.png
ids=$(PHONGRT=$work/broken-node.sh submit_and_wait "$scene" "$out" 4 "${options[@]}")
read -r array merge <<<"$ids"
[[ $(job_state "$merge") == CANCELLED ]] || fail "merge job $merge ran after a failed shard: $(job_state "$merge")"
[[ ! -e $out ]] || fail "an image was written although a shard failed"
set +e
message=$("$phongrt" merge "$out.parts"/part-*-of-4.exr -o "$out" 2>&1)
status=$?
set -e
((status == 2)) || fail "merge of incomplete parts exited $status: $message"
missing=$(grep -o -- '--shard [0-9]*/4' <<<"$message" | grep -o ' [0-9]*' | tr -d ' ' | paste -sd,)
[[ $missing == 2 ]] || fail "merge named shards '$missing', expected 2: $message"
[[ ! -e $out ]] || fail "merge wrote an image from incomplete parts"
ids=$(submit_and_wait --only "$missing" "$scene" "$out" 4 "${options[@]}")
read -r array merge <<<"$ids"
[[ $(job_state "$merge") == COMPLETED ]] || fail "merge job $merge after --only: $(job_state "$merge")"
cmp "$work/whole.png" "$out" || fail "the PNG merged after re-running shard 2 differs"
say "submit.sh: shard 2 failed, merge named it, --only $missing completed the PNG bit for bit"

# 3. A batch: one array task per scene file of a list.
mkdir "$work/batch"
printf '%s\n' "# two frames" "$root/scenes/spheres.ron $work/batch/spheres.png" \
    "$root/scenes/falloff.ron	$work/batch/falloff.exr" >"$work/batch/list.txt"
ids=$(submit_and_wait --batch "$work/batch/list.txt" --samples 2 --size 96x72)
read -r array merge <<<"$ids"
for frame in spheres.png falloff.exr; do
    "$phongrt" render "$root/scenes/${frame%.*}.ron" --samples 2 --size 96x72 -o "$work/single-$frame" >/dev/null
    cmp "$work/single-$frame" "$work/batch/$frame" || fail "batch frame $frame differs"
done
say "submit.sh --batch: array $array rendered both scenes of the list, bit for bit"

# 4. GNU parallel on this machine's cores; then with a failed shard and --only.
mkdir "$work/parallel"
deploy/parallel/render.sh "$scene" "$work/parallel/meshes.png" 4 "${options[@]}" >/dev/null
cmp "$work/whole.png" "$work/parallel/meshes.png" || fail "parallel/render.sh's PNG differs"
out=$work/parallel/retry.exr
set +e
message=$(PHONGRT=$work/broken-node.sh deploy/parallel/render.sh "$scene" "$out" 4 "${options[@]}" 2>&1)
status=$?
set -e
((status != 0)) && [[ ! -e $out ]] || fail "render.sh succeeded with a failed shard: $message"
missing=$(grep -o -- '--shard [0-9]*/4' <<<"$message" | grep -o ' [0-9]*' | tr -d ' ' | paste -sd,)
[[ $missing == 2 ]] || fail "render.sh named shards '$missing', expected 2: $message"
deploy/parallel/render.sh --only "$missing" "$scene" "$out" 4 "${options[@]}" >/dev/null
cmp "$work/whole.exr" "$out" || fail "parallel/render.sh --only $missing gave another EXR"
say "parallel/render.sh: local cores, and a failed shard re-run with --only, bit for bit"

# 5. GNU parallel over ssh, copying phongrt and the scene to the host and the parts back.
mkdir -p "$work/ssh" /run/sshd
ssh-keygen -q -t ed25519 -N '' -f "$work/ssh/host_key"
ssh-keygen -q -t ed25519 -N '' -f "$work/ssh/user_key"
port=$(free_port)
cat >"$work/ssh/sshd_config" <<EOF
Port $port
ListenAddress 127.0.0.1
HostKey $work/ssh/host_key
AuthorizedKeysFile $work/ssh/user_key.pub
PidFile $work/ssh/sshd.pid
StrictModes no
UsePAM no
PasswordAuthentication no
PermitRootLogin prohibit-password
EOF
start sshd /usr/sbin/sshd -D -e -f "$work/ssh/sshd_config"
ssh_command="ssh -p $port -i $work/ssh/user_key -o BatchMode=yes -o StrictHostKeyChecking=no -o UserKnownHostsFile=/dev/null -o LogLevel=ERROR"
wait_for 10 $ssh_command root@127.0.0.1 true || fail "sshd did not start: $(cat "$work/log/sshd.log")"
echo "2/$ssh_command root@127.0.0.1" >"$work/ssh/hosts"
deploy/parallel/render.sh --sshloginfile "$work/ssh/hosts" --transfer "$scene" \
    "$work/ssh/meshes.exr" 4 "${options[@]}" >/dev/null
cmp "$work/whole.exr" "$work/ssh/meshes.exr" || fail "parallel/render.sh --transfer gave another EXR"
say "parallel/render.sh --sshloginfile --transfer: 4 shards over ssh, bit for bit"
say "all checks passed; stopping daemons ${pids[*]}"
