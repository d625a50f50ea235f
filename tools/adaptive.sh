#!/usr/bin/env bash
# Regenerates docs/adaptive.md and docs/adaptive/*.png: adaptive sampling at an
# equal budget (64 samples per pixel on average) against uniform 64 spp, same
# sampler (Owen-scrambled Sobol'), against Mitsuba 3 high-spp references, over
# SEEDS seeds (default 3), on cbox-spheres (uneven difficulty: glass sphere,
# caustic) and the built-in Cornell box (even difficulty).
#
# Usage (repository root, after `cargo build --release`; the references are
# benchmarks/refs/{cbox-spheres,cornell-box}.exr from
# `python3 benchmarks/vs_mitsuba.py --refs-only`, or copied from a checkout
# that has them):
#   tools/adaptive.sh            # SEEDS=1 tools/adaptive.sh for a quick look
set -euo pipefail
q=${QUASAR:-target/release/quasar}
seeds=${SEEDS:-3}
out=docs/adaptive
mkdir -p "$out"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for r in cbox-spheres cornell-box; do
  [ -f "benchmarks/refs/$r.exr" ] || { echo "missing benchmarks/refs/$r.exr (see the usage above)" >&2; exit 1; }
done
common=(--sampler sobol --randomize owen --quiet)
# label | flags (the adaptive ones add --adaptive --budget 64)
configs=(
  "uniform|--spp 64"
  "cycles|--adaptive-estimate cycles --adaptive-dilate 1"
  "variance|--adaptive-estimate variance --adaptive-dilate 1"
  "hybrid-0|--adaptive-estimate hybrid --adaptive-radius 2 --adaptive-dilate 0 --adaptive-self-weight 0"
  "hybrid-0.02|--adaptive-self-weight 0.02"
  "hybrid|"
)
load=$(uptime | sed 's/.*load average: //')
for scene in cbox-spheres cornell-box; do
  if [ "$scene" = cbox-spheres ]; then file=../shared/scenes/cbox-spheres/scene.xml; else file=""; fi
  for c in "${configs[@]}"; do
    label=${c%%|*}
    flags=${c#*|}
    for ((s = 0; s < seeds; s++)); do
      # shellcheck disable=SC2086
      if [ "$label" = uniform ]; then
        "$q" render $file "${common[@]}" --seed "$s" $flags -o "$tmp/$scene.$label.$s.exr" --aov spp --json > "$tmp/$scene.$label.$s.json"
      else
        "$q" render $file "${common[@]}" --seed "$s" --adaptive --budget 64 $flags \
          -o "$tmp/$scene.$label.$s.exr" --aov spp --json > "$tmp/$scene.$label.$s.json"
      fi
      "$q" compare "$tmp/$scene.$label.$s.exr" "benchmarks/refs/$scene.exr" --json > "$tmp/$scene.$label.$s.cmp.json"
    done
  done
done
# Pictures (seed 0): uniform, adaptive (hybrid), reference, and the spp map.
"$q" render ../shared/scenes/cbox-spheres/scene.xml "${common[@]}" --seed 0 --spp 64 -o "$out/cbox-spheres-uniform.png"
"$q" render ../shared/scenes/cbox-spheres/scene.xml "${common[@]}" --seed 0 --adaptive --budget 64 \
  -o "$out/cbox-spheres-adaptive.png" --spp-map "$out/cbox-spheres-spp.png"
"$q" render ../shared/scenes/cbox-spheres/scene.xml "${common[@]}" --seed 0 --adaptive --budget 64 \
  --adaptive-estimate cycles --adaptive-dilate 1 --spp-map "$out/cbox-spheres-spp-cycles.png" -o "$tmp/x.png"
"$q" render "${common[@]}" --seed 0 --adaptive --budget 64 -o "$tmp/y.png" --spp-map "$out/cornell-box-spp.png"
python3 - "$tmp" "$seeds" "$load" "$out" <<'PY' > docs/adaptive.md
import json, os, sys, statistics as st
tmp, seeds, load, out = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4]
import mitsuba as mi
mi.set_variant("scalar_rgb")
mi.Bitmap("benchmarks/refs/cbox-spheres.exr").convert(mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.UInt8, True).write(
    os.path.join(out, "cbox-spheres-reference.png"))
