#!/usr/bin/env python3
"""The fluid against PySPH, in one run: the 2D dam break of PySPH's own
example (pysph/examples/dam_break_2d.py: a column a = 1 m wide and 2a high
in a 4a x 4a tank, its default WCSPH scheme) and Hetsim's PBF fluid on the
same geometry at the same particle spacing. For each: the surge front
Z = x/a against Martin & Moyce (1952) (tests/data/martin_moyce_1952.csv) at
their T <= 2.6, the density error at the last of those times, and the wall
time per simulated second, both on --threads threads (PySPH: its OpenMP
backend with OMP_NUM_THREADS; Hetsim: the cpu mode's pool). The two run in
turn, --repeats times, and each reports its median.

usage: bench/fluid_peer.py [--hetsim build/hetsim] [--threads 2] [--repeats 3]
                           [--spacing 0.03125] [--iterations 4] [--markdown FILE] [--no-peer]

PySPH comes from PyPI (`pip install --pre pysph`, 1.0b2 here); without it
the peer's rows say so and Hetsim's are still measured. Front: the
outermost particle's centre plus half a spacing (its extent), for both.
Density error: the mean over the fluid of max(rho / rho0 - 1, 0), the
compression (the free surface reads below rest in any SPH density), and its
maximum; Hetsim's from its report (`fluid.relative_density`), PySPH's from
its `rho` array."""
import argparse
import csv
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
A, G = 1.0, 9.81  # the column's width (m) and gravity, as in PySPH's example
TANK = 4.0        # the tank's width and height (m)


def martin_moyce():
    rows = (line for line in open(ROOT / "tests/data/martin_moyce_1952.csv") if not line.startswith(("#", "T")))
    return [tuple(map(float, r)) for r in csv.reader(rows) if float(r[0]) <= 2.6]


def hetsim_scene(spacing, iterations):
    """scenes/dam_break.json at PySPH's scale: the same fluid parameters,
    with `iterations` solver iterations a step."""
    return {
        "domain": {"min": [-0.1, -0.1], "max": [TANK + 0.1, TANK + 0.1]},
        "gravity": [0, -G],
        "material": {"stiffness": 2e5, "restitution": 0.5},
        "walls": [{"segments": [[0, 0, TANK, 0], [TANK, 0, TANK, TANK], [TANK, TANK, 0, TANK], [0, TANK, 0, 0]]}],
        "small": {
            "radius": spacing / 2,
            "density": 1000,
            "fluid": {"solver": "pbf", "viscosity": 0.1, "iterations": iterations},
            "fills": [{"rect": [0, 0, A + 0.01 * spacing, 2 * A + 0.01 * spacing], "spacing": spacing}],
        },
    }


def run_hetsim(hetsim, spacing, iterations, threads, times, tmp):
    """Front at each time (one run per time, as scripts/dam_break_front.py),
    the density at the last, and the wall time of the run to the last."""
    scene = Path(tmp) / "dam_break_pysph_scale.json"
    scene.write_text(json.dumps(hetsim_scene(spacing, iterations)))
    report, state = Path(tmp) / "r.json", Path(tmp) / "s.csv"
    base = [hetsim, "run", str(scene), "--mode", "cpu", "--threads", str(threads), "--quiet"]
    subprocess.run(base + ["--steps", "1", "--report", str(report)], check=True)
    dt = json.loads(report.read_text())["dt"]
    fronts = []
    for t in times:
        steps = round(t / dt)
        subprocess.run(base + ["--steps", str(steps), "--out", str(state), "--report", str(report)], check=True)
        xs = [float(r["x"]) for r in csv.DictReader(state.open()) if r["group"] == "small"]
        fronts.append((max(xs) + spacing / 2) / A)
    r = json.loads(report.read_text())
    density = r["fluid"]["relative_density"]
    return {"count": r["small_count"], "steps": r["steps"], "fronts": fronts,
            "compression": density["mean_compression"], "max_density": density["max"],
            "wall_s_per_sim_s": r["wall_s_per_simulated_s"]}


PYSPH_DRIVER = r'''
import json, sys, time
from pysph.examples.dam_break_2d import DamBreak2D
from pysph.solver.utils import iter_output
times, out = json.loads(sys.argv[1]), sys.argv[2]
class Peer(DamBreak2D):
    # The example's own configuration, with outputs at the measured times
    # only (calling configure_solver again would reset the rest of it).
    def configure_scheme(self):
        original = self.scheme.configure_solver
        def configure(**kw):
            kw["output_at_times"] = times
            return original(**kw)
        self.scheme.configure_solver = configure
        super().configure_scheme()
app = Peer()
start = time.perf_counter()
app.run(sys.argv[3:] + ["--tf", str(times[-1]), "--pfreq", str(10**9)])
wall = time.perf_counter() - start
# The front at each measured time (None where no output fell on it).
fronts, rho = [None] * len(times), None
for sd, fluid in iter_output(app.output_files, "fluid"):
    t = sd["t"]
    for k, target in enumerate(times):
        if fronts[k] is None and (abs(t - target) < 1e-6 * max(1.0, target) or (k == len(times) - 1 and t >= target)):
            fronts[k] = float(fluid.get("x").max())
    rho = fluid.get("rho")
json.dump({"count": int(len(rho)), "fronts": fronts, "rho": [float(v) for v in rho], "wall": wall,
           "steps": int(app.solver.count), "t_end": float(app.solver.t)}, open(out, "w"))
'''


