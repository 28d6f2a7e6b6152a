#!/usr/bin/env python3
"""LAMMPS as the peer of the benchmark suite: the scaled wave machine
(bench/suite_scenes.h, `bench_suite --write-scene N FILE`) timed in Hetsim and
in LAMMPS (`pair_style gran/hooke/history`, 2D), from the same disks with the
same contact constants and dt, in one run of alternating rounds.

For each size N (small disks; about 1 % large ones beside them):

* the scene comes from `bench_suite --write-scene`, its exact initial disks
  from `hetsim run SCENE --steps 0 --out CSV`, and Hetsim's dt from that
  run's report;
* LAMMPS gets the same disks, radii and masses (areal: m = density pi r^2,
  docs/physics.md), k, the damping from e, mu, Kt = 2/7 k and gammat =
  gamman / 2 through bench/lammps/crosscheck.py's mapping
  (`lammps_constants`, variant `spring`), and the tank's four walls as
  `fix wall/gran` planes;
* the rocking: LAMMPS cannot rock a box of wall/gran planes, so its tank stands
  still and gravity turns instead, as it does in the tank's frame. That
  omits the frame's fictitious forces (Euler, centrifugal, Coriolis), so the
  LAMMPS bed does not move exactly as Hetsim's; the step's cost is what is
  compared (bench/lammps/README.md has their size);
* the start: from the scene's lattice the disks fall free with almost no
  contacts, so Hetsim first runs --settle-time (0.05 s) and LAMMPS starts
  from that state, turned into the tank's frame;
* timing: per size, both codes take the same warm-up steps and then the same
  timed steps. Hetsim runs the warm-up once into a checkpoint and each timed
  run resumes from it (the report's median step_ms, of the timed steps only);
  LAMMPS runs `run WARMUP` then `run STEPS` and the second run's `Loop time`
  counts (nothing subtracted). Within a round every configuration runs once,
  in turn; the table has the median over the rounds.

--check-work settles the wave machine without its rocking (the static tank)
for 1 s in both codes and compares the bed's height and the kinetic energy
at 0.1, 0.25, 0.5 and 1 s.

Python 3.11, standard library only. bench/lammps/README.md, "The benchmark
suite's peer", has the commands and the numbers.

usage: bench/lammps/peer.py [--sizes 10000,50000,200000,1000000] [--repeats 3] [--warmup N] [--steps N]
           [--settle-time 0.05] [--hetsim-configs cpu:1,cpu:2,hetero] [--lammps-ranks 1,2]
           [--lammps-laws spring,pairwise] [--lammps-neighbor bin|multi]
           [--check-work [--check-sizes 10000,50000] [--check-laws spring,pairwise] [--check-scatter]]
           [--no-timing] [--markdown FILE] [--json FILE] [--out DIR] [--dry-run]"""
import argparse
import copy
import dataclasses
import json
import math
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import crosscheck  # noqa: E402  (bench/lammps/crosscheck.py: the constants' mapping)

cc = crosscheck.cc  # scripts/column_collapse.py: damping from e, as host/physics.cpp derives it
ROOT = crosscheck.ROOT
DEFAULT_STEPS_PER_CONTACT = 50.0  # host/physics.h, kDefaultStepsPerContact: dt = t_c / 50
CHECK_TIMES = (0.1, 0.25, 0.5, 1.0)  # s: when --check-work compares the kinetic energy
LAMMPS_VARIANT = "spring"  # crosscheck.py's gran/hooke/history with Kt = 2/7 Kn, gammat = gamman / 2


# --------------------------------------------------------------------------
# The scene and its disks
# --------------------------------------------------------------------------

@dataclass
class Disk:
    group: str  # "small" | "large"
    x: float
    y: float
    radius: float
    mass: float  # Hetsim's areal mass, density pi r^2
    vx: float = 0.0
    vy: float = 0.0
    omega: float = 0.0


@dataclass
class Tank:
    """The axis-aligned box of the scene's one wall group, and its rocking about the pivot."""
    x_lo: float
    x_hi: float
    y_lo: float
    y_hi: float
    rotation_amplitude_deg: float  # 0: static
    period: float

    def angle(self, t):
        """The tank's angle at t, A sin(2 pi t / T) (docs/physics.md, "Walls"), and its rate."""
        a, w = math.radians(self.rotation_amplitude_deg), 2.0 * math.pi / self.period
        return a * math.sin(w * t), a * w * math.cos(w * t)

    def omitted_frame_acceleration(self, t):
        """The largest fictitious acceleration (centrifugal and Euler; Coriolis
        aside, as it scales with the disks' speed) at the tank's corners at t, in
        the tank's frame: what rotating gravity instead of the tank leaves out."""
        a, w = math.radians(self.rotation_amplitude_deg), 2.0 * math.pi / self.period
        rate, accel = a * w * math.cos(w * t), -a * w * w * math.sin(w * t)
        r = math.hypot(max(-self.x_lo, self.x_hi), max(-self.y_lo, self.y_hi))
        return r * math.hypot(rate * rate, accel)

    def to_tank_frame(self, disk, t):
        """A disk of the world frame (Hetsim's) at t in the tank's frame (LAMMPS's):
        position R(-a) p, velocity R(-a) v - a' z x p_tank, spin omega - a'."""
        angle, rate = self.angle(t)
        c, s = math.cos(angle), math.sin(angle)
        x, y = c * disk.x + s * disk.y, -s * disk.x + c * disk.y
        vx, vy = c * disk.vx + s * disk.vy + rate * y, -s * disk.vx + c * disk.vy - rate * x
        return dataclasses.replace(disk, x=x, y=y, vx=vx, vy=vy, omega=disk.omega - rate)


