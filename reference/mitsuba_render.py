#!/usr/bin/env python3
"""Render a scene exported by `phongrt export-mitsuba` with Mitsuba 3, one light at a time.

Mitsuba's `direct` integrator picks one emitter at random per sample, which adds noise when a
scene has several lights; light is linear, so this script renders each emitter alone and sums the
images. It registers the `phongrt` BSDF, the Phong lobe phongrt shades with:

    eval = (kd * cos(theta_o) + ks * max(reflect(wi) . wo, 0)^exponent) / pi

zero unless both directions are above the surface (wi: towards the camera, wo: towards the light,
both in the local shading frame). Written with dr.select rather than dr.maximum, which fails to
compile on LLVM 15.

    python3 reference/mitsuba_render.py DIR/scene.xml OUT.exr --spp 1024 [--seed 0] [--seeds 2]
    python3 reference/mitsuba_render.py DIR/scene.xml --time --spp 64 [--repeat 5] [--min-seconds 0.5]

Needs `pip install mitsuba` and a libLLVM for the llvm_ad_rgb variant (Debian: libllvm19, then
DRJIT_LIBLLVM_PATH=/usr/lib/x86_64-linux-gnu/libLLVM-19.so; set automatically when present).
"""

import argparse
import json
import os
import sys
import tempfile
import time
import xml.etree.ElementTree as ET

LLVM = "/usr/lib/x86_64-linux-gnu/libLLVM-19.so"
if "DRJIT_LIBLLVM_PATH" not in os.environ and os.path.exists(LLVM):
    os.environ["DRJIT_LIBLLVM_PATH"] = LLVM

import drjit as dr  # noqa: E402
import mitsuba as mi  # noqa: E402


def set_variant(name):
    mi.set_variant(name)

    class PhongBSDF(mi.BSDF):
        """phongrt's Phong lobe as a Mitsuba BSDF (eval only matters: emitter sampling)."""

        def __init__(self, props):
            mi.BSDF.__init__(self, props)
            # A color, or a texture (a bitmap) evaluated at the hit's uv.
            self.kd = self._color(props["kd"])
            self.ks = self._color(props["ks"])
            self.exponent = mi.Float(props["exponent"])
            # Anisotropic Phong: exponent along the shading frame's s (dp/du), exponent_v along t.
            self.exponent_v = mi.Float(props["exponent_v"]) if "exponent_v" in props else self.exponent
            self.m_flags = mi.BSDFFlags.GlossyReflection | mi.BSDFFlags.FrontSide
            self.m_components = [self.m_flags]

        @staticmethod
        def _color(value):
            return value if isinstance(value, mi.Texture) else mi.Color3f(value)

        def _at(self, color, si):
            return color.eval(si) if isinstance(color, mi.Texture) else color

        def _value(self, si, wo):
            cos_i = mi.Frame3f.cos_theta(si.wi)
            cos_o = mi.Frame3f.cos_theta(wo)
            r_dot_v = dr.dot(mi.reflect(wo), si.wi)
            r_dot_v = dr.select(r_dot_v > 0, r_dot_v, 0.0)
            half = si.wi + wo
            across = half.x * half.x + half.y * half.y
            p = dr.select(
                across > 0,
                (self.exponent * half.x * half.x + self.exponent_v * half.y * half.y) / dr.maximum(across, 1e-30),
                0.5 * (self.exponent + self.exponent_v),
            )
            p = dr.select(self.exponent == self.exponent_v, self.exponent, p)
            spec = dr.power(r_dot_v, p)
            value = (self._at(self.kd, si) * cos_o + self._at(self.ks, si) * spec) * dr.inv_pi
            return dr.select((cos_i > 0) & (cos_o > 0), value, 0.0)

        def sample(self, ctx, si, sample1, sample2, active):
            wo = mi.warp.square_to_cosine_hemisphere(sample2)
            bs = mi.BSDFSample3f()
            bs.wo = wo
            bs.pdf = mi.warp.square_to_cosine_hemisphere_pdf(wo)
            bs.eta = 1.0
            bs.sampled_type = mi.UInt32(+mi.BSDFFlags.GlossyReflection)
            bs.sampled_component = 0
            pdf = dr.select(bs.pdf > 0, bs.pdf, 1.0)
            return (bs, self._value(si, wo) / pdf)

        def eval(self, ctx, si, wo, active):
            return self._value(si, wo)

        def pdf(self, ctx, si, wo, active):
            return mi.warp.square_to_cosine_hemisphere_pdf(wo)

        def eval_pdf(self, ctx, si, wo, active):
            return self.eval(ctx, si, wo, active), self.pdf(ctx, si, wo, active)

        def traverse(self, callback):
            pass

        def to_string(self):
            return "PhongBSDF[]"

    mi.register_bsdf("phongrt", lambda props: PhongBSDF(props))


