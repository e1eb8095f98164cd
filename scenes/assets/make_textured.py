#!/usr/bin/env python3
"""Writes the textured assets of scenes/textured.ron and scenes/bumped.ron, procedurally
(Python's standard library only): a crate (OBJ with per-face texture coordinates and an MTL
whose material has a plank texture and a specular lobe), the same crate with a bump map of its
boards, a floor whose UVs repeat its checker texture four times, a latitude-longitude "globe"
texture for a sphere, and a 16-bit height map of dimples.

    python3 scenes/assets/make_textured.py
"""
import math
import struct
import zlib
from pathlib import Path

SCENES = Path(__file__).resolve().parent.parent


def write_png(path, width, height, pixel):
    """An 8-bit sRGB PNG; pixel(i, j) gives (r, g, b) in 0..255 for column i, row j (0 at top)."""
    rows = b"".join(
        b"\x00" + bytes(c for i in range(width) for c in pixel(i, j)) for j in range(height)
    )

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(rows, 9)) + chunk(b"IEND", b""))


def write_png16(path, width, height, value):
    """A 16-bit gray PNG (a height map); value(i, j) in [0, 1]."""
    rows = b"".join(
        b"\x00" + b"".join(struct.pack(">H", round(65535 * value(i, j))) for i in range(width))
        for j in range(height)
    )

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    header = struct.pack(">IIBBBBB", width, height, 16, 0, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(rows, 9)) + chunk(b"IEND", b""))


def plank_heights(i, j):
    """Boards 1 high with rounded edges down to the seams between them."""
    y = (j % 16 + 0.5) / 16
    return math.sin(math.pi * y) ** 0.5


def dimples(i, j, width=256, height=128):
    """A grid of round dimples, 24 around and 12 from pole to pole."""
    x = (i + 0.5) / width * 24 % 1 - 0.5
    y = (j + 0.5) / height * 12 % 1 - 0.5
    r = math.hypot(x, y)
    return 1.0 - max(0.0, 1.0 - (r / 0.35) ** 2) ** 2


def planks(i, j):
    """Horizontal boards with a dark seam between them and a grain that waves along each."""
    board, y = divmod(j, 16)
    grain = 0.5 + 0.5 * math.sin(0.35 * i + 3.0 * math.sin(0.05 * i + board) + 1.7 * board)
    shade = 0.55 + 0.25 * grain + 0.08 * ((board * 37) % 5) / 4
    if y == 0:
        shade *= 0.35
    return (int(220 * shade), int(150 * shade), int(80 * shade))


def checker(i, j):
    return (200, 200, 190) if (i // 16 + j // 16) % 2 == 0 else (60, 70, 90)


def globe(i, j, width=128, height=64):
    """Blue seas, green blobs of land, white polar caps."""
    lon = 2 * math.pi * (i + 0.5) / width
    lat = math.pi * (0.5 - (j + 0.5) / height)
    if abs(lat) > 1.25:
        return (235, 240, 245)
    land = math.sin(3 * lon) * math.cos(2 * lat) + 0.6 * math.sin(5 * lon + 2 * lat)
    return (70, 150, 60) if land > 0.55 else (30, 70, 160)


def crate_obj():
    """A unit cube centered at the origin, each face with the whole texture."""
    corners = [(x, y, z) for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)]
    index = {c: k + 1 for k, c in enumerate(corners)}
    lines = ["# A crate: a unit cube, every face with the whole plank texture", "mtllib crate.mtl"]
    lines += ["v %g %g %g" % c for c in corners]
    lines += ["vt 0 0", "vt 1 0", "vt 1 1", "vt 0 1"]
    lines.append("usemtl planks")
    for axis in range(3):
        for sign in (-0.5, 0.5):
            # Four corners of the face, counter-clockwise seen from outside.
            u, v = [a for a in range(3) if a != axis]
            quad = []
            for su, sv in ((-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)):
                c = [0.0, 0.0, 0.0]
                c[axis], c[u], c[v] = sign, su, sv
                quad.append(index[tuple(c)])
            if (sign > 0) != (axis == 1):
                quad.reverse()
            lines.append("f " + " ".join("%d/%d" % (q, t + 1) for t, q in enumerate(quad)))
    return "\n".join(lines) + "\n"


CRATE_MTL = """# The crate's material: Phong coefficients and a plank texture
newmtl planks
Ka 0 0 0
Kd 0.8 0.8 0.8
Ks 0.25 0.25 0.25
Ns 30
map_Kd ../textures/planks.png
"""

BUMPED_MTL = CRATE_MTL.replace("plank texture", "plank texture and bump map") + "bump -bm 0.02 ../textures/plank_heights.png\n"

FLOOR_OBJ = """# A 10 x 10 floor whose texture coordinates repeat the checker four times
v -5 0 -5
v 5 0 -5
v 5 0 5
v -5 0 5
vt 0 4
vt 4 4
vt 4 0
vt 0 0
f 1/1 4/4 3/3
f 1/1 3/3 2/2
"""


def main():
    (SCENES / "textures").mkdir(exist_ok=True)
    write_png(SCENES / "textures" / "planks.png", 128, 128, planks)
    write_png(SCENES / "textures" / "checker.png", 64, 64, checker)
    write_png(SCENES / "textures" / "globe.png", 128, 64, globe)
    (SCENES / "meshes" / "crate.obj").write_text(crate_obj())
    (SCENES / "meshes" / "crate.mtl").write_text(CRATE_MTL)
    write_png16(SCENES / "textures" / "plank_heights.png", 128, 128, plank_heights)
    write_png16(SCENES / "textures" / "dimples.png", 256, 128, dimples)
    (SCENES / "meshes" / "bumped_crate.obj").write_text(crate_obj().replace("crate.mtl", "bumped_crate.mtl"))
    (SCENES / "meshes" / "bumped_crate.mtl").write_text(BUMPED_MTL)
    (SCENES / "meshes" / "textured_floor.obj").write_text(FLOOR_OBJ)


if __name__ == "__main__":
    main()