NOTES = r"""
"× uniform" is the relMSE ratio at equal total samples; the mean difference is (mean of the image − mean of
the reference) / mean of the reference, averaged over the seeds (the per-seed values show its spread).

## Pictures (cbox-spheres, seed 0)

| uniform 64 spp | adaptive, budget 64 (default estimate) | reference (Mitsuba 3, 4096 spp) |
|---|---|---|
| ![uniform](adaptive/cbox-spheres-uniform.png) | ![adaptive](adaptive/cbox-spheres-adaptive.png) | ![reference](adaptive/cbox-spheres-reference.png) |

Samples per pixel (`--spp-map`, log scale), default estimate and the Cycles-style estimate, and the default on the
Cornell box:

| cbox-spheres, default | cbox-spheres, `--adaptive-estimate cycles` | Cornell box, default |
|---|---|---|
| ![spp](adaptive/cbox-spheres-spp.png) | ![spp cycles](adaptive/cbox-spheres-spp-cycles.png) | ![spp cbox](adaptive/cornell-box-spp.png) |

## Usage

```sh
quasar render SCENE.xml --adaptive --budget 64 [--min-spp 16] [--max-spp 1024] -o out.exr --aov spp --spp-map spp.png
quasar render SCENE.xml --adaptive --threshold 0.01 [--min-spp 16] [--max-spp N]   # stop pixels below the error
quasar render SCENE.xml --adaptive --time-limit 60 [--max-spp N]                      # spend the time where the error is
```

- `--budget AVG` spends exactly width·height·AVG samples: `--min-spp` (default AVG/4) everywhere, then rounds in
  which the samples spent grow by 1.25× (`--adaptive-growth`), each moving every pixel the same fraction of the way
  to the allocation that minimises the summed squared error for the whole budget, `n_i ∝ s_i` (the per-sample error),
  bounded by the samples already taken and `--max-spp` (default 16·AVG) — that is, where the estimated error per
  added sample falls fastest. The last round spends exactly what is left.
- `--threshold T` (Cycles' noise threshold; default 0.01 when neither `--budget` nor `--time-limit` is given):
  pixels whose estimated relative error is above T grow by 1.25× a round, up to `--max-spp` (default `--spp` or the
  scene's sample count); the others stop.
- `--time-limit S` alone: rounds of the budget rule, each adding a quarter of what was spent, until the time is up.
- `--aov spp` writes the samples of each pixel as an EXR layer, `--spp-map OUT.png` the heat map with its colour bar.
- Contradictions exit with status 2: `--min-spp` > `--max-spp`, a budget outside [min, max], `--budget` with
  `--threshold` or `--time-limit`, `--min-spp` < 2, `--spp` with `--max-spp`, `--sample-range`, any adaptive flag
  without `--adaptive`.

Decisions are taken between rounds only, from the film's exact fixed-point sums, so an adaptive render is
bit-identical at any thread count (time mode aside). Every pixel continues its own sample sequence: after a round,
pixel p holds exactly samples [0, n_p) of p, as a uniform render of n_p samples would. Progressive samplers
(independent, sobol, paddedsobol, zsobol, halton, pmj02) are built for `--max-spp` samples, so any prefix is a
prefix of one sequence; pattern samplers (stratified, nrooks, multijitter, ldsampler, orthogonal, hammersley),
whose prefixes are not well spread, are built for `--min-spp` samples and rounds add whole patterns (the last
round of a budget may add single samples to reach the exact total).

## Error estimates

All are relative to the brightness D(L) = 10⁻⁴ + max(L, √L), L = R + G + B: relative error for bright pixels, the
perceptual √L of Cycles for dark ones (for L ≤ 1 this is Cycles' normalisation). `--adaptive-estimate`:

- `cycles`: Σ_c |I_c − A_c| / D(L), I the mean of all samples, A the mean of the class-A half (samples whose index
  has an even number of set bits; splitting on the lowest bit instead would put all class-A samples of a Sobol'
  sequence into one half of every dimension). Cycles' 3×3 max-filter dilation (`--adaptive-dilate 1`).
- `variance`: Σ_c σ_c / D(L), σ_c² the sample variance over n (from the film's sum of squares); 3×3 dilation.
- `hybrid` (default): per channel, the per-sample variance v_c and the mean m_c of the 5×5 neighbourhood without
  the pixel (`--adaptive-radius 2`), blended with the pixel's own at weight 0.005 (`--adaptive-self-weight`), as
  a relative error with a floor, Σ_c v_c / (m_c² + 0.01) (the relMSE's ε, so that black pixels do not take the
  budget). The neighbourhood is itself the box-filter dilation: a pixel next to unconverged pixels inherits their
  error.

## Bias of stopping rules, and why the default leans on the neighbourhood

On cbox-spheres the error is dominated by rare, very bright caustic paths (diffuse → glass → light). A rule that
reads a pixel's own samples gives more samples to the pixels that happened to catch such a path — diluting it —
and stops the ones that did not, low: the image comes out dark by a few tenths of a percent to a few percent, and
its relMSE looks better than any unbiased allocation could make it (part of the gain is firefly suppression). The
table shows it for the Cycles and variance estimates. With the pixel left out (`hybrid-0`) a pixel's samples no
longer decide its own count and the mean is right, but the neighbourhood only knows the *expected* noise of the
region: an oracle allocation n_i ∝ σ_i (relMSE-weighted), with σ_i from the variance layer of a 512-spp Quasar
render smoothed over 3×3 to 7×7 and min-spp 8 or 16, predicts only 0.72–0.78× here (computed once during
development, not by this script). The self weight trades bias for relMSE (the
`hybrid` rows): the default, 0.005, is the largest of 0, 0.005, 0.01, 0.02 whose mean stayed within 0.5 % on
this scene in a 3-seed sweep during development (0.01 gave 0.64× at −0.42 %, worst seed −0.63 %).

The Cornell box has no such paths: every estimate keeps its mean within 0.1 % of the reference, and the default
gains a little (darker and brighter regions differ in relative noise). The Cycles-style estimate alone is worse
than uniform there (1.07× in the run above): with one degree of freedom per channel its noise, not the scene,
decides where samples go when the true differences are small.

Known limits: on cbox-spheres the default's worst seed is at −0.51 % (mean −0.34 %; uniform's own seeds spread
over −0.02 … +0.16 %); the numbers are from one scene pair and 3 seeds; with `--adaptive-self-weight 0` the mean
is unbiased up to the rounds' second-order feedback (−0.19 %) at 0.78× relMSE.
"""

