#!/usr/bin/env python3
"""Cross-check Quasar's images against Mitsuba 3 (`scalar_rgb`) on the same scene files.

Needs `pip install mitsuba numpy`; not part of CI. From the repository root:

    cargo build --release
    python3 benchmarks/vs_mitsuba.py                      # all scenes, Quasar at 256 spp
    python3 benchmarks/vs_mitsuba.py --scenes cornell-box --spp 1024 --json
    python3 benchmarks/vs_mitsuba.py --refs-only          # only render/cache the references
    python3 benchmarks/vs_mitsuba.py --self-test          # low-spp Mitsuba in place of Quasar
    python3 benchmarks/vs_mitsuba.py --unit-test          # the comparison on synthetic data
    python3 benchmarks/vs_mitsuba.py --check-cornell      # scenes/cornell-box.xml == mi.cornell_box()
    python3 benchmarks/vs_mitsuba.py --time-to-error --scenes cornell-box --spp 64

Time to equal error (--time-to-error). Quasar and Mitsuba 3 (scalar_rgb and
llvm_ad_rgb) render the same scene file at the same spp, interleaved over
--tte-rounds rounds with different seeds. Reported per renderer: scene loading
(Quasar: wall time minus the render time it reports, i.e. process start, loading
and EXR writing), JIT compilation (llvm: code generation + LLVM time of a first,
untimed render, from Dr.Jit's kernel history; the timed renders reuse the
kernels), render time (best of the rounds), relMSE = mean((x - ref)^2 /
(ref^2 + 0.01)) against the cached reference (mean over the rounds), and
time x relMSE; also the relMSE of 32x32-pixel block means, which a pixel filter's
correlation between pixels does not lower. Since relMSE ~ 1/spp, time x relMSE does not depend on spp; its
ratio Quasar / Mitsuba is the ratio of the times to reach equal error (lower is
better for Quasar). Mitsuba splats samples into neighbouring pixels, which lowers
its per-pixel variance (by about the ref_inflation factor, ~3 for the gaussian
filter) without lowering that of block means; Quasar splats too by default
(--filter-mode importance keeps its pixels independent). Hence the two relMSEs.
Quasar's next-event estimation differs from Mitsuba's by default in six unbiased
ways (a constant environment left to BSDF sampling, delta lights taken at every
vertex, every light sampled at each vertex in scenes of few lights, environment
maps MIS-compensated and, at reflecting surfaces, sampled times the cosine to the
normal, shadow rays through thin dielectric sheets); --quasar-args "--light-sampler
uniform --delta-lights choose --light-samples one --mis-compensation off
--sheet-shadows off" times Mitsuba's estimator instead (without MIS compensation
the cosine tables are off too). JIT s is ~0 when Dr.Jit's
on-disk kernel cache (~/.drjit) already holds the kernels ("disk cache").

References. For each scene a high-spp Mitsuba render is made once and cached in
benchmarks/refs/ (git-ignored) as NAME.exr (the mean) plus NAME.part{k}.exr, K
independent renders of spp/K samples each with seeds 1000+k, and NAME.json (spp,
seeds, seconds, Mitsuba version, the scene file's sha256). A cache whose scene
file or Mitsuba version changed is rendered again; --force-refs always does.

Test image. `quasar render SCENE --spp N --seed S --aov variance -o OUT.exr`:
channels R, G, B and variance.R/G/B, the estimated variance of each pixel's mean.

Comparison, per 32x32-pixel block (partial blocks at the right/bottom edges count
too) and per channel:
  diff = block mean of the test image - block mean of the reference
  SE^2 = SE_test^2 + SE_ref^2
    SE_test^2 = sum over the block of variance.C / npix^2  (exact where Quasar's
                pixels are independent, --filter-mode importance; with the
                default splatting neighbouring pixels are correlated and this
                underestimates the block's variance somewhat; the misses at the
                Cornell box's light seen before round 6 were a real difference,
                Mitsuba's discretized splat filter, which Quasar now uses too:
                see docs/crosscheck.md)
    SE_ref^2  = estimated from the K reference parts. Mitsuba splats each sample
                into neighbouring pixels (tent, gaussian filters), so its pixels are
                positively correlated and sum(pixel variance)/npix^2 underestimates
                the variance of a block mean. We therefore take
                  A = sum_i s_i^2 / K / npix^2   (s_i^2: sample variance over the K
                                                  parts of pixel i; independent-pixel
                                                  estimate, many degrees of freedom)
                  B = var_k(block mean of part k) / K   (direct, K-1 dof, noisy)
                  r = max(1, mean of B / A over all block-channels with A > 0)
                  SE_ref^2 = r * A
                r is the variance inflation of the filter's pixel correlation, one
                number per image (A is precise, B unbiased, so the mean of B/A is a
                fair estimate; a variance-weighted pool would be dominated by the few
                blocks on the light's edge). Measured with Mitsuba 3.9.1: about 1 for
                the box filter, 2-2.3 for tent, 2.8-3.1 for the default gaussian. It is
                printed with --verbose and stored in the JSON as ref_inflation (and
                the unclamped estimate as ref_inflation_raw: 0.85-1.0 for the box
                filter, where 1 is the truth; B and A come from the same samples).
  A block-channel passes if |diff| <= max(0.02 |ref block mean|, 4 SE); a block
  passes if its three channels pass. A scene passes if at most one block in fifty
  misses (misses * 50 <= blocks) and the whole-image mean (all pixels and
  channels) is within 0.5 % of the reference's.

Exit status: 0 all scenes pass, 1 a scene fails or Quasar fails, 2 bad usage.
"""

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
SHARED = REPO.parent / "shared"
REFS = REPO / "benchmarks" / "refs"
BLOCK = 32
REL_TOL = 0.02      # block tolerance floor, relative to the reference block mean
Z_TOL = 4.0         # block tolerance in standard errors
MEAN_TOL = 0.005    # whole-image mean, relative
MISS_RATE = 50      # at most one block in MISS_RATE may miss
REF_SEED = 1000     # reference part k uses seed REF_SEED + k
SELF_TEST_SEED = 2000

