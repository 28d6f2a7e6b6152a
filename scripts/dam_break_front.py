#!/usr/bin/env python3
"""The dam break's surge front against Martin & Moyce (1952): runs
scenes/dam_break.json with the CLI up to each measured T and prints the
front Z = (max x + r) / a beside the measurement (docs/physics.md). With
--svg FILE it also runs every 0.1 of T up to the last measurement and draws
the front against the data (docs/images/dam_break_front.svg).

usage: scripts/dam_break_front.py [--svg FILE] [HETSIM [SCENE]]   (from the repository root)"""
import csv
import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path

a, g = 0.1, 9.81  # the column's width (m) in scenes/dam_break.json, and gravity
ROOT = Path(__file__).resolve().parent.parent
# (T, Z) measured: T = t sqrt(2 g / a), Z = front / a.
data = [tuple(map(float, row)) for row in csv.reader(
    line for line in open(ROOT / "tests/data/martin_moyce_1952.csv") if not line.startswith(("#", "T")))]


def front_z(small_particles):
    """Z = (max x + r) / a of the small particles, given as (x, radius) pairs."""
    return max(x + r for x, r in small_particles) / a


def dimensionless_time(t):
    """T = t sqrt(2 g / a)."""
    return t * math.sqrt(2 * g / a)


def draw(curve, path):
    """The front against T, the data as points, as a self-contained SVG."""
    width, height, left, bottom, top, right = 560, 400, 60, 50, 20, 20
    t_max, z_min, z_max = 3.5, 1.0, 4.5
    x = lambda t: left + t / t_max * (width - left - right)
    y = lambda z: height - bottom - (z - z_min) / (z_max - z_min) * (height - top - bottom)
    out = [f"<svg xmlns='http://www.w3.org/2000/svg' width='{width}' height='{height}' font-family='DejaVu Sans' font-size='12'>",
           f"<rect width='{width}' height='{height}' fill='white'/>"]
    for t in [0, 0.5, 1, 1.5, 2, 2.5, 3, 3.5]:
        out.append(f"<line x1='{x(t):.1f}' y1='{y(z_min):.1f}' x2='{x(t):.1f}' y2='{y(z_max):.1f}' stroke='#eee'/>")
        out.append(f"<text x='{x(t):.1f}' y='{y(z_min) + 16:.1f}' text-anchor='middle'>{t:g}</text>")
    for z in [1, 1.5, 2, 2.5, 3, 3.5, 4, 4.5]:
        out.append(f"<line x1='{x(0):.1f}' y1='{y(z):.1f}' x2='{x(t_max):.1f}' y2='{y(z):.1f}' stroke='#eee'/>")
        out.append(f"<text x='{x(0) - 8:.1f}' y='{y(z) + 4:.1f}' text-anchor='end'>{z:g}</text>")
    out.append(f"<rect x='{x(0)}' y='{y(z_max)}' width='{x(t_max) - x(0):.1f}' height='{y(z_min) - y(z_max):.1f}' fill='none' stroke='black'/>")
    out.append(f"<text x='{(x(0) + x(t_max)) / 2:.1f}' y='{height - 12}' text-anchor='middle'>T = t √(2g/a)</text>")
    out.append(f"<text x='16' y='{(y(z_min) + y(z_max)) / 2:.1f}' text-anchor='middle' transform='rotate(-90 16 {(y(z_min) + y(z_max)) / 2:.1f})'>Z = x / a</text>")
    points = " ".join(f"{x(t):.1f},{y(z):.1f}" for t, z in curve)
    out.append(f"<polyline points='{points}' fill='none' stroke='#1f5fbf' stroke-width='2'/>")
    for t, z in data:
        out.append(f"<circle cx='{x(t):.1f}' cy='{y(z):.1f}' r='4.5' fill='none' stroke='#c03020' stroke-width='2'/>")
    ly = y(z_max) + 18
    out.append(f"<line x1='{x(0) + 14}' y1='{ly}' x2='{x(0) + 40}' y2='{ly}' stroke='#1f5fbf' stroke-width='2'/>")
    out.append(f"<text x='{x(0) + 46}' y='{ly + 4}'>Hetsim, scenes/dam_break.json (PBF, cpu mode)</text>")
    out.append(f"<circle cx='{x(0) + 27}' cy='{ly + 18}' r='4.5' fill='none' stroke='#c03020' stroke-width='2'/>")
    out.append(f"<text x='{x(0) + 46}' y='{ly + 22}'>Martin &amp; Moyce (1952), n² = 2, a = 2.25 in</text>")
    out.append("</svg>")
    Path(path).write_text("\n".join(out) + "\n")


def main(args):
    svg_path = None
    if args[:1] == ["--svg"]:
        svg_path, args = args[1], args[2:]
    hetsim = args[0] if len(args) > 0 else "build/hetsim"
    scene = args[1] if len(args) > 1 else "scenes/dam_break.json"
    with tempfile.TemporaryDirectory() as tmp:
        report, state = Path(tmp) / "r.json", Path(tmp) / "s.csv"
        subprocess.run([hetsim, "run", scene, "--mode", "cpu", "--steps", "1", "--report", str(report), "--quiet"],
                       check=True)
        dt = json.loads(report.read_text())["dt"]

        def front_at(T):
            steps = round(T / dimensionless_time(1.0) / dt)
            subprocess.run([hetsim, "run", scene, "--mode", "cpu", "--steps", str(steps), "--out", str(state),
                            "--quiet"], check=True)
            rows = csv.DictReader(state.open())
            return front_z((float(r["x"]), float(r["radius"])) for r in rows if r["group"] == "small"), steps

        print("| T | Z, Martin & Moyce | Z, Hetsim | difference | steps |")
        print("|---:|---:|---:|---:|---:|")
        for T, Z in data:
            z, steps = front_at(T)
            print(f"| {T} | {Z} | {z:.3f} | {(z - Z) / Z * 100:+.1f} % | {steps} |")
        if svg_path:
            curve = [(T, front_at(T)[0]) for T in [k / 10 for k in range(1, int(data[-1][0] * 10) + 2)]]
            draw(curve, svg_path)
            print(f"wrote {svg_path}")


if __name__ == "__main__":
    main(sys.argv[1:])