@dataclass
class SmallDiskParams:
    """What crosscheck.lammps_constants and column_collapse.contact_constants read
    from a parameter set (column_collapse.Params), for the wave machine's small
    disks. gran/hooke/history has one gamman for every pair, so the damping is
    mapped exactly at the pair of two small disks, which carries all but a few
    per cent of the contacts (the large disks are about 1 % of the count)."""
    r_mean: float
    density: float
    stiffness: float
    restitution: float
    friction: float
    steps_per_contact: float = DEFAULT_STEPS_PER_CONTACT

    def k(self):
        return self.stiffness

    def mass(self, r):
        return self.density * math.pi * r * r


def write_scene(bench_suite, count, path):
    run_checked([str(bench_suite), "--write-scene", str(count), str(path)], what="bench_suite --write-scene")
    return json.loads(Path(path).read_text())


def static_variant(scene):
    """The same scene with its walls standing still (no `motion`): --check-work's settling tank."""
    still = copy.deepcopy(scene)
    for group in still["walls"]:
        group.pop("motion", None)
    return still


def tank_of(scene):
    """The tank: one wall group of four axis-aligned segments, rocking (or not) about (0, 0)."""
    if len(scene["walls"]) != 1:
        raise ValueError(f"expected one wall group (the tank), found {len(scene['walls'])}")
    group = scene["walls"][0]
    xs = [v for s in group["segments"] for v in (s[0], s[2])]
    ys = [v for s in group["segments"] for v in (s[1], s[3])]
    for s in group["segments"]:
        if s[0] != s[2] and s[1] != s[3]:
            raise ValueError(f"tank segment {s} is not axis-aligned: LAMMPS's wall/gran planes cannot follow it")
    motion = group.get("motion", {})
    unsupported = {k: v for k, v in motion.items() if k not in ("pivot", "rotation_amplitude_deg", "period")}
    if unsupported or any(motion.get("pivot", [0, 0])):
        raise ValueError(f"only a rocking about (0, 0) is emulated, not {motion}")
    return Tank(min(xs), max(xs), min(ys), max(ys), float(motion.get("rotation_amplitude_deg", 0.0)),
                float(motion.get("period", 1.0)))


def hetsim_disks(hetsim, scene_path, scene, work, name, steps=0, extra=()):
    """Hetsim's disks after `steps` steps (0: the scene as loaded, its fills
    placed) and its report (dt, time): `hetsim run SCENE --steps N --out CSV`.
    Masses are Hetsim's, density pi r^2 with the group's areal density
    (docs/physics.md)."""
    csv_path = work / f"{name}.csv"
    report = hetsim_run(hetsim, scene_path, steps, work, name, ["--out", str(csv_path), *extra])
    density = {"small": float(scene["small"]["density"]), "large": float(scene["large"]["density"])}
    disks = []
    for row in read_hetsim_csv(csv_path):
        r = row["radius"]
        disks.append(Disk(row["group"], row["x"], row["y"], r, density[row["group"]] * math.pi * r * r,
                          row["vx"], row["vy"], row["angular_velocity"]))
    return disks, report


def read_hetsim_csv(path):
    lines = Path(path).read_text().splitlines()
    names = lines[0].split(",")
    rows = []
    for line in lines[1:]:
        values = line.split(",")
        row = {n: (v if n == "group" else float(v)) for n, v in zip(names, values)}
        rows.append(row)
    return rows


def contact_constants(scene, disks, hetsim_dt):
    """crosscheck.py's LAMMPS constants (variant `spring`) from the scene's
    material, with Hetsim's own dt. column_collapse.contact_constants derives
    dt as host/physics.cpp does (t_c / 50 of the lightest pair), and the two
    must agree: a mismatch means the mapping no longer follows the code."""
    small_radius = next(d.radius for d in disks if d.group == "small")
    m = scene["material"]
    # The mapping is the default law's: the tangential spring, k_t = 2/7 k, c_t = c / 2, no rolling resistance.
    other = {k: v for k, v in m.items() if k not in ("stiffness", "restitution", "friction")
             and (k, v) not in (("tangential", "spring"), ("tangential_stiffness_ratio", 2.0 / 7.0),
                                ("tangential_damping_ratio", 0.5), ("rolling_friction", 0))}
    if other:
        raise ValueError(f"material fields {other}: the LAMMPS mapping covers only the default contact law")
    params = SmallDiskParams(r_mean=small_radius, density=float(scene["small"]["density"]),
                             stiffness=float(m["stiffness"]), restitution=float(m["restitution"]),
                             friction=float(m["friction"]))
    lightest_small = params.mass(small_radius)
    if any(d.mass < lightest_small for d in disks if d.group == "large"):
        raise ValueError("a large disk is lighter than a small one: the lightest pair is not two small disks")
    contact = cc.contact_constants(params, [small_radius, small_radius])
    if abs(contact.dt - hetsim_dt) > 1e-6 * hetsim_dt:
        raise ValueError(f"dt: column_collapse.contact_constants gives {contact.dt!r}, Hetsim {hetsim_dt!r}")
    contact = dataclasses.replace(contact, dt=hetsim_dt)
    return params, contact, lammps_constants(params, contact, LAMMPS_VARIANT)


