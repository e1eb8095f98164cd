#!/usr/bin/env bash
# Regenerates every gallery image in renders/ with the release build: one PNG per scene in
# scenes/ and scenes/hard/ (the terminator scene before and after Hanika's fix), the shader's
# equation-drawn sphere, and the comparison pictures of `meshes` and `textured` against their
# Mitsuba references.
# tests/gallery.rs fails when a committed image is not what these commands render now.
#
#   bash renders/regenerate.sh
#
# renders/reference/ (Mitsuba references: reference/make_references.sh) and renders/report/
# (speed against error: phongrt report --mitsuba) are measurements and are not remade here.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
phongrt=target/release/phongrt
for scene in scenes/*.ron; do
    "$phongrt" render "$scene" -o "renders/$(basename "$scene" .ron).png"
done
for scene in scenes/hard/*.ron; do
    name=$(basename "$scene" .ron)
    if [ "$name" = terminator ]; then
        "$phongrt" render "$scene" --no-terminator-fix -o renders/hard/terminator_before.png
        "$phongrt" render "$scene" -o renders/hard/terminator_after.png
    else
        "$phongrt" render "$scene" -o "renders/hard/$name.png"
    fi
done
"$phongrt" sphere -o renders/sphere.png
mkdir -p target/gallery
"$phongrt" render scenes/meshes.ron -o target/gallery/meshes.exr
"$phongrt" compare target/gallery/meshes.exr renders/reference/meshes.exr \
    --side-by-side renders/comparison/meshes.png
"$phongrt" render scenes/textured.ron -o target/gallery/textured.exr
"$phongrt" compare target/gallery/textured.exr renders/reference/textured.exr \
    --side-by-side renders/comparison/textured.png
