#!/usr/bin/env bash
# The default release build on an x86-64 CPU without AVX: run under `qemu-x86_64 -cpu Nehalem`,
# the binary must take its portable path (no illegal instruction) and render scenes/spheres.ron
# and scenes/big_mesh.ron to exactly the EXR and PNG bytes of the native run. Run by .ci/run
# after `cargo test`; installs Debian's qemu-user when it is missing.
#
#   bash tests/portable_cpu.sh
set -euo pipefail
cd "$(dirname "$0")/.."
if [ "$(uname -m)" != x86_64 ]; then
    echo "portable_cpu: not an x86-64 machine, nothing to check"
    exit 0
fi
if ! command -v qemu-x86_64 > /dev/null; then
    apt-get install -y --no-install-recommends qemu-user > /dev/null
fi
cargo build --release --quiet
phongrt=target/release/phongrt
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for scene in spheres big_mesh; do
    "$phongrt" render "scenes/$scene.ron" -o "$work/native.exr" -o "$work/native.png" > /dev/null
    qemu-x86_64 -cpu Nehalem "$phongrt" render "scenes/$scene.ron" \
        -o "$work/nehalem.exr" -o "$work/nehalem.png" > /dev/null
    cmp "$work/native.exr" "$work/nehalem.exr"
    cmp "$work/native.png" "$work/nehalem.png"
    echo "portable_cpu: $scene under qemu-x86_64 -cpu Nehalem is bit-identical to the native run"
done
level=$(qemu-x86_64 -cpu Nehalem "$phongrt" bench scenes/default.ron --frames 1 --json |
    python3 -c 'import json, sys; print(json.load(sys.stdin)["simd"])')
if [ "$level" != portable ]; then
    echo "portable_cpu: under Nehalem the traversal ran at level $level, not portable" >&2
    exit 1
fi
echo "portable_cpu: under Nehalem the traversal takes the portable path"
