#!/usr/bin/env bash
# Renders phongrt scenes on a Slurm cluster with a shared filesystem: one frame split into
# shards (a job array, then a merge job), or a batch of scene files (one array task each).
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
# shellcheck source=../common.sh
source "$here/../common.sh"

usage() {
    cat <<'USAGE'
Usage:
  submit.sh [--only I,J,...] SCENE.ron OUT.(png|exr) N [render options...]
      A job array of N shard tasks (each runs `phongrt render --shard I/N`) and a merge job
      that starts once every one of them has succeeded. Parts and logs go to OUT.parts/.
  submit.sh --batch [--only I,J,...] LIST [render options...]
      One array task per scene: each line of LIST is `SCENE.ron [OUT.(png|exr)]` (separated
      by a tab or spaces; relative paths start from LIST's directory; OUT defaults to the
      scene with .png; `#` starts a comment). Logs go to LIST.slurm/.
  --only I,J,...  submit just these array indices: the shards `phongrt merge` names as
                  missing, or the lines of a batch that failed (counted from 0).
Environment:
  PHONGRT                the phongrt to run (default: phongrt on PATH), on the shared filesystem
  PHONGRT_SBATCH_ARGS    more sbatch options for every job, e.g. "--partition=long --time=2:00:00"
  PHONGRT_CPUS_PER_TASK  CPUs per task, which is also its render threads (default: Slurm's)
  PHONGRT_MAX_RUNNING    at most this many array tasks at once (sbatch --array=...%K)
  sbatch's own SBATCH_* variables (SBATCH_PARTITION, SBATCH_ACCOUNT, ...) apply as usual.
USAGE
}

batch=false only=
while (($#)); do
    case $1 in
    -h | --help) usage; exit 0 ;;
    --batch) batch=true; shift ;;
    --only) (($# >= 2)) || die "--only needs a list of indices"; only=$2; shift 2 ;;
    --only=*) only=${1#--only=}; shift ;;
    *) break ;;
    esac
done
command -v sbatch >/dev/null || die "sbatch is not on PATH: run this on a Slurm submit host"
phongrt=$(resolve_phongrt)
read -ra sbatch_args <<<"${PHONGRT_SBATCH_ARGS:-}"
if [[ -n ${PHONGRT_CPUS_PER_TASK:-} ]]; then
    sbatch_args+=("--cpus-per-task=$PHONGRT_CPUS_PER_TASK")
fi

# The --array value for indices 0..$1-1, or --only's, with the PHONGRT_MAX_RUNNING limit.
array_spec() {
    local spec=0-$(($1 - 1))
    if [[ -n $only ]]; then
        check_only "$only" "$1"
        spec=$only
    fi
    echo "$spec${PHONGRT_MAX_RUNNING:+%$PHONGRT_MAX_RUNNING}"
}

# sbatch --parsable prints `id` or `id;cluster`.
submit() {
    local id
    id=$(sbatch --parsable "${sbatch_args[@]}" "$@") || die "sbatch refused the job"
    echo "${id%%;*}"
}

submit_frame() {
    (($# >= 3)) || { usage >&2; exit 2; }
    local scene=$1 out=$2 count=$3
    shift 3
    check_scene "$scene"
    check_output "$out"
    check_count "$count"
    scene=$(absolute "$scene") out=$(absolute "$out")
    local parts=$out.parts name
    name=$(basename "$scene" .ron)
    mkdir -p "$parts/logs"
    local spec array merge
    spec=$(array_spec "$count")
    array=$(submit --job-name="phongrt-$name" --array="$spec" \
        --output="$parts/logs/shard-%A_%a.log" \
        "$here/task.sh" shard "$phongrt" "$scene" "$parts" "$count" "$@")
    merge=$(submit --job-name="phongrt-merge-$name" --dependency="afterok:$array" \
        --kill-on-invalid-dep=yes --output="$parts/logs/merge-%j.log" \
        "$here/task.sh" merge "$phongrt" "$out" "$parts" "$count")
    echo "array job $array: shards $spec of $count of $scene, parts in $parts/"
    echo "merge job $merge: writes $out once every shard task has succeeded"
    echo "follow with: squeue -j $array,$merge    logs: $parts/logs/"
    echo "if a shard fails: phongrt merge $parts/part-*-of-$count.exr -o $out names the missing ones;"
    echo "  submit only those again with --only I,J,... and the same arguments"
}

# Writes the batch LIST as absolute `scene<TAB>output` lines to $2, checking every line.
resolve_list() {
    local list=$1 table=$2 base line number=0 scene out fields
    base=$(cd "$(dirname "$list")" && pwd)
    declare -A seen=()
    : >"$table"
    while IFS= read -r line || [[ -n $line ]]; do
        number=$((number + 1))
        line=${line%%#*}
        line=${line%"${line##*[![:space:]]}"}
        line=${line#"${line%%[![:space:]]*}"}
        [[ -n $line ]] || continue
        if [[ $line == *$'\t'* ]]; then
            IFS=$'\t' read -ra fields <<<"$line"
        else
            read -ra fields <<<"$line"
        fi
        ((${#fields[@]} <= 2)) || die "$list:$number: expected SCENE.ron [OUT.png|OUT.exr], got '$line'"
        scene=${fields[0]} out=${fields[1]:-${fields[0]%.ron}.png}
        [[ $scene == /* ]] || scene=$base/$scene
        [[ $out == /* ]] || out=$base/$out
        [[ -f $scene && -r $scene ]] || die "$list:$number: scene file '$scene' does not exist or cannot be read"
        (check_output "$out") 2>/dev/null ||
            die "$list:$number: output '$out' must end in .png or .exr, in a directory that exists"
        [[ -z ${seen[$out]:-} ]] || die "$list:$number: output '$out' is also written by line ${seen[$out]}"
        seen[$out]=$number
        printf '%s\t%s\n' "$scene" "$out" >>"$table"
    done <"$list"
    [[ -s $table ]] || die "$list lists no scenes"
}

submit_batch() {
    (($# >= 1)) || { usage >&2; exit 2; }
    local list=$1
    shift
    [[ -f $list && -r $list ]] || die "scene list '$list' does not exist or cannot be read"
    local jobs
    jobs=$(absolute "$list").slurm
    mkdir -p "$jobs/logs"
    local table=$jobs/scenes.tsv
    resolve_list "$list" "$table.new"
    mv "$table.new" "$table"
    local count spec array
    count=$(wc -l <"$table")
    spec=$(array_spec "$count")
    array=$(submit --job-name="phongrt-batch-$(basename "$list")" --array="$spec" \
        --output="$jobs/logs/scene-%A_%a.log" \
        "$here/task.sh" batch "$phongrt" "$table" "$@")
    echo "array job $array: scenes $spec of the $count in $list (resolved in $table)"
    echo "follow with: squeue -j $array    logs: $jobs/logs/"
}

if $batch; then submit_batch "$@"; else submit_frame "$@"; fi
