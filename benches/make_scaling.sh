#!/usr/bin/env bash
# Generates the scaling family: the same view of a smooth torus with 1k, 10k, 100k and 1M
# triangles (scenes/scaling/torus_*.ron, meshes in scenes/scaling/meshes/, not committed), then
# benchmarks each frame with `phongrt bench --uniform`.
#
#   bash benches/make_scaling.sh            # prints one line per size and a Markdown table
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
phongrt=target/release/phongrt
mkdir -p scenes/scaling/meshes
declare -A grid=([1k]="32 16" [10k]="100 50" [100k]="320 160" [1m]="1000 500")
echo "| triangles | BVH build (s) | frame, 2 threads (s) | Mrays/s |"
echo "|---|---|---|---|"
for size in 1k 10k 100k 1m; do
    read -r segments rings <<< "${grid[$size]}"
    mesh="scenes/scaling/meshes/torus_$size.ply"
    [ -f "$mesh" ] || "$phongrt" mesh torus --segments "$segments" --rings "$rings" -o "$mesh" > /dev/null
    json=$("$phongrt" bench "scenes/scaling/torus_$size.ron" --frames 5 --uniform --json)
    python3 - "$json" <<'PY'
import json, sys
r = json.loads(sys.argv[1])
print(f"| {r['primitives'][1]} | {r['bvh_build_seconds']:.4f} | {r['all_threads']['seconds']['median']:.4f} | {r['all_threads']['mrays_per_second']['median']:.2f} |")
PY
done
