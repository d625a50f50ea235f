#!/usr/bin/env python3
"""Evaluate Mitsuba 3's BSDFs (scalar_rgb) at fixed direction pairs and store the values.

The output, crates/quasar/tests/data/mitsuba_bsdf_values.json, is the fixture of the
test crates/quasar/tests/bsdf_vs_mitsuba.rs, which loads each BSDF from the same XML
with Quasar's loader and compares eval (f cos θo) and pdf. Needs `pip install mitsuba`;
not part of CI (the JSON is committed). From the repository root:

    python3 benchmarks/mitsuba_bsdf_values.py
"""

import json
import random
from pathlib import Path

import mitsuba as mi

mi.set_variant("scalar_rgb")

OUT = Path(__file__).resolve().parent.parent / "crates" / "quasar" / "tests" / "data" / "mitsuba_bsdf_values.json"

BSDFS = [
    '<bsdf type="roughconductor"><string name="distribution" value="ggx"/><float name="alpha" value="0.2"/><string name="material" value="Au"/></bsdf>',
    '<bsdf type="roughconductor"><string name="distribution" value="beckmann"/><float name="alpha" value="0.3"/><string name="material" value="Cu"/></bsdf>',
    '<bsdf type="roughconductor"><string name="distribution" value="ggx"/><float name="alpha_u" value="0.1"/><float name="alpha_v" value="0.4"/><rgb name="eta" value="0.2, 0.9, 1.1"/><rgb name="k" value="3.9, 2.4, 2.1"/></bsdf>',
    '<bsdf type="roughconductor"><float name="alpha" value="0.05"/></bsdf>',
    '<bsdf type="roughconductor"><string name="distribution" value="ggx"/><float name="alpha" value="0.3"/><boolean name="sample_visible" value="false"/><string name="material" value="Al"/></bsdf>',
    '<bsdf type="roughdielectric"><string name="distribution" value="ggx"/><float name="alpha" value="0.2"/></bsdf>',
    '<bsdf type="roughdielectric"><string name="distribution" value="beckmann"/><float name="alpha" value="0.4"/><string name="int_ior" value="water"/></bsdf>',
    '<bsdf type="roughdielectric"><string name="distribution" value="ggx"/><float name="alpha_u" value="0.3"/><float name="alpha_v" value="0.1"/><float name="int_ior" value="1.7"/><float name="ext_ior" value="1.1"/></bsdf>',
    '<bsdf type="plastic"><rgb name="diffuse_reflectance" value="0.6, 0.1, 0.1"/></bsdf>',
    '<bsdf type="plastic"><rgb name="diffuse_reflectance" value="0.2, 0.7, 0.3"/><boolean name="nonlinear" value="true"/><float name="int_ior" value="1.9"/><rgb name="specular_reflectance" value="0.5"/></bsdf>',
    '<bsdf type="roughplastic"><rgb name="diffuse_reflectance" value="0.07, 0.09, 0.13"/><float name="int_ior" value="2"/><float name="alpha" value="0.05"/></bsdf>',
    '<bsdf type="roughplastic"><string name="distribution" value="ggx"/><rgb name="diffuse_reflectance" value="0.5, 0.3, 0.8"/><float name="alpha" value="0.3"/><boolean name="nonlinear" value="true"/></bsdf>',
    '<bsdf type="roughplastic"><string name="distribution" value="beckmann"/><rgb name="diffuse_reflectance" value="0.9"/><float name="alpha" value="0.15"/><string name="int_ior" value="water"/></bsdf>',
    '<bsdf type="conductor"><string name="material" value="Ag"/></bsdf>',
]


def direction(rng, lower=False):
    while True:
        x, y, z = (rng.uniform(-1, 1) for _ in range(3))
        r2 = x * x + y * y + z * z
        if 0.01 < r2 <= 1:
            r = r2 ** 0.5
            x, y, z = x / r, y / r, abs(z) / r
            if z > 0.02:
                return [x, y, -z if lower else z]


def main():
    rng = random.Random(7)
    out = []
    for xml in BSDFS:
        bsdf = mi.load_string(f'<scene version="3.0.0"><shape type="sphere">{xml}</shape></scene>').shapes()[0].bsdf()
        ctx = mi.BSDFContext()
        transmissive = "dielectric" in xml
        pairs = []
        for i in range(48):
            wi = direction(rng, lower=transmissive and i % 4 == 3)
            wo = direction(rng, lower=transmissive and i % 2 == 1)
            if "conductor" in xml and "rough" in xml and i % 3 == 0:
                # Near the mirror direction, where glossy lobes peak.
                wo = [-wi[0] + rng.uniform(-0.1, 0.1), -wi[1] + rng.uniform(-0.1, 0.1), wi[2]]
                n = sum(c * c for c in wo) ** 0.5
                wo = [c / n for c in wo]
            si = mi.SurfaceInteraction3f()
            si.wi = mi.Vector3f(wi)
            f = bsdf.eval(ctx, si, mi.Vector3f(wo))
            p = bsdf.pdf(ctx, si, mi.Vector3f(wo))
            g = lambda v: float(f"{v:.8g}")
            pairs.append([[g(c) for c in wi], [g(c) for c in wo], [g(f[0]), g(f[1]), g(f[2])], g(p)])
        out.append({"xml": xml, "pairs": pairs})
    OUT.parent.mkdir(parents=True, exist_ok=True)
    # One line per BSDF: {"xml": ..., "pairs": [[wi, wo, eval rgb, pdf], ...]}.
    lines = ",\n".join(json.dumps(b, separators=(",", ":")) for b in out)
    OUT.write_text(f'{{"mitsuba": "{mi.__version__}", "bsdfs": [\n{lines}\n]}}\n')
    print(f"wrote {OUT} ({len(out)} BSDFs)")


if __name__ == "__main__":
    main()
