#!/usr/bin/env bash
# One task of a phongrt Slurm job, submitted by submit.sh (not meant to be run by hand):
#   task.sh shard PHONGRT SCENE PARTS N [render options...]   one shard of an array
#   task.sh merge PHONGRT OUT PARTS N                         the merge after the array
#   task.sh batch PHONGRT LIST [render options...]            one scene of a batch array
# sbatch copies this script when the job is submitted, so it need not be on a shared
# filesystem; PHONGRT, the scene, its meshes and PARTS must be.
set -euo pipefail

# The CPUs Slurm gave this task, unless the render options choose a thread count.
threads_for() {
    local option
    for option in "$@"; do
        case $option in --threads | --threads=*) return ;; esac
    done
    local cpus=${SLURM_CPUS_PER_TASK:-${SLURM_CPUS_ON_NODE:-}}
    if [[ -n $cpus ]]; then echo "--threads=$cpus"; fi
}

mode=$1
shift
case $mode in
shard)
    phongrt=$1 scene=$2 parts=$3 count=$4
    shift 4
    index=${SLURM_ARRAY_TASK_ID:?task.sh shard runs as a Slurm array task}
    threads=$(threads_for "$@")
    echo "phongrt shard $index/$count of $scene on $(hostname)${threads:+ ($threads)}"
    exec "$phongrt" render "$scene" --shard "$index/$count" \
        -o "$parts/part-$index-of-$count.exr" ${threads:+"$threads"} "$@"
    ;;
merge)
    phongrt=$1 out=$2 parts=$3 count=$4
    files=()
    for ((i = 0; i < count; i++)); do files+=("$parts/part-$i-of-$count.exr"); done
    exec "$phongrt" merge "${files[@]}" -o "$out"
    ;;
batch)
    phongrt=$1 list=$2
    shift 2
    index=${SLURM_ARRAY_TASK_ID:?task.sh batch runs as a Slurm array task}
    line=$(sed -n "$((index + 1))p" "$list")
    [[ -n $line ]] || { echo "task.sh: $list has no scene $index" >&2; exit 2; }
    scene=${line%%$'\t'*} out=${line#*$'\t'}
    threads=$(threads_for "$@")
    echo "phongrt batch scene $index: $scene -> $out on $(hostname)${threads:+ ($threads)}"
    exec "$phongrt" render "$scene" -o "$out" ${threads:+"$threads"} "$@"
    ;;
*)
    echo "task.sh: unknown mode '$mode'" >&2
    exit 2
    ;;
esac
