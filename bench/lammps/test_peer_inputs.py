#!/usr/bin/env python3
"""CTest `bench.lammps_peer_inputs`: what bench/lammps/peer.py gives LAMMPS,
without LAMMPS. A dry run on the 1,000-disk wave machine, then checks that the
data file holds Hetsim's disks (count, positions, diameters) with Hetsim's
areal masses, and that the input carries Hetsim's dt and the mapped law
(Kt = 2/7 Kn, gammat = gamman / 2, the scene's mu). Then the tank-frame
transform against its inverse, and the per-round ratios of the tables.

usage: test_peer_inputs.py --hetsim build/hetsim --bench-suite build/bench_suite"""
import argparse
import dataclasses
import json
import math
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import peer  # noqa: E402

COUNT = 1000


def check(condition, message):
    if not condition:
        raise AssertionError(message)


def read_data_atoms(path):
    lines = Path(path).read_text().splitlines()
    header = {line.split()[1]: int(line.split()[0]) for line in lines if line.endswith((" atoms", " atom types"))}
    start = lines.index("Atoms # sphere") + 2
    atoms = []
    for line in lines[start:]:
        if not line.strip():
            break
        i, t, diameter, density, x, y, _ = line.split()
        atoms.append((int(i), int(t), float(diameter), float(density), float(x), float(y)))
    return header, atoms


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--hetsim", required=True)
    ap.add_argument("--bench-suite", required=True)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="peer_inputs_") as out:
        # --settle-time 0: LAMMPS starts from the scene as Hetsim loads it, so the positions compare exactly.
        status = peer.main(["--sizes", str(COUNT), "--dry-run", "--settle-time", "0", "--out", out,
                            "--hetsim", args.hetsim, "--bench-suite", args.bench_suite])
        check(status == 0, f"peer.py --dry-run exited {status}")
        work = Path(out) / f"timing_{COUNT}"
        scene = json.loads((work / "scene.json").read_text())
        hetsim = peer.read_hetsim_csv(work / "initial.csv")
        header, atoms = read_data_atoms(work / "wave.data")
        check(header["atoms"] == len(atoms) == len(hetsim), f"atoms: header {header['atoms']}, "
              f"listed {len(atoms)}, Hetsim {len(hetsim)}")
        check(sum(h["group"] == "small" for h in hetsim) == COUNT, "the small-disk count is not the size asked for")
        density = {"small": scene["small"]["density"], "large": scene["large"]["density"]}
        for (i, t, diameter, rho, x, y), h in zip(atoms, hetsim):
            check(t == (1 if h["group"] == "small" else 2), f"atom {i}: type {t} for a {h['group']} disk")
            check(diameter == 2 * h["radius"] and x == h["x"] and y == h["y"], f"atom {i}: not Hetsim's disk {h}")
            # LAMMPS's read_data: mass = 4/3 pi r^3 density; Hetsim's: areal density pi r^2.
            lammps_mass = 4.0 / 3.0 * math.pi * (diameter / 2) ** 3 * rho
            hetsim_mass = density[h["group"]] * math.pi * h["radius"] ** 2
            check(abs(lammps_mass - hetsim_mass) <= 1e-12 * hetsim_mass, f"atom {i}: mass {lammps_mass} != {hetsim_mass}")

        text = (work / "in.timing_spring").read_text()
        command = {line.split()[0]: line.split() for line in text.splitlines() if line.strip()}  # the last of each
        dt = json.loads((work / "initial_report.json").read_text())["dt"]
        check(float(command["timestep"][1]) == dt, "the input's timestep is not Hetsim's dt")
        check(command["pair_style"][1] == "gran/hooke/history", f"pair_style {command['pair_style']}")
        kn, kt, gn, gt, mu, dampflag = map(float, command["pair_style"][2:8])
        check(kn == scene["material"]["stiffness"], f"Kn {kn}")
        check(abs(kt - 2.0 / 7.0 * kn) <= 1e-12 * kn and gt == gn / 2 and mu == scene["material"]["friction"],
              f"Kt {kt}, gammat {gt} for gamman {gn}, mu {mu}")
        # gamman m_eff = Hetsim's dashpot of two small disks (docs/physics.md: 2 zeta' sqrt(k m_eff)).
        constants = json.loads((work / "constants.json").read_text())
        m_pair = density["small"] * math.pi * constants["small_radius"] ** 2 / 2
        zeta_calibrated = constants["contact"]["zeta_calibrated"]
        check(abs(gn * m_pair - 2 * zeta_calibrated * math.sqrt(kn * m_pair)) <= 1e-9 * gn * m_pair,
              f"gamman {gn}: not Hetsim's damping of two small disks")
        check("xplane" in text and "yplane" in text and "nve/sphere disc" in text, "walls or the disc integration missing")

    tank = peer.Tank(-1.0, 1.0, -0.5, 0.5, 15.0, 4.0)
    disk = peer.Disk("small", 0.3, -0.2, 0.005, 0.08, vx=0.1, vy=-0.4, omega=2.0)
    moved = tank.to_tank_frame(disk, 0.7)
    angle, rate = tank.angle(0.7)
    c, s = math.cos(angle), math.sin(angle)
    # Back to the world: p = R(a) p_tank, v = R(a) (v_tank + a' z x p_tank).
    vx_t, vy_t = moved.vx - rate * moved.y, moved.vy + rate * moved.x
    back = dataclasses.replace(moved, x=c * moved.x - s * moved.y, y=s * moved.x + c * moved.y,
                               vx=c * vx_t - s * vy_t, vy=s * vx_t + c * vy_t, omega=moved.omega + rate)
    for name in ("x", "y", "vx", "vy", "omega"):
        check(abs(getattr(back, name) - getattr(disk, name)) < 1e-12, f"tank frame: {name} does not come back")

    # The ratios are per round: a round where the machine was slow for both
    # codes weighs like any other, and best against best takes each code's
    # fastest configuration of that round.
    rows = [{"size": 10, "config": "hetsim cpu 1 thread", "rounds_ms": [2.0, 4.0, 2.0]},
            {"size": 10, "config": "hetsim cpu 2 threads", "rounds_ms": [1.0, 3.0, 1.5]},
            {"size": 10, "config": "hetsim hetero", "rounds_ms": [5.0, 2.0, 5.0]},
            {"size": 10, "config": "lammps multi 1 rank", "rounds_ms": [3.0, 8.0, 3.0]},
            {"size": 10, "config": "lammps multi 2 ranks", "rounds_ms": [2.0, 6.0, 1.5]},
            {"size": 20, "config": "hetsim cpu 2 threads", "rounds_ms": [1.0]},
            {"size": 20, "config": "lammps multi 2 ranks", "rounds_ms": []}]  # LAMMPS not run: no ratio
    for r in rows:  # the fields summarise() adds
        r["particles"] = r["size"]
        if r["rounds_ms"]:
            r["ms_per_step"] = sorted(r["rounds_ms"])[len(r["rounds_ms"]) // 2]
            r["particle_steps_per_s"] = r["size"] / (r["ms_per_step"] * 1e-3)
        else:
            r["note"] = "not run"
    got = {(r["size"], r["pair"]): r for r in peer.ratios(rows)}
    check(sorted(got) == [(10, "best against best"), (10, "lammps multi 1 rank against hetsim cpu 1 thread"),
                          (10, "lammps multi 2 ranks against hetsim cpu 2 threads")], f"ratio pairs {sorted(got)}")
    best = got[(10, "best against best")]
    check(best["per_round"] == [2.0, 3.0, 1.0] and best["median"] == 2.0, f"best against best {best}")
    check(got[(10, "lammps multi 1 rank against hetsim cpu 1 thread")]["per_round"] == [1.5, 2.0, 1.5],
          "1 rank against 1 thread")
    check("| 10 | best against best | 2.00 | 2.00, 3.00, 1.00 |" in peer.markdown(rows, [], "header"),
          "the ratio table is not in the Markdown")
    print("peer.py's LAMMPS inputs: Hetsim's disks, masses, dt and law; its per-round ratios")
    return 0


if __name__ == "__main__":
    sys.exit(main())
