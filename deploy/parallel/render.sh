#!/usr/bin/env bash
# Renders one phongrt frame in N shards with GNU parallel, on this machine's cores or on the
# hosts of an --sshloginfile, and merges the parts.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
# shellcheck source=../common.sh
source "$here/../common.sh"

usage() {
    cat <<'USAGE'
Usage: render.sh [options] SCENE.ron OUT.(png|exr) N [render options...]
  Renders shards 0..N-1 (`phongrt render --shard I/N`) into OUT.parts/, then merges them
  into OUT with `phongrt merge`.
Options:
  --sshloginfile FILE  run on the hosts listed in FILE (GNU parallel's format: `host`,
                       `user@host`, `4/host` for 4 shards at once; `:` is this machine).
                       Without --transfer, every host must see the scene, its meshes, phongrt
                       and OUT.parts/ at the same paths (a shared filesystem).
  --transfer           no shared filesystem: copy phongrt and the scene's directory (which must
                       hold its meshes) to each host before its first shard, bring each part
                       back, and clean up (rsync on both ends).
  --jobs J             shards at once on this machine (default: as many as it has cores,
                       its cores shared out as render threads), or per host without a count
                       in FILE (default 1, with all of the host's cores).
  --only I,J,...       render just these shards (those `phongrt merge` named as missing).
Environment:
  PHONGRT                the phongrt to run (default: phongrt on PATH)
  PHONGRT_PARALLEL_ARGS  more GNU parallel options, e.g. "--retries 3"
USAGE
}

logins= transfer=false jobs= only=
while (($#)); do
    case $1 in
    -h | --help) usage; exit 0 ;;
    --sshloginfile) (($# >= 2)) || die "--sshloginfile needs a file"; logins=$2; shift 2 ;;
    --transfer) transfer=true; shift ;;
    --jobs) (($# >= 2)) || die "--jobs needs a number"; jobs=$2; shift 2 ;;
    --only) (($# >= 2)) || die "--only needs a list of indices"; only=$2; shift 2 ;;
    *) break ;;
    esac
done
(($# >= 3)) || { usage >&2; exit 2; }
scene=$1 out=$2 count=$3
shift 3
check_scene "$scene"
check_output "$out"
check_count "$count"
command -v parallel >/dev/null || die "GNU parallel is not on PATH (Debian: apt install parallel)"
phongrt=$(resolve_phongrt)
[[ -z $logins || -r $logins ]] || die "--sshloginfile '$logins' cannot be read"
[[ -z $jobs || $jobs =~ ^[1-9][0-9]*$ ]] || die "--jobs takes a whole number from 1, got '$jobs'"
$transfer && [[ -z $logins ]] && die "--transfer copies files to the hosts of an --sshloginfile"
scene=$(absolute "$scene") out=$(absolute "$out")
[[ -z $logins ]] || logins=$(absolute "$logins")
parts=$out.parts
mkdir -p "$parts"

indices=()
if [[ -n $only ]]; then
    check_only "$only" "$count"
    IFS=, read -ra indices <<<"$only"
else
    for ((i = 0; i < count; i++)); do indices+=("$i"); done
fi

# Render options; on this machine, its cores shared out between the shards that run at once.
options=("$@")
has_threads=false
for option in "$@"; do
    case $option in --threads | --threads=*) has_threads=true ;; esac
done
run=(parallel --halt never --joblog "$parts/joblog.txt" --tag)
read -ra extra <<<"${PHONGRT_PARALLEL_ARGS:-}"
run+=("${extra[@]}")
if [[ -z $logins ]]; then
    cores=$(nproc)
    slots=${jobs:-$((${#indices[@]} < cores ? ${#indices[@]} : cores))}
    run+=(--jobs "$slots")
    $has_threads || options+=(--threads "$((cores > slots ? cores / slots : 1))")
else
    run+=(--sshloginfile "$logins" --jobs "${jobs:-1}")
fi

part="part-{}-of-$count.exr"
if $transfer; then
    # Paths with /./ arrive relative to the remote work dir (rsync -R), which is one per run
    # and host, since basefiles go to a host once.
    scene_dir=$(dirname "$scene")
    workdir=/tmp/phongrt-$(hostname)-$$
    run+=(--workdir "$workdir" --basefile "$(dirname "$phongrt")/./$(basename "$phongrt")"
        --basefile "$(dirname "$scene_dir")/./$(basename "$scene_dir")"
        --return "$part" --cleanup)
    command=("./$(basename "$phongrt")" render "$(basename "$scene_dir")/$(basename "$scene")")
    cd "$parts"
else
    command=("$phongrt" render "$scene")
    part=$parts/$part
fi

echo "rendering shards ${indices[*]} of $count of $scene into $parts/"
status=0
"${run[@]}" "${command[@]}" --shard "{}/$count" -o "$part" "${options[@]}" ::: "${indices[@]}" || status=$?
if $transfer; then
    # --cleanup leaves the scene directory (a basefile) behind.
    parallel --nonall --sshloginfile "$logins" "${extra[@]}" rm -rf "$workdir" ||
        echo "$(basename "$0"): could not remove $workdir on every host" >&2
fi
if ((status > 0 && status <= 100)); then
    echo "$(basename "$0"): $status shard(s) failed (see $parts/joblog.txt)" >&2
elif ((status != 0)); then
    echo "$(basename "$0"): GNU parallel stopped with status $status" >&2
fi
# The parts that exist, so that merge names the shards that are missing.
files=()
for ((i = 0; i < count; i++)); do
    [[ ! -e $parts/part-$i-of-$count.exr ]] || files+=("$parts/part-$i-of-$count.exr")
done
((${#files[@]})) || die "no shard was rendered: none of $parts/part-*-of-$count.exr exists"
if ! "$phongrt" merge "${files[@]}" -o "$out"; then
    echo "$(basename "$0"): render only the shards named above again: $(basename "$0") --only I,J,... with the same arguments" >&2
    exit 1
fi
