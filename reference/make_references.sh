#!/usr/bin/env bash
# Regenerate the Mitsuba 3 references in renders/reference/ for every scene in scenes/ that
# Mitsuba can express (the others are refused by `phongrt export-mitsuba`, with the reason).
#
#   pip install mitsuba            # once; plus Debian's libllvm19 for the llvm_ad_rgb variant
#   bash reference/make_references.sh [SPP_PER_SEED [SCENE_NAME...]]   # default 4096, all scenes
#
# Each reference is the mean of two independent seeds; the relMSE between the two seeds is
# recorded beside it (it must be below 1e-5) with the sample count and Mitsuba version.
set -euo pipefail
cd "$(dirname "$0")/.."
spp="${1:-4096}"
cargo build --release --quiet
phongrt=target/release/phongrt
out=renders/reference
work=target/mitsuba
mkdir -p "$out" "$work"
shift || true
if [ $# -gt 0 ]; then
    scenes=(); for n in "$@"; do scenes+=("scenes/$n.ron"); done
else
    scenes=(scenes/*.ron)
fi
for scene in "${scenes[@]}"; do
    name=$(basename "$scene" .ron)
    if ! "$phongrt" export-mitsuba "$scene" -o "$work/$name" > /dev/null 2> "$work/$name.refused"; then
        echo "skip $name: $(cat "$work/$name.refused")"
        rm -f "$out/$name.exr" "$out/$name.json"
        continue
    fi
    python3 reference/mitsuba_render.py "$work/$name/scene.xml" "$out/$name.exr" \
        --spp "$spp" --seeds 2 > "$out/$name.json"
    echo "$name: $(cat "$out/$name.json")"
done
