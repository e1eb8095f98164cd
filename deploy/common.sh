# Checks shared by deploy/slurm/submit.sh and deploy/parallel/render.sh (sourced, not run).

# Prints "NAME: message" and exits 2, the status phongrt gives bad input.
die() {
    echo "$(basename "$0"): $*" >&2
    exit 2
}

# The absolute form of path $1 (which need not exist yet), for tasks that start elsewhere.
absolute() {
    case $1 in
    /*) echo "$1" ;;
    *) echo "$PWD/$1" ;;
    esac
}

# The phongrt to run: $PHONGRT (a path or a command name), or `phongrt` on PATH, made absolute
# so that tasks on other nodes run the same binary from the shared filesystem.
resolve_phongrt() {
    local name=${PHONGRT:-phongrt} found
    found=$(command -v -- "$name") ||
        die "cannot find phongrt ('$name'): put it on PATH or set PHONGRT=/path/to/phongrt"
    [[ -x $found ]] || die "PHONGRT=$name is not an executable file"
    absolute "$found"
}

# That $1 is a scene file that can be read.
check_scene() {
    [[ -f $1 && -r $1 ]] || die "scene file '$1' does not exist or cannot be read"
}

# That output $1 ends in .png or .exr and its directory exists.
check_output() {
    case ${1,,} in
    *.png | *.exr) ;;
    *) die "output '$1' must end in .png or .exr" ;;
    esac
    [[ -d $(dirname -- "$1") ]] || die "the directory of output '$1' does not exist"
}

# That $1 is a shard count: a whole number from 1.
check_count() {
    [[ $1 =~ ^[0-9]+$ && $1 -ge 1 ]] || die "the number of shards must be a whole number from 1, got '$1'"
}

# That $1 is a comma-separated list of indices below $2 (the --only argument).
check_only() {
    local index
    [[ $1 =~ ^[0-9]+(,[0-9]+)*$ ]] || die "--only takes indices such as 2,5, got '$1'"
    IFS=, read -ra indices <<<"$1"
    for index in "${indices[@]}"; do
        ((10#$index < $2)) || die "--only $1: index $index is not below $2"
    done
}