# name: (scene file, default reference spp). The spp were chosen so that each
# reference takes under ~10 minutes on 2 shared cores (Mitsuba 3.9.1 scalar_rgb).
SCENES = {
    "cornell-box": (REPO / "scenes" / "cornell-box.xml", 6144),
    "bunny-box": (REPO / "scenes" / "bunny-box.xml", 4096),
    "spot-sky": (REPO / "scenes" / "spot-sky.xml", 16384),
    "cbox-spheres": (SHARED / "scenes" / "cbox-spheres" / "scene.xml", 4096),
    "veach-mis": (SHARED / "scenes" / "veach-mis" / "scene.xml", 4096),
    "materials": (REPO / "scenes" / "materials.xml", 4096),
    # envmap (rotated, EXR), spot, directional, bitmap/checkerboard textures, spectra, cube/disk/sphere uvs
    "lights-textures": (REPO / "scenes" / "lights-textures.xml", 2048),
    # the Radiance HDR envmap reader and the envmap's orientation
    "envmap-hdr": (REPO / "scenes" / "envmap-hdr.xml", 2048),
    # matpreview with its plastic replaced by diffuse (serialized meshes, envmap, checkerboard)
    "matpreview-diffuse": (REPO / "scenes" / "matpreview-diffuse.xml", 1024),
    # the real scene: needs the plastic BSDF
    "matpreview": (SHARED / "scenes" / "matpreview" / "scene.xml", 1024),
}


def log(msg):
    print(msg, file=sys.stderr, flush=True)


_mi = None


def mitsuba():
    """Import Mitsuba on first use, in the scalar_rgb variant (EXR I/O uses mi.Bitmap too)."""
    global _mi
    if _mi is None:
        import mitsuba as mi
        mi.set_variant("scalar_rgb")
        _mi = mi
    return _mi


# ----------------------------------------------------------------------------- EXR I/O

def read_exr(path):
    """Returns (rgb (H,W,3) float64, variance (H,W,3) float64 or None), channels by name."""
    mi = mitsuba()
    bmp = mi.Bitmap(str(path))
    names = [bmp.struct_()[i].name for i in range(bmp.channel_count())]
    arr = np.array(bmp, dtype=np.float64, copy=True)
    if arr.ndim == 2:
        arr = arr[..., None]
    chan = {n: arr[..., i] for i, n in enumerate(names)}
    missing = [c for c in "RGB" if c not in chan]
    if missing:
        raise ValueError(f"{path}: no channel(s) {missing}; has {names}")
    rgb = np.stack([chan[c] for c in "RGB"], -1)
    var = None
    if all(f"variance.{c}" in chan for c in "RGB"):
        var = np.stack([chan[f"variance.{c}"] for c in "RGB"], -1)
    return rgb, var


def write_exr(path, rgb, var=None):
    mi = mitsuba()
    if var is None:
        mi.Bitmap(np.ascontiguousarray(rgb, dtype=np.float32)).write(str(path))
    else:
        a = np.concatenate([rgb, var], -1).astype(np.float32)
        names = ["R", "G", "B", "variance.R", "variance.G", "variance.B"]
        mi.Bitmap(np.ascontiguousarray(a), channel_names=names).write(str(path))


# ----------------------------------------------------------------------------- statistics

def block_sums(x, block=BLOCK):
    """(H,W,C) -> (by,bx,C) sums over block x block tiles; the last row/column of tiles may be partial."""
    h, w = x.shape[:2]
    s = np.add.reduceat(x, np.arange(0, h, block), axis=0)
    return np.add.reduceat(s, np.arange(0, w, block), axis=1)


def block_npix(shape, block=BLOCK):
    return block_sums(np.ones(shape[:2] + (1,)), block)  # (by,bx,1)


def block_means(x, block=BLOCK):
    return block_sums(x, block) / block_npix(x.shape, block)


def estimate_from_variance(img, var, block=BLOCK):
    """Image with a per-pixel variance-of-the-mean layer (independent pixels)."""
    n = block_npix(img.shape, block)
    return {"image": img, "block_mean": block_means(img, block),
            "block_var": block_sums(var, block) / n ** 2, "inflation": None}


def estimate_from_parts(parts, block=BLOCK):
    """K >= 2 independent renders of equal spp (K,H,W,C): their mean and the variance
    of its block means, corrected for pixel correlation by one inflation factor (module doc)."""
    parts = np.asarray(parts, dtype=np.float64)
    k = parts.shape[0]
    if k < 2:
        raise ValueError("need at least two independent renders to estimate the variance")
    mean = parts.mean(0)
    n = block_npix(mean.shape, block)
    a = block_sums(parts.var(0, ddof=1), block) / k / n ** 2
    bm = np.stack([block_means(p, block) for p in parts])
    b = bm.var(0, ddof=1) / k
    valid = a > 0  # blocks that see only a constant (the sky) have no variance at all
    r_raw = float(np.mean(b[valid] / a[valid])) if valid.any() else 1.0
    r = max(1.0, r_raw)
    return {"image": mean, "block_mean": bm.mean(0), "block_var": r * a, "inflation": r,
            "inflation_raw": r_raw}


