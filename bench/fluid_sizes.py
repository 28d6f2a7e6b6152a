#!/usr/bin/env python3
"""The fluid wave machine at N fluid particles, in wall seconds per simulated
second: scenes/wavemachine_fluid.json (its tank, motion, bodies, 512 large
particles and liquid depth) with the liquid's spacing scaled by
sqrt(50,000 / N) and its dt with the spacing (the scene's rule: 0.2
spacings at 10 m/s), timed by bench_modes in the modes asked for, in one run.

usage: bench/fluid_sizes.py [--bench build/bench_modes] [--sizes 10000,50000,1000000]
                            [--modes cpu,reference] [--steps N] [--repeats N] [--csv FILE]

Large sizes take few steps (a 1M step is about a second here), so --steps is
scaled with N: steps = max(3, --steps * 50,000 / N)."""
import argparse
import csv
import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BASE_COUNT = 50000  # the --steps scaling's reference size


def scaled(scene, count):
    """The scene's first small fill at `count` particles, its spacing and dt
    scaled from the scene's own."""
    s = json.loads(json.dumps(scene))
    base = scene["small"]["fills"][0]
    spacing = base["spacing"] * math.sqrt(base["count"] / count)
    s["small"]["radius"] = spacing / 2
    fill = s["small"]["fills"][0]
    fill["count"], fill["spacing"] = count, spacing
    s["dt"] = scene["dt"] * spacing / base["spacing"]
    return s


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bench", default=str(ROOT / "build/bench_modes"))
    ap.add_argument("--scene", default=str(ROOT / "scenes/wavemachine_fluid.json"))
    ap.add_argument("--sizes", default="10000,50000,1000000")
    ap.add_argument("--modes", default="cpu")
    ap.add_argument("--steps", type=int, default=40)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--csv", help="also write the rows to FILE")
    o = ap.parse_args()
    try:
        sizes = [int(v) for v in o.sizes.split(",")]
    except ValueError:
        sys.exit(f"fluid_sizes.py: --sizes must be comma-separated integers, got '{o.sizes}'")
    if any(n < 1000 or n > 4000000 for n in sizes):
        sys.exit(f"fluid_sizes.py: each of --sizes must be in [1000, 4000000], got '{o.sizes}'")
    if o.steps < 3 or o.repeats < 1:
        sys.exit(f"fluid_sizes.py: --steps must be >= 3 and --repeats >= 1, got {o.steps} and {o.repeats}")
    scene = json.loads(Path(o.scene).read_text())
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            path = Path(tmp) / f"wavemachine_fluid_{n}.json"
            path.write_text(json.dumps(scaled(scene, n)))
            steps = max(3, round(o.steps * BASE_COUNT / n))
            out = Path(tmp) / f"{n}.csv"
            subprocess.run([o.bench, "--scene", str(path), "--modes", o.modes, "--steps", str(steps), "--warmup",
                            str(max(1, steps // 4)), "--repeats", str(o.repeats), "--csv", str(out)], check=True)
            for r in csv.DictReader(out.open()):
                rows.append({"fluid": n, "mode": r["mode"], "median_ms": float(r["median_ms"]),
                             "wall_s_per_simulated_s": float(r["wall_s_per_simulated_s"]), "steps": steps})
    print("\n| fluid particles | mode | ms per step | wall s per simulated s |\n|---:|---|---:|---:|")
    for r in rows:
        print(f"| {r['fluid']:,} | {r['mode']} | {r['median_ms']:.2f} | {r['wall_s_per_simulated_s']:.1f} |")
    if o.csv:
        with open(o.csv, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
            w.writeheader()
            w.writerows(rows)


if __name__ == "__main__":
    main()
