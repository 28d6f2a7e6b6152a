#!/usr/bin/env python3
"""The dam break from Python: runs scenes/dam_break.json with the hetsim
module and plots the surge front, Z = (max x + r) / a, against
T = t sqrt(2 g / a), beside Martin & Moyce's measurements (1952): what
scripts/dam_break_front.py does with the CLI (docs/physics.md), whose
definitions and data this reuses.

usage: python3 examples/dam_break.py [--mode MODE] [PNG]   (default: dam_break_front.png)"""
import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless: a PNG, no window
import matplotlib.pyplot as plt

import hetsim

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "scripts"))
from dam_break_front import data, dimensionless_time, front_z  # noqa: E402

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("png", nargs="?", default="dam_break_front.png")
parser.add_argument("--mode", default="cpu", help="hetero, gpu, cpu or reference (default cpu)")
args = parser.parse_args()

sim = hetsim.Simulation(ROOT / "scenes" / "dam_break.json", mode=args.mode)
small = sim.groups == hetsim.SMALL
T_end = data[-1][0] + 0.1
steps_per_point = max(1, round(0.05 / dimensionless_time(sim.dt)))  # a point every 0.05 of T
curve = [(0.0, front_z(zip(sim.positions[small, 0], sim.radii[small])))]
while dimensionless_time(sim.time) < T_end:
    sim.step(steps_per_point)
    curve.append((dimensionless_time(sim.time), front_z(zip(sim.positions[small, 0], sim.radii[small]))))
print(f"{sim.steps} steps of {sim.dt:.3g} s in mode {sim.mode}; front Z = {curve[-1][1]:.3f} at T = {curve[-1][0]:.2f}")

figure, axes = plt.subplots(figsize=(6, 4.2), dpi=100)
axes.plot(*zip(*curve), color="#1f5fbf", label=f"Hetsim, scenes/dam_break.json (PBF, {sim.mode} mode)")
axes.plot(*zip(*data), "o", mfc="none", color="#c03020", label="Martin & Moyce (1952), n² = 2, a = 2.25 in")
axes.set_xlabel("T = t √(2g/a)")
axes.set_ylabel("Z = x / a")
axes.set_xlim(0, T_end)
axes.grid(color="#eee")
axes.legend(loc="upper left")
figure.tight_layout()
figure.savefig(args.png)
print(f"wrote {args.png}")