def lammps_constants(params, contact, variant):
    return crosscheck.lammps_constants(params, contact, variant) | {"variant": variant}


# --------------------------------------------------------------------------
# LAMMPS input
# --------------------------------------------------------------------------

def lammps_density(disk):
    """read_data's density column gives mass = 4/3 pi r^3 density for atom_style
    sphere, in 2D too (LAMMPS 20220106): the density that gives Hetsim's areal
    mass. (crosscheck.py sets each mass with `set atom`, which is quadratic in
    the atom count; this is exact and costs nothing.)"""
    return disk.mass / (4.0 / 3.0 * math.pi * disk.radius ** 3)


def write_lammps_data(disks, tank, path):
    """Type 1: small disks, type 2: large ones (one pair_coeff for both: the
    types only name the groups). The box is the tank and a margin. The disks'
    velocities and spins too, when they move."""
    margin = 0.05 * (tank.x_hi - tank.x_lo)
    with open(path, "w") as f:
        f.write(f"The wave machine from bench/lammps/peer.py: {len(disks)} disks\n\n")
        f.write(f"{len(disks)} atoms\n2 atom types\n\n")
        f.write(f"{tank.x_lo - margin!r} {tank.x_hi + margin!r} xlo xhi\n")
        f.write(f"{tank.y_lo - margin!r} {tank.y_hi + margin!r} ylo yhi\n-0.5 0.5 zlo zhi\n\n")
        f.write("Atoms # sphere\n\n")
        for i, d in enumerate(disks, 1):
            f.write(f"{i} {1 if d.group == 'small' else 2} {2 * d.radius!r} {lammps_density(d)!r} {d.x!r} {d.y!r} 0.0\n")
        if any(d.vx or d.vy or d.omega for d in disks):
            f.write("\nVelocities\n\n")
            for i, d in enumerate(disks, 1):
                f.write(f"{i} {d.vx!r} {d.vy!r} 0.0 0.0 0.0 {d.omega!r}\n")


def lammps_preamble(scene, tank, small_radius, constants, contact, data_name, start_time=0.0, neighbor_style="bin"):
    """Everything but the runs: the disks, the law, the walls, gravity (turning
    with the tank's angle when it rocks; LAMMPS's time 0 is Hetsim's
    start_time), the integration. The law is crosscheck.py's `spring`
    (gran/hooke/history: one gamman for every pair) or `pairwise` (pair
    granular, damping tsuji: the dashpot scales as sqrt(m_eff) for every pair
    and wall, as Hetsim's does)."""
    c = constants
    if c["style"] == "granular":
        law = (f"hooke {c['kn']!r} {c['tsuji_damp']!r} tangential linear_history {c['kt']!r} {c['xgammat']!r} "
               f"{c['xmu']!r} damping tsuji")
        pair = f"pair_style granular\npair_coeff * * {law}"
        wall = f"granular {law}"
    else:
        pair = (f"pair_style gran/hooke/history {c['kn']!r} {c['kt']!r} {c['gamman']!r} {c['gammat']!r} {c['xmu']!r} 1"
                "\npair_coeff * *")
        wall = f"hooke/history {c['kn']!r} {c['kt']!r} {c['gamman_wall']!r} {c['gammat_wall']!r} {c['xmu']!r} 1"
    gx, gy = scene["gravity"]
    g = math.hypot(gx, gy)
    if tank.rotation_amplitude_deg:
        # The tank's angle a(t) = A sin(2 pi t / T) (docs/physics.md, "Walls"); in its frame the
        # gravity vector is R(-a) g.
        gravity = (f"variable tilt equal {math.radians(tank.rotation_amplitude_deg)!r}*"
                   f"sin(2*PI*(time+{start_time!r})/{tank.period!r})\n"
                   f"variable gx equal ({gx / g!r})*cos(v_tilt)+({gy / g!r})*sin(v_tilt)\n"
                   f"variable gy equal -({gx / g!r})*sin(v_tilt)+({gy / g!r})*cos(v_tilt)\n"
                   f"fix gravity all gravity {g!r} vector v_gx v_gy 0.0")
    else:
        gravity = f"fix gravity all gravity {g!r} vector {gx / g!r} {gy / g!r} 0.0"
    return f"""# Generated by bench/lammps/peer.py: the constants are crosscheck.py's mapping (variant {c['variant']})
{crosscheck.lammps_preamble(data_name)}
# A skin of half a small radius, rebuilt when a disk moved half of it: LAMMPS's usual settings. With
# "bin", the bins are sized for the largest pair (two large disks); "multi" bins each type by its own.
neighbor {0.5 * small_radius!r} {neighbor_style}
neigh_modify delay 0 every 1 check yes
{pair}
timestep {contact.dt!r}
fix integrate all nve/sphere disc
{gravity}
fix tank_x all wall/gran {wall} xplane {tank.x_lo!r} {tank.x_hi!r}
fix tank_y all wall/gran {wall} yplane {tank.y_lo!r} {tank.y_hi!r}
fix twod all enforce2d
compute ke_translation all ke
compute disc all property/atom radius omegaz
# compute erotate/sphere takes a sphere's inertia (2/5 m r^2); a disc's is 1/2 m r^2
variable rotation_atom atom 0.25*mass*c_disc[1]*c_disc[1]*c_disc[2]*c_disc[2]
compute ke_rotation all reduce sum v_rotation_atom
thermo_style custom step time atoms c_ke_translation c_ke_rotation
thermo_modify norm no lost error
"""