def single_light_scenes(xml_path):
    """One temporary XML per emitter, each with all other emitters removed (same folder, so
    relative mesh paths still resolve)."""
    tree = ET.parse(xml_path)
    root = tree.getroot()
    emitters = [e for e in root if e.tag == "emitter"]
    folder = os.path.dirname(os.path.abspath(xml_path))
    paths = []
    for i in range(len(emitters)):
        for e in emitters:
            if e in list(root):
                root.remove(e)
        root.append(emitters[i])
        fd, path = tempfile.mkstemp(suffix=f".light{i}.xml", dir=folder)
        os.close(fd)
        tree.write(path)
        paths.append(path)
    return paths


def load_scenes(xml_path):
    paths = single_light_scenes(xml_path)
    try:
        return [mi.load_file(p) for p in paths]
    finally:
        for p in paths:
            os.remove(p)


def render_sum(scenes, spp, seed):
    total = None
    for k, scene in enumerate(scenes):
        img = mi.render(scene, spp=spp, seed=seed * 1000 + k)
        total = img if total is None else total + img
    dr.eval(total)
    dr.sync_thread()
    return total


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("xml")
    p.add_argument("output", nargs="?")
    p.add_argument("--spp", type=int, default=1024)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--seeds", type=int, default=1,
                   help="render this many independent seeds, report the relMSE between the first "
                        "two, and write their mean")
    p.add_argument("--variant", default="llvm_ad_rgb")
    p.add_argument("--time", action="store_true", help="time renders after a warm-up; print JSON")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--min-seconds", type=float, default=0.0,
                   help="with --time: more runs while they add up to less than this")
    p.add_argument("--max-repeat", type=int, default=50,
                   help="with --time: at most this many runs for --min-seconds")
    args = p.parse_args()
    set_variant(args.variant)
    scenes = load_scenes(args.xml)
    if args.time:
        render_sum(scenes, args.spp, seed=99)  # warm-up: JIT compilation is not counted
        times = []
        image = None
        r = 0
        while r < max(1, args.repeat) or (r < args.max_repeat and sum(times) < args.min_seconds):
            start = time.perf_counter()
            image = render_sum(scenes, args.spp, seed=100 + r)
            times.append(time.perf_counter() - start)
            r += 1
        if args.output:
            mi.Bitmap(image).write(args.output)
        times.sort()
        print(json.dumps({"spp": args.spp, "lights": len(scenes), "seconds": times,
                          "median_seconds": times[len(times) // 2], "variant": args.variant,
                          "mitsuba": mi.__version__}))
        return
    if not args.output:
        sys.exit("an output .exr is needed unless --time is given")
    start = time.perf_counter()
    images = [render_sum(scenes, args.spp, args.seed + k) for k in range(max(1, args.seeds))]
    seconds = time.perf_counter() - start
    report = {"output": args.output, "spp_per_seed": args.spp, "seeds": len(images),
              "first_seed": args.seed, "lights": len(scenes), "variant": args.variant,
              "mitsuba": mi.__version__, "seconds": round(seconds, 2)}
    if len(images) >= 2:
        a, b = images[0], images[1]
        rel = dr.mean(dr.square(a - b) / (dr.square(b) + 0.01), axis=None)
        report["rel_mse_between_seeds"] = float(rel.array[0])
    mean = images[0]
    for extra in images[1:]:
        mean = mean + extra
    mean = mean / len(images)
    mi.Bitmap(mean).write(args.output)
    print(json.dumps(report))


if __name__ == "__main__":
    main()