def compare(test, ref, block=BLOCK):
    """test, ref: dicts from estimate_from_*. Returns the verdict and its numbers."""
    if test["image"].shape != ref["image"].shape:
        return {"passed": False, "error": f"image size {test['image'].shape[1::-1]} != reference "
                                         f"{ref['image'].shape[1::-1]}"}
    tb, rb = test["block_mean"], ref["block_mean"]
    diff = tb - rb
    se = np.sqrt(test["block_var"] + ref["block_var"])
    tol = np.maximum(REL_TOL * np.abs(rb), Z_TOL * se)
    ok = np.abs(diff) <= tol
    block_ok = ok.all(-1)
    nblocks = int(block_ok.size)
    misses = int((~block_ok).sum())
    with np.errstate(divide="ignore", invalid="ignore"):
        # "worst SE" floors the SE at 1e-5 |ref|, the float32 rounding level, so that
        # blocks of pure sky (zero variance) show rounding differences as large but finite
        se_floor = np.maximum(se, 1e-5 * np.abs(rb))
        z = np.where(se_floor > 0, np.abs(diff) / se_floor, np.where(diff == 0, 0.0, np.inf))
        pct = np.where(np.abs(rb) > 0, 100 * np.abs(diff) / np.abs(rb),
                       np.where(diff == 0, 0.0, np.inf))
    iz = np.unravel_index(int(np.argmax(z)), z.shape)
    ip = np.unravel_index(int(np.argmax(pct)), pct.shape)
    tmean, rmean = float(test["image"].mean()), float(ref["image"].mean())
    mean_rel = (tmean - rmean) / rmean if rmean != 0 else (0.0 if tmean == 0 else float("inf"))
    # standard error of the whole-image mean (blocks are independent; weights npix/N)
    n = block_npix(test["image"].shape, block)
    w = n / n.sum() / 3
    mean_se = float(np.sqrt((w ** 2 * (test["block_var"] + ref["block_var"])).sum()))
    blocks_missed = [{"bx": int(x), "by": int(y)} for y, x in zip(*np.nonzero(~block_ok))]
    passed = misses * MISS_RATE <= nblocks and abs(mean_rel) <= MEAN_TOL
    return {
        "passed": bool(passed),
        "blocks": nblocks,
        "misses": misses,
        "misses_allowed": nblocks // MISS_RATE,
        "missed_blocks": blocks_missed,
        "worst_se": float(z[iz]), "worst_se_at": {"by": int(iz[0]), "bx": int(iz[1]), "c": "RGB"[iz[2]]},
        "worst_pct": float(pct[ip]), "worst_pct_at": {"by": int(ip[0]), "bx": int(ip[1]), "c": "RGB"[ip[2]]},
        "median_block_rel_se_pct": float(np.median(100 * se / np.maximum(np.abs(rb), 1e-12))),
        "mean_test": tmean, "mean_ref": rmean, "mean_rel_diff": float(mean_rel),
        "mean_rel_se": float(mean_se / abs(rmean)) if rmean else None,
        "ref_inflation": ref.get("inflation"), "ref_inflation_raw": ref.get("inflation_raw"),
        "test_inflation": test.get("inflation"),
    }


# ----------------------------------------------------------------------------- Mitsuba renders

_scene_cache = {}


def render_mitsuba(scene_path, spp, seed):
    mi = mitsuba()
    key = str(scene_path)
    if key not in _scene_cache:
        _scene_cache[key] = mi.load_file(key)
    img = np.array(mi.render(_scene_cache[key], seed=seed, spp=spp), dtype=np.float64)
    return img[..., :3]