def write_timing_input(path, preamble, warmup, steps):
    Path(path).write_text(preamble + f"""thermo {max(1, warmup + steps)}
run {warmup}
run {steps}
""")


def write_settle_input(path, preamble, step_marks, dump_name):
    """Runs to each step of `step_marks` and prints the kinetic energy there
    (LAMMPS_KE STEP TRANSLATION ROTATION); the last state goes to dump_name."""
    text = preamble + "thermo 1000\n"
    done = 0
    for mark in step_marks:
        text += f"run {mark - done}\nprint \"LAMMPS_KE {mark} $(c_ke_translation:%.10g) $(c_ke_rotation:%.10g)\"\n"
        done = mark
    text += f"write_dump all custom {dump_name} id type x y radius modify sort id format float %.9g\n"
    Path(path).write_text(text)


def lammps_command(lmp, ranks):
    """mpirun -np RANKS lmp (without binding: the machine may be shared, and a
    rank pinned to a busy core would wait), or plain lmp without mpirun."""
    mpirun = shutil.which("mpirun")
    if mpirun is None:
        if ranks > 1:
            raise RuntimeError(f"mpirun not found on PATH: cannot run LAMMPS on {ranks} ranks")
        return [lmp]
    root = ["--allow-run-as-root", "--oversubscribe"] if os.geteuid() == 0 else []
    return [mpirun, *root, "--bind-to", "none", "-np", str(ranks), lmp]


def run_lammps(lmp, ranks, work, input_name, log_name):
    cmd = lammps_command(lmp, ranks) + ["-in", input_name, "-log", log_name, "-screen", "none"]
    env = dict(os.environ, OMP_NUM_THREADS="1")  # one thread a rank: the ranks are the parallelism
    res = subprocess.run(cmd, cwd=work, capture_output=True, text=True, env=env)
    log_path = Path(work) / log_name
    log = log_path.read_text(errors="replace") if log_path.exists() else ""
    if res.returncode != 0 or "ERROR" in log:
        tail = "\n".join((log + res.stdout + res.stderr).splitlines()[-30:])
        raise RuntimeError(f"LAMMPS failed ({' '.join(cmd)} in {work}, exit {res.returncode}); the log's tail:\n{tail}")
    return log


def loop_times(log):
    """[(seconds, ranks, steps, atoms)] of every `Loop time` line of a LAMMPS log."""
    pattern = r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms"
    return [(float(s), int(p), int(n), int(a)) for s, p, n, a in re.findall(pattern, log)]


# --------------------------------------------------------------------------
# Hetsim runs
# --------------------------------------------------------------------------

@dataclass
class HetsimConfig:
    mode: str
    threads: int | None  # None: the mode's default (all cores)

    @property
    def label(self):
        return f"hetsim {self.mode}" + (f" {self.threads} thread{'s' * (self.threads != 1)}" if self.threads else "")

    def args(self):
        return ["--mode", self.mode] + (["--threads", str(self.threads)] if self.threads else [])


def parse_hetsim_configs(text):
    configs = []
    for item in filter(None, text.split(",")):
        mode, _, threads = item.partition(":")
        configs.append(HetsimConfig(mode, int(threads) if threads else None))
    return configs


def hetsim_run(hetsim, scene_path, steps, work, name, extra=()):
    report = Path(work) / f"{name}_report.json"
    run_checked([str(hetsim), "run", str(scene_path), "--steps", str(steps), "--report", str(report), "--quiet",
                 *extra], what=f"hetsim run ({name})")
    result = json.loads(report.read_text())
    if result["status"] != "ok":
        raise RuntimeError(f"hetsim run ({name}) ended with status {result['status']}: {report}")
    return result


def run_checked(cmd, what, cwd=None):
    res = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    if res.returncode != 0:
        tail = "\n".join((res.stdout + res.stderr).splitlines()[-30:])
        raise RuntimeError(f"{what} failed ({' '.join(cmd)}, exit {res.returncode}):\n{tail}")
    return res


# --------------------------------------------------------------------------
# One size: set-up, then the timing rounds
# --------------------------------------------------------------------------

@dataclass
class Prepared:
    count: int  # small disks asked for
    disks: list  # LAMMPS's start: the tank's frame
    scene_path: Path
    work: Path
    dt: float
    constants: dict
    contact: object
    settle_steps: int  # Hetsim's steps before LAMMPS's start (its checkpoint settle.ckpt)
    start_time: float  # the simulated time there
    warmup: int
    steps: int
    scene: dict
    tank: Tank
    params: SmallDiskParams
    neighbor_style: str  # LAMMPS's: bin (its usual) or multi

    def preamble(self, constants):
        return lammps_preamble(self.scene, self.tank, float(self.scene["small"]["radius"]), constants, self.contact,
                               "wave.data", self.start_time, self.neighbor_style)


