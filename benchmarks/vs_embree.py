#!/usr/bin/env python3
"""Ray-casting throughput of Quasar against Intel Embree 3 on the same
triangles and the same rays, in one run.

    python3 benchmarks/vs_embree.py [--mesh FILE[:SUBDIV]]... [--rounds 3]

For each mesh, `quasar bench rays --json` builds its BVH, times its primary,
incoherent, shadow and bounce batches and writes them (`--dump-rays`,
`--dump-triangles`); `benchmarks/embree_bench.c` (compiled here with the
system `cc` against Debian's libembree-dev) traces the very same rays. The
two alternate for `--rounds` rounds (Quasar, Embree, Quasar, ...), and the
median of each figure over the rounds is reported with the ratio
Quasar / Embree (above 1: Quasar is faster; for build times below 1 is
faster). For reference, a row per batch also sets Quasar's single rays
against Embree tracing the batch in packets of 16 (`rtcIntersect16`, the
API wavefront renderers such as Mitsuba 3's llvm variants use). `--mesh`
also takes a Mitsuba scene (`scenes/cornell-box.xml`): its triangles. The load average is printed with every round: on a shared machine
only ratios measured side by side mean much. `--baseline QUASAR` times a
second Quasar binary (an older build, say) on the same rays in the same
rounds (Quasar, baseline, Embree, ...), so a change is measured against both
in one run. `--json FILE` keeps everything.

Not part of CI: it needs libembree-dev (`apt-get install libembree-dev`)
and a release build (`cargo build --release`).
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
DEFAULT_MESHES = [
    os.path.join(ROOT, "..", "shared", "meshes", "stanford-bunny.obj") + ":0",
    os.path.join(ROOT, "..", "shared", "meshes", "stanford-bunny.obj") + ":2",
]
BATCHES = ["primary", "incoherent", "shadow", "bounce"]


def load():
    with open("/proc/loadavg") as f:
        return float(f.read().split()[0])


def compile_embree(out_dir):
    exe = os.path.join(out_dir, "embree_bench")
    src = os.path.join(HERE, "embree_bench.c")
    cmd = ["cc", "-O2", "-o", exe, src, "-lembree3", "-lpthread"]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(
            "cannot build embree_bench.c (is libembree-dev installed?):\n" + r.stderr
        )
    return exe


def run_json(cmd):
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed:\n{r.stderr}")
    return json.loads(r.stdout)


def median(xs):
    return statistics.median(xs) if xs else float("nan")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--mesh",
        action="append",
        help="FILE[:SUBDIV] (SUBDIV: 4-to-1 subdivisions, 2 makes the bunny 1.1M triangles)",
    )
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--count", type=int, default=1 << 20, help="rays per batch")
    ap.add_argument("--repeat", type=int, default=3, help="passes per batch (best counts)")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument(
        "--quasar", default=os.path.join(ROOT, "target", "release", "quasar")
    )
    ap.add_argument("--baseline", help="a second quasar binary, timed in the same rounds")
    ap.add_argument("--json", help="write all figures here")
    args = ap.parse_args()
    meshes = args.mesh or DEFAULT_MESHES
    for exe in [args.quasar] + ([args.baseline] if args.baseline else []):
        if not os.path.exists(exe):
            sys.exit(f"{exe} is missing: run cargo build --release first")

    results = []
    with tempfile.TemporaryDirectory(prefix="quasar-vs-embree-") as tmp:
        embree = compile_embree(tmp)
        for spec in meshes:
            path, _, sub = spec.rpartition(":")
            if not path or not sub.isdigit():
                path, sub = spec, "0"
            rays = os.path.join(tmp, "rays.bin")
            tris = os.path.join(tmp, "tris.bin")
            opts = ["bench", "rays", "--mesh", path, "--subdivide", sub,
                    "--json", "--threads", str(args.threads), "--repeat", str(args.repeat)]
            base = [args.quasar] + opts
            ours, theirs, olds, loads = [], [], [], []
            for k in range(args.rounds):
                l0 = load()
                if k == 0:
                    q = run_json(base + ["--count", str(args.count), "--dump-rays", rays,
                                         "--dump-triangles", tris])
                else:
                    q = run_json(base + ["--rays", rays])
                if args.baseline:
                    olds.append(run_json([args.baseline] + opts + ["--rays", rays]))
                e = run_json([embree, tris, rays, str(args.threads), str(args.repeat)])
                ours.append(q)
                theirs.append(e)
                loads.append((l0, load()))
                print(f"  round {k + 1}: load {l0:.2f} -> {loads[-1][1]:.2f}", file=sys.stderr)
            rows = []
            nan = float("nan")
            for b in BATCHES:
                if not all(b in r["mrays_per_s"] for r in ours + theirs):
                    continue
                for suffix, label in [("_1t", "1 thread"), ("", f"{args.threads} threads")]:
                    key = b + suffix
                    q = median([r["mrays_per_s"][key] for r in ours])
                    e = median([r["mrays_per_s"][key] for r in theirs])
                    # A baseline built before a batch existed has no figure for it.
                    o = median([r["mrays_per_s"].get(key, nan) for r in olds])
                    rows.append((f"{b} Mrays/s, {label}", q, e, q / e, o, o / e))
                if all(b + "_packet16_1t" in r["mrays_per_s"] for r in theirs):
                    # Reference only: Embree's 16-ray packet API (what a
                    # wavefront renderer calls) against Quasar's single rays.
                    q = median([r["mrays_per_s"][b + "_1t"] for r in ours])
                    e = median([r["mrays_per_s"][b + "_packet16_1t"] for r in theirs])
                    o = median([r["mrays_per_s"].get(b + "_1t", nan) for r in olds])
                    rows.append((f"{b}, 1 thread, Embree 16-packets", q, e, q / e, o, o / e))
            qb = median([r["build_ms"] for r in ours])
            eb1 = median([r["build_ms_1t"] for r in theirs])
            eb = median([r["build_ms"] for r in theirs])
            ob = median([r["build_ms"] for r in olds])
            rows.append((f"build ms ({args.threads} threads; Embree 1 thread: {eb1:.1f})",
                         qb, eb, qb / eb, ob, ob / eb))
            hits = {
                b: (ours[0]["hits"][b]["hits"], theirs[0]["hits"][b]["hits"])
                for b in BATCHES
                if b in theirs[0]["hits"]
            }
            mem = ours[0]["memory"]["bytes_per_triangle"]
            name = os.path.basename(path) + (f" x4^{sub}" if sub != "0" else "")
            print(f"\n{name}: {ours[0]['triangles']} triangles, Embree {theirs[0]['version']}, "
                  f"Quasar BVH + triangles {mem:.1f} bytes/triangle, "
                  f"load {min(l for l, _ in loads):.2f}..{max(l for _, l in loads):.2f}")
            extra = f" {'baseline':>10} {'ratio':>7}" if olds else ""
            print(f"{'':44} {'Quasar':>10} {'Embree':>10} {'ratio':>7}" + extra)
            for label, q, e, r, o, ro in rows:
                extra = f" {o:10.2f} {ro:7.2f}" if olds else ""
                print(f"{label:44} {q:10.2f} {e:10.2f} {r:7.2f}" + extra)
            print("hits (Quasar / Embree): " + ", ".join(
                f"{b} {q}/{e}" for b, (q, e) in hits.items()))
            results.append({"mesh": name, "quasar": ours, "embree": theirs, "baseline": olds,
                            "loads": loads, "table": rows})
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=1)


if __name__ == "__main__":
    main()