labels = ["uniform", "cycles", "variance", "hybrid-0", "hybrid-0.02", "hybrid"]
desc = {
    "uniform": "uniform 64 spp",
    "cycles": "Cycles half buffer, own pixel, 3×3 max dilation",
    "variance": "variance of the mean, own pixel, 3×3 max dilation",
    "hybrid-0": "hybrid, self weight 0 (5×5 neighbourhood, pixel left out)",
    "hybrid-0.02": "hybrid, self weight 0.02",
    "hybrid": "**hybrid, self weight 0.005 (default)**",
}
def get(scene, label):
    rows = []
    for s in range(seeds):
        c = json.load(open(os.path.join(tmp, f"{scene}.{label}.{s}.cmp.json")))
        r = json.load(open(os.path.join(tmp, f"{scene}.{label}.{s}.json")))
        rows.append((c["relmse"], c["mean_rel_diff"], r["samples"], r["seconds"], r["spp_min"], r["spp_max"]))
    return rows
print("# Adaptive sampling\n")
print("Generated by `tools/adaptive.sh` (see its header). Every render is 256×256 with Owen-scrambled Sobol'")
print("(`--sampler sobol --randomize owen`); the adaptive ones spend exactly the samples of the uniform one,")
print(f"`--adaptive --budget 64` = 256·256·64 = 4194304 (checked below). Mean over {seeds} seeds (`--seed 0..{seeds-1}`);")
print("relMSE (ε = 0.01) and the whole-image mean difference are against Mitsuba 3 references")
print("(`benchmarks/refs/`: cbox-spheres 4096 spp, Cornell box 6144 spp, independent sampling), whose own noise")
print("adds a floor to every relMSE (≈ 9e-4 for cbox-spheres, ≈ 5e-5 for the Cornell box; not subtracted).")
print(f"Machine load while it ran: {load}.\n")
for scene, title in [("cbox-spheres", "cbox-spheres (uneven: glass sphere, caustic)"), ("cornell-box", "Cornell box, built in (even difficulty)")]:
    print(f"## {title}\n")
    print("| sampling | relMSE | × uniform | mean difference (bias) | per-seed mean difference | samples | spp range |")
    print("|---|---|---|---|---|---|---|")
    base = st.mean(r[0] for r in get(scene, "uniform"))
    for l in labels:
        rows = get(scene, l)
        rel = st.mean(r[0] for r in rows)
        bias = st.mean(r[1] for r in rows)
        per = " ".join(f"{100*r[1]:+.2f} %" for r in rows)
        samples = sorted(set(r[2] for r in rows))
        print(f"| {desc[l]} | {rel:.3e} | {rel/base:.2f} | {100*bias:+.2f} % | {per} | {', '.join(map(str, samples))} | {min(r[4] for r in rows)}–{max(r[5] for r in rows)} |")
    print()
print(NOTES)
PY
echo "wrote docs/adaptive.md"