def default_steps(particles):
    """Warm-up and timed steps alike: 200, fewer above 500,000 disks so that a size
    costs at most 1e8 particle-steps of each kind (99 steps at N = 1M: 1,010,000 disks)."""
    return max(20, min(200, int(1e8 // particles)))


def prepare(args, count, work, static=False, settle_time=0.0):
    """The scene (static: without the rocking), Hetsim's disks, dt and the
    LAMMPS constants, input and data file. With settle_time, Hetsim first runs
    that long (cpu mode, into settle.ckpt) and LAMMPS starts from its state,
    turned into the tank's frame: the timed steps then see a bed in contact,
    not disks falling free from the scene's lattice."""
    work.mkdir(parents=True, exist_ok=True)
    scene = write_scene(args.bench_suite, count, work / "scene.json")
    scene_path = work / "scene.json"
    if static:
        scene = static_variant(scene)
        scene_path = work / "scene_static.json"
        scene_path.write_text(json.dumps(scene, indent=1) + "\n")
    tank = tank_of(scene)
    disks, report = hetsim_disks(args.hetsim, scene_path, scene, work, "initial", 0, ["--mode", "cpu"])
    dt = report["dt"]
    params, contact, constants = contact_constants(scene, disks, dt)
    settle_steps, start_time = round(settle_time / dt), 0.0
    if settle_steps:
        disks, report = hetsim_disks(args.hetsim, scene_path, scene, work, "settled", settle_steps,
                                     ["--mode", "cpu", "--threads", str(args.check_threads),
                                      "--checkpoint", str(work / "settle.ckpt")])
        start_time = report["time"]
        disks = [tank.to_tank_frame(d, start_time) for d in disks]
    write_lammps_data(disks, tank, work / "wave.data")
    steps = args.steps or default_steps(len(disks))
    warmup = args.warmup if args.warmup is not None else default_steps(len(disks))
    prepared = Prepared(count, disks, scene_path, work, dt, constants, contact, settle_steps, start_time, warmup,
                        steps, scene, tank, params, args.lammps_neighbor)
    for law in args.lammps_laws:
        write_timing_input(work / f"in.timing_{law}", prepared.preamble(lammps_constants(params, contact, law)),
                           warmup, steps)
    (work / "constants.json").write_text(json.dumps(
        {"dt": dt, "contact": dataclasses.asdict(contact), "lammps": constants, "small_radius": params.r_mean,
         "restitution_lammps_small_pair": crosscheck.effective_restitution(params, contact, params.mass(params.r_mean) / 2,
                                                                            constants["gamman"]),
         "settle_steps": settle_steps, "start_time": start_time}, indent=1))
    return prepared


def print_constants(p):
    c = p.constants
    small = sum(d.group == "small" for d in p.disks)
    print(f"  {small} small + {len(p.disks) - small} large disks; dt = {p.dt!r} s (Hetsim's, t_c / 50 of two small "
          f"disks); Kn = {c['kn']:.6g} N/m, Kt = {c['kt']:.6g}, gamman = {c['gamman']:.6g} 1/s, gammat = "
          f"{c['gammat']:.6g}, walls {c['gamman_wall']:.6g} / {c['gammat_wall']:.6g}, mu = {c['xmu']:g}", flush=True)


def lammps_label(law, ranks, neighbor_style="bin"):
    """"lammps 2 ranks" for the spring law (gran/hooke/history, the peer) with neighbor bin; "lammps pairwise
    multi 2 ranks" for another law and neighbour style."""
    return (f"lammps{'' if law == LAMMPS_VARIANT else ' ' + law}{'' if neighbor_style == 'bin' else ' ' + neighbor_style}"
            f" {ranks} rank{'s' * (ranks != 1)}")


def time_size(args, count, configs, ranks, lmp):
    """One size's rounds. Both codes time steps settle + warmup + 1 ... settle +
    warmup + steps: Hetsim resumes each timed run from a checkpoint taken after
    the warm-up (the report's step_ms covers the timed steps only); LAMMPS
    starts from Hetsim's settled state and runs the warm-up in each run."""
    work = args.out / f"timing_{count}"
    p = prepare(args, count, work, settle_time=args.settle_time)
    omitted = p.tank.omitted_frame_acceleration(p.start_time + p.dt * p.warmup)
    print(f"size {count}: Hetsim settles {p.settle_steps} steps ({p.start_time:.4g} s), then both codes run "
          f"{p.warmup} warm-up + {p.steps} timed steps; LAMMPS's turning gravity omits up to "
          f"{100 * omitted / 9.81:.1f} % of g (centrifugal + Euler at the tank's corners)", flush=True)
    print_constants(p)
    samples = {c.label: [] for c in configs} | {lammps_label(law, r, args.lammps_neighbor): [] for law in args.lammps_laws for r in ranks}
    if args.dry_run:
        return p, samples, omitted
    warm_extra = ["--mode", "cpu", "--threads", str(args.check_threads), "--checkpoint", str(work / "warmup.ckpt")]
    if p.settle_steps:
        warm_extra += ["--resume", str(work / "settle.ckpt")]
    hetsim_run(args.hetsim, p.scene_path, p.settle_steps + p.warmup, work, "warmup", warm_extra)
    for round_ in range(args.repeats):
        for c in configs:
            rep = hetsim_run(args.hetsim, p.scene_path, p.settle_steps + p.warmup + p.steps, work, f"round{round_}",
                             c.args() + ["--resume", str(work / "warmup.ckpt")])
            if rep["steps"] != p.settle_steps + p.warmup + p.steps:
                raise RuntimeError(f"hetsim ended at step {rep['steps']}, not {p.settle_steps + p.warmup + p.steps}")
            samples[c.label].append(rep["step_ms"]["median"])
            print(f"  round {round_ + 1} {c.label}: {rep['step_ms']['median']:.3f} ms/step", flush=True)
        for law in args.lammps_laws if lmp is not None else []:
            for r in ranks:
                log = run_lammps(lmp, r, work, f"in.timing_{law}", f"log.timing_{law}_np{r}")
                seconds, procs, n, atoms = loop_times(log)[-1]
                if n != p.steps or atoms != len(p.disks) or procs != r:
                    raise RuntimeError(f"LAMMPS timed {n} steps of {atoms} atoms on {procs} ranks, expected "
                                       f"{p.steps} of {len(p.disks)} on {r}")
                samples[lammps_label(law, r, args.lammps_neighbor)].append(1e3 * seconds / n)
                print(f"  round {round_ + 1} {lammps_label(law, r, args.lammps_neighbor)}: {1e3 * seconds / n:.3f} ms/step", flush=True)
    return p, samples, omitted


# --------------------------------------------------------------------------
# --check-work: the static tank settled in both codes
# --------------------------------------------------------------------------

def bed_height(small_ys, floor):
    """The bed's height above the floor, two ways: the mean centre height of the
    top 2 % of small disks, and the small disks' 99th percentile."""
    ys = sorted(y - floor for y in small_ys)
    top = ys[int(0.98 * len(ys)):]
    return {"top2_mean": sum(top) / len(top), "p99": ys[min(len(ys) - 1, int(0.99 * len(ys)))]}


def hetsim_settle(args, scene_path, marks, work, prefix):
    """Hetsim in the static tank up to each step of `marks` (one run a stretch, each
    resuming the last one's checkpoint): the energies there and the last state.
    The report's kinetic_energy includes the rotation (docs/physics.md,
    "Energy"); "ke" here is the translation alone, as LAMMPS's compute ke."""
    out = {"ke": [], "rotation": []}
    start, previous = time.monotonic(), None
    for k, mark in enumerate(marks):
        extra = ["--mode", "cpu", "--threads", str(args.check_threads),
                 "--checkpoint", str(work / f"{prefix}{k}.ckpt"), "--out", str(work / f"{prefix}{k}.csv")]
        if previous:
            extra += ["--resume", str(previous)]
        rep = hetsim_run(args.hetsim, scene_path, mark, work, f"{prefix}{k}", extra)
        out["ke"].append(rep["kinetic_energy"] - rep["rotational_energy"])
        out["rotation"].append(rep["rotational_energy"])
        previous = work / f"{prefix}{k}.ckpt"
    out["wall_s"] = time.monotonic() - start
    return out, read_hetsim_csv(work / f"{prefix}{len(marks) - 1}.csv")


def check_work(args, count, lmp):
    """The static tank settled from the same disks: Hetsim; Hetsim again at
    dt x 0.99 (--check-scatter: how far a change that should not matter moves
    these figures, since a settling bed is chaotic); LAMMPS with each law of
    --check-laws."""
    work = args.out / f"check_{count}"
    p = prepare(args, count, work, static=True)
    marks = [round(t / p.dt) for t in CHECK_TIMES]
    laws = [law for law in args.check_laws.split(",") if law]
    for law in laws:
        write_settle_input(work / f"in.settle_{law}", p.preamble(lammps_constants(p.params, p.contact, law)), marks,
                           f"settled_{law}.dump")
    print(f"check-work {count}: the static tank settled for {CHECK_TIMES[-1]} s ({marks[-1]} steps)", flush=True)
    print_constants(p)
    if args.dry_run:
        return None
    floor = p.tank.y_lo
    columns = {}
    hetsim, final = hetsim_settle(args, p.scene_path, marks, work, "settle")
    columns["Hetsim"] = hetsim | {"height": bed_height([r["y"] for r in final if r["group"] == "small"], floor)}
    if args.check_scatter:
        scene = json.loads(p.scene_path.read_text()) | {"dt": 0.99 * p.dt}
        scene_path = work / "scene_static_dt99.json"
        scene_path.write_text(json.dumps(scene, indent=1) + "\n")
        other, final = hetsim_settle(args, scene_path, [round(t / (0.99 * p.dt)) for t in CHECK_TIMES], work,
                                     "settle_dt99_")
        columns["Hetsim, dt × 0.99"] = other | {"height": bed_height([r["y"] for r in final if r["group"] == "small"],
                                                                       floor)}
    for law in laws if lmp is not None else []:
        start = time.monotonic()
        log = run_lammps(lmp, args.check_ranks, work, f"in.settle_{law}", f"log.settle_{law}")
        energies = [line.split() for line in log.splitlines() if line.startswith("LAMMPS_KE")]
        dump = crosscheck.read_dump(work / f"settled_{law}.dump")
        columns[f"LAMMPS {law}"] = {"ke": [float(e[2]) for e in energies], "rotation": [float(e[3]) for e in energies],
                                    "wall_s": time.monotonic() - start, "ranks": args.check_ranks,
                                    "height": bed_height([d["y"] for d in dump if d["type"] == 1], floor)}
    result = {"count": count, "particles": len(p.disks), "dt": p.dt, "times": list(CHECK_TIMES), "steps": marks,
              "columns": columns, "lammps_missing": lmp is None}
    print(work_table(result), flush=True)
    return result


def relative(a, b):
    return (a - b) / b if b else float("nan")


def work_table(w):
    """One row a quantity: Hetsim, then each other run with (Hetsim - it) / it."""
    rows = [("bed height: top 2 % of small disks, mean (m)", lambda c: c["height"]["top2_mean"]),
            ("bed height: small disks' 99th percentile (m)", lambda c: c["height"]["p99"])]
    for i, t in enumerate(w["times"]):
        rows.append((f"kinetic energy at {t:g} s (J)", lambda c, i=i: c["ke"][i] + c["rotation"][i]))
        rows.append((f"  of it, rotation (J)", lambda c, i=i: c["rotation"][i]))
    ref = w["columns"]["Hetsim"]
    others = [name for name in w["columns"] if name != "Hetsim"]
    head = "| quantity | Hetsim |" + "".join(f" {n} | Hetsim vs {n} |" for n in others)
    out = [f"Same work, N = {w['count']:,} small disks ({w['particles']:,} in all), the static tank settled from the "
           f"same disks, dt = {w['dt']:.6g} s" + ("; LAMMPS not found: not run" if w["lammps_missing"] else "") + ":",
           "", head, "|---|---:|" + "---:|---:|" * len(others)]
    for name, get in rows:
        cells = [f"{get(ref):.5g}"]
        for n in others:
            v = get(w["columns"][n])
            cells += [f"{v:.5g}", f"{100 * relative(get(ref), v):+.1f} %"]
        out.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(out)


# --------------------------------------------------------------------------
# Tables
# --------------------------------------------------------------------------

def summarise(prepared, samples, omitted, lammps_note):
    rows = []
    for label, values in samples.items():
        row = {"size": prepared.count, "particles": len(prepared.disks), "config": label, "dt": prepared.dt,
               "settle_steps": prepared.settle_steps, "warmup": prepared.warmup, "steps": prepared.steps,
               "rounds_ms": values}
        if label.startswith("lammps"):
            row["omitted_frame_acceleration_over_g"] = omitted / 9.81
        if values:
            ms = statistics.median(values)
            row.update(ms_per_step=ms, particle_steps_per_s=len(prepared.disks) / (ms * 1e-3))
        else:
            row["note"] = lammps_note if label.startswith("lammps") else "not run"
        rows.append(row)
    return rows


def ratios(rows):
    """Per size, LAMMPS's time over Hetsim's in each round (> 1: Hetsim ahead),
    as the median of the per-round ratios (a busy moment hits both codes of a
    round alike): best against best (each code's fastest configuration in
    that round), and thread count against the same rank count."""
    out = []
    for size in dict.fromkeys(r["size"] for r in rows):
        timed = {r["config"]: r["rounds_ms"] for r in rows if r["size"] == size and r.get("rounds_ms")}
        hetsim = {c: v for c, v in timed.items() if c.startswith("hetsim")}
        lammps = {c: v for c, v in timed.items() if c.startswith("lammps")}
        if not hetsim or not lammps:
            continue
        rounds = min(len(v) for v in timed.values())
        pairs = [("best against best", [min(v[k] for v in hetsim.values()) for k in range(rounds)],
                  [min(v[k] for v in lammps.values()) for k in range(rounds)])]
        for h, hv in hetsim.items():
            threads = re.search(r"(\d+) threads?$", h)
            for l, lv in lammps.items():
                if threads and re.search(rf" {threads.group(1)} ranks?$", l):
                    pairs.append((f"{l} against {h}", hv[:rounds], lv[:rounds]))
        for name, hv, lv in pairs:
            per_round = [b / a for a, b in zip(hv, lv)]
            out.append({"size": size, "pair": name, "per_round": per_round, "median": statistics.median(per_round)})
    return out


def markdown(rows, checks, header):
    out = [header, "", "| N (small) | particles | configuration | ms/step | particle-steps/s | rounds (ms/step) |",
           "|---:|---:|---|---:|---:|---|"]
    for r in rows:
        if "ms_per_step" in r:
            rounds = ", ".join(f"{v:.3f}" for v in r["rounds_ms"])
            out.append(f"| {r['size']:,} | {r['particles']:,} | {r['config']} | {r['ms_per_step']:.3f} | "
                       f"{r['particle_steps_per_s']:.3g} | {rounds} |")
        else:
            out.append(f"| {r['size']:,} | {r['particles']:,} | {r['config']} | – | – | {r['note']} |")
    paired = ratios(rows)
    if paired:
        out += ["", "LAMMPS's ms/step over Hetsim's, round by round (> 1: Hetsim is ahead); the median of the rounds:",
                "", "| N (small) | pair | median | rounds |", "|---:|---|---:|---|"]
        for p in paired:
            out.append(f"| {p['size']:,} | {p['pair']} | {p['median']:.2f} | "
                       + ", ".join(f"{v:.2f}" for v in p["per_round"]) + " |")
    for w in checks:
        out += ["", work_table(w)]
    return "\n".join(out) + "\n"


def parse_list(text):
    return [int(x) for x in text.split(",") if x]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", default="10000,50000,200000,1000000", help="small-disk counts (default 10000,50000,200000,1000000)")
    ap.add_argument("--repeats", type=int, default=3, help="rounds; the table has each configuration's median (default 3)")
    ap.add_argument("--warmup", type=int, default=None, help="steps before timing (default 200; at most 1e8 particle-steps: 99 at N = 1M)")
    ap.add_argument("--steps", type=int, default=None, help="timed steps (default as --warmup)")
    ap.add_argument("--settle-time", type=float, default=0.05,
                    help="simulated seconds Hetsim runs before both codes' warm-up, so that the bed is in contact "
                         "(default 0.05; 0: time from the scene's lattice, as bench_suite does)")
    ap.add_argument("--hetsim-configs", default="cpu:1,cpu:2,hetero",
                    help="Hetsim's MODE[:THREADS], comma-separated (default cpu:1,cpu:2,hetero)")
    ap.add_argument("--lammps-ranks", default="1,2", help="LAMMPS's MPI rank counts (default 1,2)")
    ap.add_argument("--lammps-neighbor", choices=["bin", "multi"], default="bin",
                    help="LAMMPS's neighbor style (default bin, its usual; multi bins each disk type by its own size)")
    ap.add_argument("--lammps-laws", default=LAMMPS_VARIANT,
                    help="LAMMPS laws to time, crosscheck.py's variants: spring (gran/hooke/history: the peer), "
                         "pairwise (pair granular with Hetsim's damping for every pair) (default spring)")
    ap.add_argument("--check-work", action="store_true", help="also settle the static tank in both codes and compare")
    ap.add_argument("--check-sizes", default="10000,50000", help="--check-work's sizes (default 10000,50000)")
    ap.add_argument("--check-threads", type=int, default=2, help="Hetsim's threads (cpu mode) for the settling, the warm-up and --check-work (default 2)")
    ap.add_argument("--check-ranks", type=int, default=1, help="LAMMPS's MPI ranks for --check-work (default 1)")
    ap.add_argument("--check-laws", default="spring,pairwise",
                    help="LAMMPS laws for --check-work, crosscheck.py's variants: spring (gran/hooke/history, the "
                         "timed one), pairwise (pair granular, Hetsim's damping for every pair) (default both)")
    ap.add_argument("--check-scatter", action="store_true",
                    help="--check-work runs Hetsim a second time at dt x 0.99, to show the settling's own scatter")
    ap.add_argument("--no-timing", action="store_true", help="only --check-work")
    ap.add_argument("--lmp", default="lmp", help="the LAMMPS binary (default lmp on PATH)")
    ap.add_argument("--hetsim", default=str(ROOT / "build/hetsim"))
    ap.add_argument("--bench-suite", default=str(ROOT / "build/bench_suite"))
    ap.add_argument("--markdown", type=Path, default=None, help="write the tables as Markdown to FILE")
    ap.add_argument("--json", type=Path, default=None, help="write every row and round as JSON to FILE")
    ap.add_argument("--out", type=Path, default=None, help="keep every scene, input and log in DIR (default: temporary)")
    ap.add_argument("--dry-run", action="store_true",
                    help="write the scenes, LAMMPS data files and inputs to --out and run neither code's steps")
    args = ap.parse_args(argv)
    for tool in (args.hetsim, args.bench_suite):
        if not Path(tool).is_file():
            ap.error(f"{tool} not found: build it (cmake --build build --target hetsim_cli bench_suite)")
    lmp = shutil.which(args.lmp)
    lammps_note = f"LAMMPS not found ({args.lmp} is not on PATH): not run"
    if lmp is None:
        print(f"peer: {lammps_note}; Hetsim's rows are still measured", file=sys.stderr)
    configs = parse_hetsim_configs(args.hetsim_configs)
    ranks = parse_list(args.lammps_ranks)
    args.lammps_laws = [law for law in args.lammps_laws.split(",") if law]
    keep = args.out is not None
    args.out = args.out or Path(tempfile.mkdtemp(prefix="lammps_peer_"))
    rows, checks = [], []
    try:
        started = time.monotonic()
        if not args.no_timing:
            for count in parse_list(args.sizes):
                prepared, samples, omitted = time_size(args, count, configs, ranks, lmp)
                rows += summarise(prepared, samples, omitted, lammps_note)
        if args.check_work:
            for count in parse_list(args.check_sizes):
                w = check_work(args, count, lmp)
                if w:
                    checks.append(w)
        if args.dry_run:
            print(f"peer: dry run: inputs in {args.out}")
            return 0
        header = (f"`bench/lammps/peer.py {' '.join(sys.argv[1:] if argv is None else argv)}`: median ms/step over "
                  f"{args.repeats} rounds; {os.cpu_count()} cores; the run took {time.monotonic() - started:.0f} s.")
        text = markdown(rows, checks, header)
        print()
        print(text)
        if args.markdown:
            args.markdown.write_text(text)
        if args.json:
            args.json.write_text(json.dumps({"rows": rows, "ratios": ratios(rows), "check_work": checks}, indent=1) + "\n")
    except (RuntimeError, ValueError) as e:
        print(f"peer: error: {e}", file=sys.stderr)
        return 1
    finally:
        if not keep:
            shutil.rmtree(args.out, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