def run_pysph(python, spacing, threads, times, tmp, warm):
    driver = Path(tmp) / "pysph_peer_driver.py"
    driver.write_text(PYSPH_DRIVER)
    out = Path(tmp) / "pysph.json"
    env = dict(os.environ, OMP_NUM_THREADS=str(threads))
    args = [python, str(driver), json.dumps(times if not warm else [times[0] * 0.05]), str(out),
            "--openmp", "--dx", str(spacing), "-d", str(Path(tmp) / "pysph_out"), "-q"]
    subprocess.run(args, check=True, env=env, cwd=tmp, stdout=subprocess.DEVNULL)
    if warm:
        return None
    r = json.loads(out.read_text())
    rho = r["rho"]
    compression = [max(v / 1000.0 - 1.0, 0.0) for v in rho]
    return {"count": r["count"], "steps": r["steps"], "fronts": [None if x is None else (x + spacing / 2) / A for x in r["fronts"]],
            "compression": sum(compression) / len(compression), "max_density": max(rho) / 1000.0,
            "wall_s_per_sim_s": r["wall"] / r["t_end"]}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--hetsim", default=str(ROOT / "build/hetsim"))
    ap.add_argument("--python", default=sys.executable, help="the Python that has pysph")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--spacing", type=float, default=0.03125, help="particle spacing, m (PySPH's --dx)")
    ap.add_argument("--iterations", type=int, default=4, help="Hetsim's pbf iterations a step (the default is 4)")
    ap.add_argument("--markdown", help="also write the table to FILE")
    ap.add_argument("--no-peer", action="store_true")
    o = ap.parse_args()
    for name, value in (("--threads", o.threads), ("--repeats", o.repeats)):
        if value < 1:
            sys.exit(f"fluid_peer.py: {name} must be at least 1, got {value}")
    if not 1 <= o.iterations <= 100:
        sys.exit(f"fluid_peer.py: --iterations must be in [1, 100], got {o.iterations}")
    if not (o.spacing > 0.005 and o.spacing < 0.2):
        sys.exit(f"fluid_peer.py: --spacing must be in (0.005, 0.2) m, got {o.spacing}")
    data = martin_moyce()
    times = [T / math.sqrt(2 * G / A) for T, _ in data]
    peer = not o.no_peer
    if peer and subprocess.run([o.python, "-c", "import pysph"], capture_output=True).returncode != 0:
        print(f"fluid_peer.py: {o.python} has no pysph (pip install --pre pysph); measuring Hetsim alone")
        peer = False
    with tempfile.TemporaryDirectory() as tmp:
        if peer:  # PySPH compiles its kernels on the first run: not timed
            run_pysph(o.python, o.spacing, o.threads, times, tmp, warm=True)
        runs = {"hetsim": [], "pysph": []}
        for k in range(o.repeats):
            runs["hetsim"].append(run_hetsim(o.hetsim, o.spacing, o.iterations, o.threads, times, tmp))
            if peer:
                runs["pysph"].append(run_pysph(o.python, o.spacing, o.threads, times, tmp, warm=False))
            print(f"round {k + 1}/{o.repeats}: hetsim {runs['hetsim'][-1]['wall_s_per_sim_s']:.2f} s/sim s" +
                  (f", pysph {runs['pysph'][-1]['wall_s_per_sim_s']:.2f} s/sim s" if peer else ""), flush=True)
    lines = [f"Dam break at PySPH's scale (a = {A} m, 2a high, {TANK} m tank), spacing {o.spacing} m, "
             f"{o.threads} threads, median of {o.repeats} rounds (`bench/fluid_peer.py`).", "",
             f"| | Hetsim (PBF, {o.iterations} iterations, cpu mode) | PySPH 1.0b2 (WCSPH, OpenMP) |", "|---|---:|---:|"]

    def med(name, key):
        return statistics.median(r[key] for r in runs[name])

    def cell(name, fmt, key):
        return fmt.format(med(name, key)) if runs[name] else "-"

    lines.append(f"| fluid particles | {runs['hetsim'][0]['count']:,} | " +
                 (f"{runs['pysph'][0]['count']:,}" if peer else "-") + " |")
    lines.append(f"| steps to T = {data[-1][0]} | {runs['hetsim'][0]['steps']:,} | " +
                 (f"{runs['pysph'][0]['steps']:,}" if peer else "-") + " |")
    for j, (T, Z) in enumerate(data):
        row = f"| front Z at T = {T} (Martin & Moyce: {Z}) |"
        for name in ("hetsim", "pysph"):
            zs = [r["fronts"][j] for r in runs[name] if len(r["fronts"]) > j and r["fronts"][j] is not None]
            if zs:
                z = statistics.median(zs)
                row += f" {z:.3f} ({(z - Z) / Z * 100:+.1f} %) |"
            else:
                row += " - |"
        lines.append(row)
    lines.append(f"| mean compression at T = {data[-1][0]} | {cell('hetsim', '{:.3%}', 'compression')} | "
                 f"{cell('pysph', '{:.3%}', 'compression')} |")
    lines.append(f"| largest rho / rho0 | {cell('hetsim', '{:.4f}', 'max_density')} | "
                 f"{cell('pysph', '{:.4f}', 'max_density')} |")
    lines.append(f"| wall s per simulated s | {cell('hetsim', '{:.2f}', 'wall_s_per_sim_s')} | "
                 f"{cell('pysph', '{:.2f}', 'wall_s_per_sim_s')} |")
    if peer:
        lines.append(f"| PySPH / Hetsim, wall per simulated s | | "
                     f"{med('pysph', 'wall_s_per_sim_s') / med('hetsim', 'wall_s_per_sim_s'):.1f}x |")
    text = "\n".join(lines)
    print(text)
    if o.markdown:
        Path(o.markdown).write_text(text + "\n")


if __name__ == "__main__":
    main()