def render_parts(scene_path, spp, parts, seed0, what):
    if spp % parts:
        raise SystemExit(f"spp {spp} is not a multiple of the number of parts {parts}")
    out, t0, c0 = [], time.perf_counter(), time.process_time()
    for k in range(parts):
        log(f"  {what}: part {k + 1}/{parts}, {spp // parts} spp, seed {seed0 + k}")
        out.append(render_mitsuba(scene_path, spp // parts, seed0 + k))
    render_parts.cpu_seconds = time.process_time() - c0  # all threads; load-independent
    return np.stack(out), time.perf_counter() - t0


def sha256(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def reference(name, scene_path, spp, spp_explicit, parts, refs_dir, force):
    """Render or reuse the cached reference; returns (estimate, metadata)."""
    mi = mitsuba()
    meta_path = refs_dir / f"{name}.json"
    part_paths = [refs_dir / f"{name}.part{k}.exr" for k in range(parts)]
    want = {"scene": str(scene_path), "scene_sha256": sha256(scene_path),
            "mitsuba": mi.__version__, "variant": "scalar_rgb"}
    if not force and meta_path.exists():
        meta = json.loads(meta_path.read_text())
        same = all(meta.get(k) == v for k, v in want.items() if k != "scene")
        if same and (not spp_explicit or meta.get("spp") == spp) and len(meta.get("seeds", [])) >= 2:
            paths = [refs_dir / p for p in meta["part_files"]]
            if all(p.exists() for p in paths):
                log(f"{name}: cached reference, {meta['spp']} spp ({meta['seconds']:.0f} s to render)")
                return estimate_from_parts([read_exr(p)[0] for p in paths]), meta
        log(f"{name}: cached reference is stale or differs; rendering again")
    refs_dir.mkdir(parents=True, exist_ok=True)
    log(f"{name}: rendering the Mitsuba reference, {spp} spp in {parts} parts")
    p, secs = render_parts(scene_path, spp, parts, REF_SEED, name)
    for arr, path in zip(p, part_paths):
        write_exr(path, arr)
    write_exr(refs_dir / f"{name}.exr", p.mean(0))
    meta = dict(want, spp=spp, parts=parts, spp_per_part=spp // parts,
                seeds=[REF_SEED + k for k in range(parts)],
                part_files=[q.name for q in part_paths], mean_file=f"{name}.exr",
                seconds=round(secs, 1), cpu_seconds=round(render_parts.cpu_seconds, 1),
                threads=os.cpu_count(),
                date=time.strftime("%Y-%m-%d %H:%M:%S"))
    meta_path.write_text(json.dumps(meta, indent=2) + "\n")
    log(f"{name}: reference done in {secs:.0f} s")
    return estimate_from_parts(p), meta


# ----------------------------------------------------------------------------- Quasar

def run_quasar(quasar, scene_path, spp, seed, out_path, extra):
    cmd = [str(quasar), "render", str(scene_path), "--spp", str(spp), "--seed", str(seed),
           "--aov", "variance", "-o", str(out_path)] + extra
    log("  $ " + " ".join(cmd))
    t0 = time.perf_counter()
    res = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    secs = time.perf_counter() - t0
    if res.returncode != 0:
        raise RuntimeError(f"quasar exited with {res.returncode}: {res.stderr.strip()[-2000:]}")
    rgb, var = read_exr(out_path)
    if var is None:
        raise RuntimeError(f"{out_path} has no variance.R/G/B layer (was --aov variance ignored?)")
    return estimate_from_variance(rgb, var), secs


# ----------------------------------------------------------------------------- time to equal error

RELMSE_EPS = 1e-2   # relMSE = mean over pixels and channels of (x - ref)^2 / (ref^2 + RELMSE_EPS)
TTE_SEED = 3000     # round r renders with seed TTE_SEED + r (Mitsuba) and --seed + r (Quasar)
TTE_WARMUP_SEED = 2999
TTE_VARIANTS = ("scalar_rgb", "llvm_ad_rgb")


TTE_BLOCK = BLOCK   # the second relMSE is of TTE_BLOCK x TTE_BLOCK block means (as ref_inflation)


def rel_mse(img, ref, eps=RELMSE_EPS):
    """Relative MSE of img against ref, both (H,W,3)."""
    return float(np.mean((img - ref) ** 2 / (ref ** 2 + eps)))


def rel_mse_blocks(img, ref, block=TTE_BLOCK, eps=RELMSE_EPS):
    """relMSE of block means: insensitive to how a pixel filter correlates pixels."""
    return rel_mse(block_means(img, block), block_means(ref, block), eps)


def reference_floor(meta, refs_dir, ref_img, eps=RELMSE_EPS):
    """The reference's own contribution to a relMSE measured against it: the variance of
    its mean per pixel (from its K parts) over ref^2 + eps. Small against the test's relMSE
    when the reference has many more samples; it is printed so that one can check."""
    parts = np.stack([read_exr(refs_dir / f)[0] for f in meta["part_files"]])
    var_mean = parts.var(0, ddof=1) / parts.shape[0]
    return float(np.mean(var_mean / (ref_img ** 2 + eps)))


def tte_mitsuba_load(variant, scene_path):
    """Loads the scene in `variant`; for a JIT variant also renders once (seed
    TTE_WARMUP_SEED) so that the timed renders find their kernels compiled. Returns a dict
    with the scene, load_s and, for JIT variants, jit_s (code generation + LLVM compilation
    of the first render, from Dr.Jit's kernel history) and first_render_s (its wall time)."""
    mi = mitsuba()
    import drjit as dr
    mi.set_variant(variant)
    t0 = time.perf_counter()
    scene = mi.load_file(str(scene_path))
    out = {"variant": variant, "scene": scene, "load_s": time.perf_counter() - t0,
           "jit_s": None, "first_render_s": None, "disk_cache_hits": None}
    return out


def tte_mitsuba_render(m, spp, seed):
    """One timed Mitsuba render (wall time, including the copy to numpy that waits for it)."""
    mi = mitsuba()
    import drjit as dr
    mi.set_variant(m["variant"])
    jit = m["variant"].startswith(("llvm", "cuda"))
    if jit:
        dr.set_flag(dr.JitFlag.KernelHistory, True)
        dr.kernel_history()  # clears it
    t0 = time.perf_counter()
    img = np.array(mi.render(m["scene"], seed=seed, spp=spp), dtype=np.float64)[..., :3]
    secs = time.perf_counter() - t0
    compile_s = None
    if jit:
        hist = dr.kernel_history()
        dr.set_flag(dr.JitFlag.KernelHistory, False)
        compile_s = sum((k.get("codegen_time") or 0.0) + (k.get("backend_time") or 0.0)
                        for k in hist) / 1000.0
        m["last_disk_cache_hits"] = sum(1 for k in hist if k.get("cache_disk"))
    return img, secs, compile_s


def tte_quasar_render(quasar, scene_path, spp, seed, out_path, extra):
    """One Quasar render: (image, render seconds as Quasar reports them, wall seconds)."""
    cmd = [str(quasar), "render", str(scene_path), "--spp", str(spp), "--seed", str(seed),
           "--json", "-q", "-o", str(out_path)] + extra
    log("  $ " + " ".join(cmd))
    t0 = time.perf_counter()
    res = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t0
    if res.returncode != 0:
        raise RuntimeError(f"quasar exited with {res.returncode}: {res.stderr.strip()[-2000:]}")
    summary = json.loads(res.stdout)
    return read_exr(out_path)[0], float(summary["seconds"]), wall


def time_to_error(a, quasar, out_dir):
    """--time-to-error: Quasar and Mitsuba (TTE_VARIANTS) at equal spp, interleaved over
    a.tte_rounds rounds; render time (best of the rounds), relMSE (mean of the rounds)
    against the cached reference, and time x relMSE with the Quasar / Mitsuba ratio."""
    results = []
    extra = a.quasar_args.split() + (["--threads", str(a.threads)] if a.threads else [])
    for name in a.scenes:
        scene_path, default_spp = SCENES[name]
        ref, meta = reference(name, scene_path, a.ref_spp or default_spp, a.ref_spp is not None,
                              a.ref_parts, a.refs_dir, a.force_refs)
        ref_img = ref["image"]
        row = {"scene": name, "spp": a.spp, "rounds": a.tte_rounds, "ref_spp": meta["spp"],
               "relmse_eps": RELMSE_EPS,
               "ref_floor": reference_floor(meta, a.refs_dir, ref_img),
               "load_before": os.getloadavg()}
        mits = {}
        for v in a.tte_variants:
            m = tte_mitsuba_load(v, scene_path)
            log(f"{name}: mitsuba {v}: loaded in {m['load_s']:.2f} s")
            if v.startswith(("llvm", "cuda")):
                img, secs, comp = tte_mitsuba_render(m, a.spp, TTE_WARMUP_SEED)
                m["first_render_s"], m["jit_s"] = secs, comp
                m["disk_cache_hits"] = m["last_disk_cache_hits"]
                log(f"{name}: mitsuba {v}: first render {secs:.2f} s, of which JIT {comp:.2f} s")
            m.update(render_s=[], relmse=[], relmse_blocks=[])
            mits[v] = m
        q = {"renderer": "quasar", "render_s": [], "wall_s": [], "relmse": [], "relmse_blocks": []}
        for r in range(a.tte_rounds):
            img, secs, wall = tte_quasar_render(quasar, scene_path, a.spp, a.seed + r,
                                                out_dir / f"tte-{name}-{r}.exr", extra)
            q["render_s"].append(secs)
            q["wall_s"].append(wall)
            q["relmse"].append(rel_mse(img, ref_img))
            q["relmse_blocks"].append(rel_mse_blocks(img, ref_img))
            log(f"{name}: round {r + 1}: quasar {secs:.2f} s, relMSE {q['relmse'][-1]:.4g}")
            for v, m in mits.items():
                img, secs, _ = tte_mitsuba_render(m, a.spp, TTE_SEED + r)
                m["render_s"].append(secs)
                m["relmse"].append(rel_mse(img, ref_img))
                m["relmse_blocks"].append(rel_mse_blocks(img, ref_img))
                log(f"{name}: round {r + 1}: mitsuba {v} {secs:.2f} s, relMSE {m['relmse'][-1]:.4g}")
        mitsuba().set_variant("scalar_rgb")
        # Quasar's overhead: process start, scene loading and image writing (wall - render)
        q["load_s"] = min(w - s for w, s in zip(q["wall_s"], q["render_s"]))
        q["jit_s"] = None
        rows = [q] + [{"renderer": f"mitsuba {v}", "load_s": m["load_s"], "jit_s": m["jit_s"],
                       "first_render_s": m["first_render_s"], "disk_cache_hits": m["disk_cache_hits"],
                       "render_s": m["render_s"], "relmse": m["relmse"],
                       "relmse_blocks": m["relmse_blocks"]} for v, m in mits.items()]
        for x in rows:
            x["best_render_s"] = min(x["render_s"])
            x["mean_relmse"] = float(np.mean(x["relmse"]))
            x["time_x_relmse"] = x["best_render_s"] * x["mean_relmse"]
            x["mean_relmse_blocks"] = float(np.mean(x["relmse_blocks"]))
            x["time_x_relmse_blocks"] = x["best_render_s"] * x["mean_relmse_blocks"]
        for x in rows:
            x["quasar_over_this"] = q["time_x_relmse"] / x["time_x_relmse"]
            x["quasar_over_this_blocks"] = q["time_x_relmse_blocks"] / x["time_x_relmse_blocks"]
        row["renderers"] = rows
        row["load_after"] = os.getloadavg()
        results.append(row)
    return results


def tte_table(results):
    out = []
    for row in results:
        la, lb = row["load_before"], row["load_after"]
        out.append(f"{row['scene']}: {row['spp']} spp, {row['rounds']} interleaved round(s); relMSE "
                   f"(eps {row['relmse_eps']:g}) against the {row['ref_spp']}-spp Mitsuba reference, "
                   f"whose own share is {row['ref_floor']:.2g}; load average "
                   f"{la[0]:.2f} before, {lb[0]:.2f} after")
        hdr = ["renderer", "load s", "JIT s", "render s (best; rounds)", "relMSE",
               "time x relMSE", "Quasar / this", f"relMSE {TTE_BLOCK}x{TTE_BLOCK}", "Quasar / this"]
        lines = []
        for x in row["renderers"]:
            rounds = " ".join(f"{s:.2f}" for s in x["render_s"])
            lines.append([x["renderer"], f"{x['load_s']:.2f}",
                          "-" if x["jit_s"] is None else f"{x['jit_s']:.2f}"
                          + (" (disk cache)" if x.get("disk_cache_hits") else ""),
                          f"{x['best_render_s']:.2f}; {rounds}", f"{x['mean_relmse']:.4g}",
                          f"{x['time_x_relmse']:.4g}", f"{x['quasar_over_this']:.3f}",
                          f"{x['mean_relmse_blocks']:.4g}", f"{x['quasar_over_this_blocks']:.3f}"])
        widths = [max(len(hdr[i]), *(len(l[i]) for l in lines)) for i in range(len(hdr))]
        fmt = lambda l: "  ".join(c.ljust(w) if i == 0 else c.rjust(w)
                                  for i, (c, w) in enumerate(zip(l, widths)))
        out += [fmt(hdr)] + [fmt(l) for l in lines]
        out.append("(Quasar's load s: process start, scene loading and EXR writing = wall - render; "
                   "relMSE: mean of the rounds, per pixel and of block means; "
                   "Quasar / this < 1: Quasar reaches equal error sooner)")
    return "\n".join(out)


# ----------------------------------------------------------------------------- self checks

def unit_test():
    """The comparison on synthetic data with known answers."""
    rng = np.random.default_rng(1)
    h, w = 240, 320
    yy, xx = np.mgrid[0:h, 0:w]
    truth = np.stack([0.2 + 0.1 * np.sin(xx / 17.0), 0.3 + 0.05 * np.cos(yy / 9.0),
                      0.1 + 0.0 * xx], -1)
    truth[100:110, 50:80] = 15.0  # a light
    sigma = 0.02 * np.sqrt(truth)  # per-pixel std of the mean: noisy test image

    def noisy_test(shift=None):
        img = truth + sigma * rng.standard_normal(truth.shape)
        if shift is not None:
            img = shift(img.copy())
        return estimate_from_variance(img, sigma ** 2)

    def ref_parts(k=4, s=0.2, blur=False):
        # k parts, each with per-pixel std s*sigma; blur mimics Mitsuba's splatting
        p = truth + s * sigma * rng.standard_normal((k,) + truth.shape)
        if blur:
            p = (p + np.roll(p, 1, 1) + np.roll(p, -1, 1) + np.roll(p, 1, 2) + np.roll(p, -1, 2)) / 5
        return p

    checks = []
    ref = estimate_from_parts(ref_parts())
    r = compare(noisy_test(), ref)
    checks.append(("unbiased test image passes", r["passed"], r))
    r = compare(noisy_test(lambda a: a * 1.01), ref)
    checks.append(("1 % brighter: blocks pass (2 % floor), mean fails", not r["passed"]
                   and r["misses"] == 0 and abs(r["mean_rel_diff"] - 0.01) < 0.002, r))

    def region(a):
        a[0:64, 0:96] *= 1.10
        return a
    r = compare(noisy_test(region), ref)
    checks.append(("10 % error in 2x3 blocks fails on blocks", not r["passed"] and r["misses"] == 6, r))

    def one_block(a):
        a[192:224, 288:320] *= 1.10
        return a
    r = compare(noisy_test(one_block), ref)
    checks.append(("one bad block of 80 is tolerated", r["passed"] and r["misses"] == 1, r))
    # inflation: the same estimator on independent and on correlated (blurred) parts
    pb = ref_parts(k=8, blur=True)
    eb = estimate_from_parts(pb)
    ei = estimate_from_parts(ref_parts(k=8))
    # 5-point blur: pixel variance / 5, block-mean variance ~ unchanged: r = 5 inside a
    # block, about 4.8 for a 32x32 block with its border
    checks.append(("inflation ~1 for independent pixels", 0.8 < max(ei["inflation"], 1.0) < 1.3,
                   {"inflation": ei["inflation"]}))
    checks.append(("inflation ~5 for 5-point blurred pixels", 4.0 < eb["inflation"] < 6.0,
                   {"inflation": eb["inflation"]}))
    # variance estimate of a test image from parts is consistent with the truth
    pt = truth + sigma * 2 * rng.standard_normal((4,) + truth.shape)  # each part has 4x variance
    et = estimate_from_parts(pt)
    true_bv = block_sums(sigma ** 2, BLOCK) / block_npix(truth.shape) ** 2
    ratio = float(et["block_var"].sum() / true_bv.sum())
    checks.append(("parts-based block variance matches the truth", 0.9 < ratio < 1.1, {"ratio": ratio}))
    # EXR round trip with a variance layer, channel order by name
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "t.exr"
        img, var = truth.astype(np.float32), (sigma ** 2).astype(np.float32)
        write_exr(p, img, var)
        a, v = read_exr(p)
        checks.append(("EXR round trip with variance layer", np.array_equal(a, img) and np.array_equal(v, var), {}))
    ok = True
    for name, passed, info in checks:
        ok &= bool(passed)
        brief = {k: info[k] for k in ("passed", "misses", "worst_se", "worst_pct", "mean_rel_diff",
                                      "inflation", "ratio") if k in info}
        print(f"{'ok  ' if passed else 'FAIL'} {name}  {brief}")
    return ok


def check_cornell():
    """scenes/cornell-box.xml against mi.cornell_box(): bit-identical renders, single-threaded.

    Mitsuba's XML parser builds transforms in double precision and rounds to float once,
    while the dict's ScalarTransform4f works in float (cos(90 deg) is -4.4e-8 instead of
    6.1e-17), so the XML is compared with the dict whose transforms are built in double
    (mi.ScalarTransform4d, same arguments); the dict as Mitsuba ships it is reported too.
    One thread, because Mitsuba's multi-threaded gaussian splatting adds block borders
    in a racy order (last-bit differences between two runs of the same scene)."""
    mi = mitsuba()
    import drjit as dr
    dr.set_thread_count(1)
    d = mi.cornell_box()
    T = mi.ScalarTransform4d
    dd = mi.cornell_box()
    dd["sensor"]["to_world"] = T().look_at(origin=[0, 0, 3.90], target=[0, 0, 0], up=[0, 1, 0])
    dd["light"]["to_world"] = T().translate([0.0, 0.99, 0.01]).rotate([1, 0, 0], 90).scale([0.23, 0.19, 0.19])
    dd["floor"]["to_world"] = T().translate([0.0, -1.0, 0.0]).rotate([1, 0, 0], -90)
    dd["ceiling"]["to_world"] = T().translate([0.0, 1.0, 0.0]).rotate([1, 0, 0], 90)
    dd["back"]["to_world"] = T().translate([0.0, 0.0, -1.0])
    dd["green-wall"]["to_world"] = T().translate([1.0, 0.0, 0.0]).rotate([0, 1, 0], -90)
    dd["red-wall"]["to_world"] = T().translate([-1.0, 0.0, 0.0]).rotate([0, 1, 0], 90)
    dd["small-box"]["to_world"] = T().translate([0.335, -0.7, 0.38]).rotate([0, 1, 0], -17).scale(0.3)
    dd["large-box"]["to_world"] = T().translate([-0.33, -0.4, -0.28]).rotate([0, 1, 0], 18.25).scale([0.3, 0.61, 0.3])
    xml = mi.load_file(str(SCENES["cornell-box"][0]))
    ok = True
    for seed, spp in [(0, 64), (5, 16)]:
        ix = np.array(mi.render(xml, seed=seed, spp=spp))
        idd = np.array(mi.render(mi.load_dict(dd), seed=seed, spp=spp))
        idf = np.array(mi.render(mi.load_dict(d), seed=seed, spp=spp))
        same = ix.tobytes() == idd.tobytes()
        ok &= same
        print(f"seed {seed}, {spp} spp: XML vs dict (double transforms): "
              f"{'bit-identical' if same else 'DIFFERENT'}; XML vs dict as shipped: "
              f"{int((ix != idf).any(-1).sum())} of {ix.shape[0] * ix.shape[1]} pixels differ, "
              f"max |diff| {np.abs(ix - idf).max():.3g}, mean rel diff {ix.mean() / idf.mean() - 1:+.2e}")
    return ok


# ----------------------------------------------------------------------------- main

def table(rows):
    hdr = ["scene", "blocks", "misses", "allowed", "worst SE", "worst %", "mean rel diff",
           "mean SE", "quasar s", "ref spp", "result"]
    lines = []
    for r in rows:
        c = r.get("comparison", {})
        if "error" in r or "error" in c:
            lines.append([r["scene"]] + ["-"] * 9 + ["ERROR: " + (r.get("error") or c.get("error"))])
            continue
        lines.append([r["scene"], str(c["blocks"]), str(c["misses"]), str(c["misses_allowed"]),
                      f"{c['worst_se']:.2f}", f"{c['worst_pct']:.2f}", f"{100 * c['mean_rel_diff']:+.3f} %",
                      f"{100 * c['mean_rel_se']:.3f} %",
                      f"{r['test_seconds']:.1f}" if r.get("test_seconds") is not None else "-",
                      str(r["ref_spp"]), "PASS" if c["passed"] else "FAIL"])
    widths = [max(len(hdr[i]), *(len(l[i]) for l in lines)) if i < len(hdr) - 1 else 0
              for i in range(len(hdr))]
    fmt = lambda l: "  ".join(x.ljust(wd) if i == 0 else x.rjust(wd) for i, (x, wd) in enumerate(zip(l, widths)))
    return "\n".join([fmt(hdr)] + [fmt(l) for l in lines])


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="Scenes: " + ", ".join(SCENES))
    ap.add_argument("--quasar", default=str(REPO / "target" / "release" / "quasar"),
                    help="quasar binary (default: REPO/target/release/quasar)")
    ap.add_argument("--scenes", nargs="+", choices=list(SCENES), default=list(SCENES))
    ap.add_argument("--spp", type=int, default=256, help="Quasar spp (and --self-test spp), default 256")
    ap.add_argument("--seed", type=int, default=1, help="Quasar seed, default 1")
    ap.add_argument("--quasar-args", default="", help="extra arguments for quasar render (one string)")
    ap.add_argument("--ref-spp", type=int, help="reference spp for every scene (default: per-scene table)")
    ap.add_argument("--ref-parts", type=int, default=4, help="independent reference renders, default 4")
    ap.add_argument("--refs-dir", type=Path, default=REFS)
    ap.add_argument("--force-refs", action="store_true", help="render the references even if cached")
    ap.add_argument("--refs-only", action="store_true", help="only render/cache the references")
    ap.add_argument("--out-dir", type=Path, help="keep Quasar's EXRs here (default: a temporary folder)")
    ap.add_argument("--test-exr", nargs="+", type=Path, metavar="EXR",
                    help="compare these images instead of running Quasar (one scene only): one EXR "
                         "with a variance layer, or >= 2 EXRs of one spp and different seeds")
    ap.add_argument("--self-test", action="store_true",
                    help="compare a low-spp Mitsuba render (--spp, 4 parts, seeds 2000+k) in place of Quasar")
    ap.add_argument("--unit-test", action="store_true", help="check the comparison on synthetic data")
    ap.add_argument("--check-cornell", action="store_true",
                    help="check that scenes/cornell-box.xml renders bit-identically to mi.cornell_box()")
    ap.add_argument("--threads", type=int, help="Mitsuba threads (default: all cores)")
    ap.add_argument("--json", action="store_true", help="print JSON instead of the table")
    ap.add_argument("--time-to-error", action="store_true",
                    help="time-to-equal-error mode: Quasar and Mitsuba (scalar_rgb, llvm_ad_rgb) at "
                         "--spp, render time, relMSE against the reference, time x relMSE ratios")
    ap.add_argument("--tte-rounds", type=int, default=2,
                    help="--time-to-error: interleaved rounds, default 2")
    ap.add_argument("--tte-variants", nargs="+", default=list(TTE_VARIANTS),
                    help="--time-to-error: Mitsuba variants, default " + " ".join(TTE_VARIANTS))
    ap.add_argument("--verbose", action="store_true")
    a = ap.parse_args()

    if a.unit_test:
        return 0 if unit_test() else 1
    mi = mitsuba()
    if a.threads:
        import drjit as dr
        dr.set_thread_count(a.threads)
    if a.check_cornell:
        return 0 if check_cornell() else 1
    if a.time_to_error:
        if a.spp <= 0 or a.tte_rounds < 1 or a.ref_parts < 2:
            ap.error("--time-to-error needs a positive --spp, --tte-rounds >= 1, --ref-parts >= 2")
        if not Path(a.quasar).exists():
            ap.error(f"no Quasar binary at {a.quasar} (cargo build --release, or --quasar PATH)")
        with tempfile.TemporaryDirectory() as tmp:
            out_dir = a.out_dir or Path(tmp)
            out_dir.mkdir(parents=True, exist_ok=True)
            res = time_to_error(a, Path(a.quasar), out_dir)
        for row in res:  # the scene objects are not JSON
            for x in row["renderers"]:
                x.pop("scene", None)
        print(json.dumps(res, indent=2) if a.json else tte_table(res))
        return 0
    if a.test_exr and len(a.scenes) != 1:
        ap.error("--test-exr needs exactly one scene (--scenes NAME)")
    if a.spp <= 0 or (a.ref_spp is not None and a.ref_spp <= 0) or a.ref_parts < 2:
        ap.error("spp must be positive and --ref-parts at least 2")
    quasar = Path(a.quasar)
    if not (a.refs_only or a.self_test or a.test_exr) and not quasar.exists():
        ap.error(f"no Quasar binary at {quasar} (cargo build --release, or --quasar PATH)")

    rows = []
    tmp = tempfile.TemporaryDirectory()
    out_dir = a.out_dir or Path(tmp.name)
    out_dir.mkdir(parents=True, exist_ok=True)
    for name in a.scenes:
        scene_path, default_spp = SCENES[name]
        ref_spp = a.ref_spp or default_spp
        ref, meta = reference(name, scene_path, ref_spp, a.ref_spp is not None, a.ref_parts,
                              a.refs_dir, a.force_refs)
        row = {"scene": name, "scene_file": str(scene_path), "ref_spp": meta["spp"],
               "ref_seconds": meta["seconds"], "ref_parts": len(meta["seeds"]),
               "ref_inflation": ref["inflation"]}
        if a.refs_only:
            rows.append(row)
            continue
        try:
            if a.test_exr:
                imgs = [read_exr(p) for p in a.test_exr]
                if len(imgs) == 1:
                    if imgs[0][1] is None:
                        raise RuntimeError("a single --test-exr needs a variance.R/G/B layer; "
                                           "or give two or more renders with different seeds")
                    test = estimate_from_variance(*imgs[0])
                else:
                    test = estimate_from_parts([i[0] for i in imgs])
                row.update(test="test-exr", test_files=[str(p) for p in a.test_exr], test_seconds=None)
            elif a.self_test:
                if a.spp % 4:
                    ap.error("--self-test needs --spp divisible by 4")
                p, secs = render_parts(scene_path, a.spp, 4, SELF_TEST_SEED, f"{name} self-test")
                test = estimate_from_parts(p)
                row.update(test="mitsuba-self-test", test_spp=a.spp, test_seconds=secs)
            else:
                out = out_dir / f"quasar-{name}.exr"
                test, secs = run_quasar(quasar, scene_path, a.spp, a.seed, out, a.quasar_args.split())
                row.update(test="quasar", test_spp=a.spp, test_seed=a.seed, test_seconds=secs,
                           test_file=str(out) if a.out_dir else None)
            row["comparison"] = compare(test, ref)
        except RuntimeError as e:
            row["error"] = str(e)
        rows.append(row)
        if a.verbose and "comparison" in row:
            log(json.dumps(row, indent=2))

    if a.refs_only:
        for r in rows:
            print(f"{r['scene']}: {r['ref_spp']} spp, {r['ref_seconds']:.0f} s, inflation {r['ref_inflation']:.2f}")
        return 0
    if a.json:
        print(json.dumps(rows, indent=2))
    else:
        print(table(rows))
    return 0 if all(r.get("comparison", {}).get("passed") for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
