#!/usr/bin/env python3
"""The dam break's surge front against Martin & Moyce (1952): runs
scenes/dam_break.json with the CLI up to each measured T and prints the
front Z = (max x + r) / a beside the measurement (docs/physics.md).

usage: scripts/dam_break_front.py [HETSIM [SCENE]]   (from the repository root)"""
import csv
import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path

hetsim = sys.argv[1] if len(sys.argv) > 1 else "build/hetsim"
scene = sys.argv[2] if len(sys.argv) > 2 else "scenes/dam_break.json"
a, g = 0.1, 9.81  # the column's width (m) in scenes/dam_break.json, and gravity
data = [tuple(map(float, row)) for row in csv.reader(
    line for line in open("tests/data/martin_moyce_1952.csv") if not line.startswith(("#", "T")))]
with tempfile.TemporaryDirectory() as tmp:
    report, state = Path(tmp) / "r.json", Path(tmp) / "s.csv"
    subprocess.run([hetsim, "run", scene, "--mode", "cpu", "--steps", "1", "--report", str(report), "--quiet"], check=True)
    dt = json.loads(report.read_text())["dt"]
    print("| T | Z, Martin & Moyce | Z, Hetsim | difference | steps |")
    print("|---:|---:|---:|---:|---:|")
    for T, Z in data:
        steps = round(T / math.sqrt(2 * g / a) / dt)
        subprocess.run([hetsim, "run", scene, "--mode", "cpu", "--steps", str(steps), "--out", str(state), "--quiet"],
                       check=True)
        front = max(float(r["x"]) + float(r["radius"]) for r in csv.DictReader(state.open()) if r["group"] == "small")
        print(f"| {T} | {Z} | {front / a:.3f} | {(front / a - Z) / Z * 100:+.1f} % | {steps} |")
