#!/usr/bin/env python3
"""What the neighbour lists cost and save, timed (issue 18): each mode at
each skin (small.neighbour_skin, in small radii; 0: the grid every step;
"default": the field left out, each mode's own choice) on
the same settled state of a scene, in alternating rounds, so a busy moment
hits every configuration alike.

The state is the scene after --settle steps in the cpu mode, saved as a
checkpoint; every run resumes it (the skin does not enter the checkpoint's
scene identity: it changes the cost, not the bits) and times --steps steps
with `hetsim run --report`. Prints, per mode and skin, the median over the
rounds of each run's median ms a step, the median over the rounds of the
ratio to the same round's skin-0 run, and the list builds; the same for the
oneTBB pool's large-particle phases (large_large + large_small of the
report's phase_ms, where the pool's lists work), with the pool's list
builds; checks that every configuration ends in the same bits (the CSVs'
hash).

usage: python3 bench/neighbour_lists.py [--scene scenes/wavemachine.json] [--settle 3600] [--steps 1000]
           [--modes cpu,gpu,hetero] [--skins 0,0.4,1,2] [--rounds 5] [--markdown FILE]
"""
import argparse
import hashlib
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def name(skin):
    return skin if skin == "default" else f"{skin:g} r"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scene", default=str(ROOT / "scenes/wavemachine.json"))
    ap.add_argument("--hetsim", default=str(ROOT / "build/hetsim"))
    ap.add_argument("--settle", type=int, default=3600, help="steps before the timed ones (cpu mode)")
    ap.add_argument("--steps", type=int, default=1000, help="timed steps per run")
    ap.add_argument("--modes", default="cpu,gpu,hetero")
    ap.add_argument("--skins", default="0,0.4,1,2")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--markdown", help="also write the table here")
    args = ap.parse_args()
    modes = args.modes.split(",")
    try:
        skins = [s if s == "default" else float(s) for s in args.skins.split(",")]
    except ValueError:
        sys.exit(f"neighbour_lists: --skins {args.skins}: give numbers (small radii) or 'default'")
    if 0.0 not in skins:
        sys.exit("neighbour_lists: --skins must include 0 (the baseline)")
    scene = json.loads(Path(args.scene).read_text())
    if "fluid" in scene.get("small", {}):
        sys.exit(f"neighbour_lists: {args.scene} is a fluid; the lists are the grains'")
    with tempfile.TemporaryDirectory() as work:
        work = Path(work)
        files = {}
        for skin in skins:
            scene["small"].pop("neighbour_skin", None)
            if skin != "default":
                scene["small"]["neighbour_skin"] = skin
            files[skin] = work / f"skin_{skin}.json"
            files[skin].write_text(json.dumps(scene))
        checkpoint = work / "settled.ckpt"
        subprocess.run([args.hetsim, "run", str(files[0.0]), "--steps", str(args.settle), "--mode", "cpu",
                        "--checkpoint", str(checkpoint), "--quiet"], check=True)
        ms, pool_ms, builds, pool_builds, hashes = {}, {}, {}, {}, {}
        for round_index in range(args.rounds):
            for mode in modes:
                for skin in skins:
                    report, out = work / "report.json", work / "out.csv"
                    subprocess.run([args.hetsim, "run", str(files[skin]), "--steps", str(args.settle + args.steps),
                                    "--mode", mode, "--resume", str(checkpoint), "--report", str(report),
                                    "--out", str(out), "--quiet"], check=True)
                    r = json.loads(report.read_text())
                    ms.setdefault((mode, skin), []).append(r["step_ms"]["median"])
                    builds[(mode, skin)] = r["neighbour_list_builds"]
                    pool_ms.setdefault((mode, skin), []).append(r["phase_ms"].get("large_large", 0.0) +
                                                                r["phase_ms"].get("large_small", 0.0))
                    pool_builds[(mode, skin)] = r.get("large_list_builds", 0)
                    hashes[(mode, skin)] = hashlib.sha256(out.read_bytes()).hexdigest()
                    print(f"round {round_index + 1} {mode:7s} skin {name(skin):>7s}: {r['step_ms']['median']:.3f} ms, "
                          f"{r['neighbour_list_builds']} builds", flush=True)
    rows = ["| mode | skin | ms a step (median of rounds) | against skin 0 (median of per-round ratios) | "
            "list builds in the steps | rebuilt every (steps) | pool's large phases, ms | against skin 0 | "
            "pool's list builds |",
            "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for mode in modes:
        for skin in skins:
            ratios = [a / b for a, b in zip(ms[(mode, skin)], ms[(mode, 0.0)])]
            b = builds[(mode, skin)]
            pool = pool_ms[(mode, skin)]
            pool_ratios = [a / b for a, b in zip(pool, pool_ms[(mode, 0.0)]) if b > 0]
            pool_ratio = f"{statistics.median(pool_ratios):.3f}" if pool_ratios else "-"
            rows.append(f"| {mode} | {name(skin)} | {statistics.median(ms[(mode, skin)]):.3f} | "
                        f"{statistics.median(ratios):.3f} | {b} | {args.steps / b if b else float('inf'):.1f} | "
                        f"{statistics.median(pool):.3f} | {pool_ratio} | {pool_builds[(mode, skin)]} |")
    same = len(set(hashes.values())) == 1
    table = "\n".join(rows)
    print(table)
    print("every configuration ends in the same bits" if same else "THE CONFIGURATIONS DIFFER: " + str(hashes))
    if args.markdown:
        scene_name = Path(args.scene).resolve()
        scene_name = scene_name.relative_to(ROOT) if scene_name.is_relative_to(ROOT) else scene_name
        Path(args.markdown).write_text(
            f"`python3 bench/neighbour_lists.py --scene {scene_name} --settle {args.settle} --steps {args.steps} "
            f"--modes {args.modes} --skins {args.skins} --rounds {args.rounds}`\n\n{table}\n\n"
            + ("Every configuration ended in the same bits.\n" if same else "The configurations differed.\n"))
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
