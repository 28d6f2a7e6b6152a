#!/usr/bin/env python3
"""Writes the bad-input corpus of the hetsim CLI: scenes/*.json and cases.json.

The generated files are committed, so the corpus is fixed and reviewable
(`git diff` shows what a change to this script changes); run_corpus.py reads
only them. Cases whose input is large or is not a plain file (a FIFO, a
sparse file over the size bound, 100,000-deep nesting, a 1 MB key) are made
by run_corpus.py at test time from the "make" named here.

Each case: name, args (placeholders {scene}, {good}, {out}, {report},
{outdir}, {tmp}), exit (expected status), expect (substrings the one stderr
line must hold), and optionally scene (a file under scenes/), make, produces
(outputs a good control must leave).

    python3 tests/bad_inputs/generate.py   # rewrites scenes/ and cases.json
"""
import copy
import json
import os
import shutil
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
MAX_QUOTED = 60  # kMaxQuotedText, host/errors.h

# The smallest valid scene: one small particle in a unit box.
BASE = {
    "domain": {"min": [0, 0], "max": [1, 1]},
    "material": {"stiffness": 100000, "restitution": 0.5},
    "small": {"radius": 0.01, "density": 1, "particles": [[0.4, 0.5, 0, 0], [0.6, 0.5, 0, 0]]},
}

WALLS = [{"segments": [[0.05, 0.05, 0.95, 0.05]],
          "motion": {"pivot": [0.5, 0.5], "rotation_amplitude_deg": 5, "period": 2}}]
BODY_BOX = {"shape": "box", "size": [0.1, 0.1], "position": [0.5, 0.2], "density": 300}
BODY_POLY = {"shape": "polygon", "vertices": [[0, 0], [0.1, 0], [0.05, 0.08]], "position": [0.3, 0.2], "density": 300}
BODY_CIRCLE = {"shape": "circle", "radius": 0.05, "position": [0.7, 0.2], "density": 300}
SMALL_FILL = {"rect": [0.1, 0.6, 0.3, 0.8], "count": 4}
LARGE = {"density": 700, "particles": [[0.8, 0.8, 0, 0, 0.05]],
         "fills": [{"rect": [0.1, 0.3, 0.4, 0.5], "count": 2, "radius": [0.02, 0.03]}]}


def full_scene():
    """Every section present, valid: the base the field cases edit."""
    s = copy.deepcopy(BASE)
    s["gravity"] = [0, -9.81]
    s["material"]["friction"] = 0.2
    s["material"]["rolling_friction"] = 0.1
    s["material"]["tangential_stiffness_ratio"] = 0.3
    s["material"]["tangential_damping_ratio"] = 0.5
    s["walls"] = copy.deepcopy(WALLS)
    s["bodies"] = [copy.deepcopy(BODY_BOX), copy.deepcopy(BODY_POLY), copy.deepcopy(BODY_CIRCLE)]
    s["small"]["fills"] = [copy.deepcopy(SMALL_FILL)]
    s["small"]["neighbour_skin"] = 0.4
    s["large"] = copy.deepcopy(LARGE)
    return s


def fluid_scene(solver):
    s = copy.deepcopy(BASE)
    s["gravity"] = [0, -9.81]
    s["small"]["fluid"] = {"solver": solver}
    s["small"]["fills"] = [copy.deepcopy(SMALL_FILL)]
    return s


def dumps(v):
    return json.dumps(v, separators=(",", ":"), ensure_ascii=False, sort_keys=True)


def quoted(v):
    """The value as the CLI prints it: compact JSON cut at 60 bytes (cut_for_message)."""
    return cut(dumps(v))


def cut(text):
    text = text.encode()
    if len(text) <= MAX_QUOTED:
        return text.decode()
    n = MAX_QUOTED - 3
    while n > 0 and (text[n] & 0xC0) == 0x80:
        n -= 1
    return text[:n].decode() + "..."


def path_text(path):
    """["small", "fills", 0, "rect"] -> small.fills[0].rect"""
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (p if not out else "." + p)
    return out


def get(node, path):
    for p in path:
        node = node[p]
    return node


def with_value(scene, path, value):
    s = copy.deepcopy(scene)
    get(s, path[:-1])[path[-1]] = value
    return s


def without(scene, path):
    s = copy.deepcopy(scene)
    del get(s, path[:-1])[path[-1]]
    return s


CASES = []
SCENES = {}  # name -> bytes


def scene_case(name, scene, expect, args=None, exit=1):
    """A scene the CLI must refuse: `expect` beside the file's path."""
    assert name not in SCENES, name
    text = scene if isinstance(scene, bytes) else (json.dumps(scene, indent=1, ensure_ascii=False) + "\n").encode()
    SCENES[name] = text
    CASES.append({"name": name, "scene": f"scenes/{name}.json",
                  "args": args or ["run", "{scene}", "--steps", "1", "--mode", "reference", "--quiet",
                                   "--out", "{out}", "--report", "{report}"],
                  "exit": exit, "expect": ["{scene}"] + expect})


def field_case(name, scene, path, value, reason=None):
    """`scene` with the field at `path` set to `value`: the line names both."""
    expect = [f"'{cut(path_text(path))}'", quoted(value)]
    if reason:
        expect.append(reason)
    scene_case(name, with_value(scene, path, value), expect)


def missing_case(name, scene, path):
    scene_case(name, without(scene, path), [f"'{path_text(path)}'", "missing (required)"])


def cli_case(name, args, exit, expect, **extra):
    CASES.append({"name": name, "args": args, "exit": exit, "expect": expect, **extra})


# ---------------------------------------------------------------------------
# Numbers: the shared checks (type, float range) on every numeric field, and
# each field's own rule at and past its limit.

WRONG_TYPES = [("string", "1"), ("null", None), ("bool", True), ("array", [1]), ("object", {"x": 1})]
NOT_A_FLOAT = [("huge", 1e39, "does not fit in a 32-bit float"), ("tiny", 1e-50, "does not fit in a 32-bit float"),
               ("minus_huge", -3.5e38, "does not fit in a 32-bit float")]

S = full_scene()
# (path, rule cases: (suffix, value, reason)) for every numeric scene field.
NUMERIC_FIELDS = [
    (["gravity", 0], []),
    (["gravity", 1], []),
    (["dt"], [("zero", 0, "must be >= 2.94e-39"), ("negative", -0.001, "must be >= 2.94e-39"),
              ("denormal", 1e-40, "must be >= 2.94e-39"), ("minus_zero", -0.0, "must be >= 2.94e-39")]),
    (["domain", "min", 0], []),
    (["domain", "max", 1], []),
    (["material", "stiffness"], [("zero", 0, "must be > 0"), ("negative", -1, "must be > 0")]),
    (["material", "restitution"], [("negative", -0.01, "must be in [0, 1]"), ("over_one", 1.0001, "must be in [0, 1]")]),
    (["material", "friction"], [("negative", -0.5, "must be >= 0")]),
    (["material", "rolling_friction"], [("negative", -0.1, "must be >= 0")]),
    (["material", "tangential_stiffness_ratio"], [("zero", 0, "must be > 0"), ("negative", -0.2, "must be > 0")]),
    (["material", "tangential_damping_ratio"], [("negative", -0.5, "must be >= 0")]),
    (["small", "neighbour_skin"], [("negative", -0.1, "must be 0 (no neighbour lists) or in [0.001, 2]"),
                                    ("over_two", 2.5, "must be 0 (no neighbour lists) or in [0.001, 2]"),
                                    ("too_thin", 0.0005, "must be 0 (no neighbour lists) or in [0.001, 2]")]),
    (["walls", 0, "segments", 0, 2], []),
    (["walls", 0, "motion", "pivot", 0], []),
    (["walls", 0, "motion", "rotation_amplitude_deg"], []),
    (["walls", 0, "motion", "period"], [("negative", -2, "must be >= 0"),
                                        ("zero_with_amplitude", 0, "must be > 0 when translation_amplitude")]),
    (["walls", 0, "motion", "phase_deg"], []),
    (["walls", 0, "motion", "angular_velocity_deg"], []),
    (["bodies", 0, "size", 0], []),
    (["bodies", 0, "position", 1], []),
    (["bodies", 0, "angle_deg"], []),
    (["bodies", 0, "angular_velocity_deg"], []),
    (["bodies", 0, "density"], [("zero", 0, "must be > 0"), ("negative", -300, "must be > 0")]),
    (["bodies", 2, "radius"], [("zero", 0, "must be > 0"), ("below_slop", 0.0049, "must be >= 0.005")]),
    (["bodies", 1, "vertices", 0, 0], []),
    (["small", "radius"], [("zero", 0, "must be > 0"), ("negative", -0.01, "must be > 0")]),
    (["small", "density"], [("zero", 0, "must be > 0")]),
    (["small", "particles", 0, 2], []),
    (["small", "fills", 0, "rect", 3], []),
    (["small", "fills", 0, "spacing"], [("zero", 0, "must be > 0"), ("below_diameter", 0.0199, "must be >= 2 * small.radius")]),
    (["small", "fills", 0, "jitter"], [("one", 1, "must be in [0, 1)"), ("negative", -0.1, "must be in [0, 1)")]),
    (["large", "density"], [("zero", 0, "must be > 0"), ("negative", -1, "must be > 0")]),
    (["large", "particles", 0, 4], [("zero", 0, "radius must be > 0"), ("negative", -0.05, "radius must be > 0")]),
    (["large", "fills", 0, "radius", 0], []),
]

for path, rules in NUMERIC_FIELDS:
    stem = "_".join(str(p) for p in path)
    # Every field: wrong type and outside a float (only one wrong type for
    # the entries of a point or segment: they share the code of the point).
    types = WRONG_TYPES if not isinstance(path[-1], int) else WRONG_TYPES[:2]
    for suffix, value in types:
        field_case(f"{stem}_is_{suffix}", S, path, value, "must be a number")
    for suffix, value, reason in NOT_A_FLOAT:
        field_case(f"{stem}_{suffix}", S, path, value, reason)
    for suffix, value, reason in rules:
        scene = S
        if suffix == "zero_with_amplitude":
            scene = with_value(S, ["walls", 0, "motion", "rotation_amplitude_deg"], 5)
        field_case(f"{stem}_{suffix}", scene, path, value, reason)

# Fields no NUMERIC_FIELDS entry reaches with its own rule.
field_case("motion_velocity_wrong_length", S, ["walls", 0, "motion", "velocity"], [1, 2, 3], "must be an array of 2 numbers")
field_case("motion_translation_amplitude_is_string", S, ["walls", 0, "motion", "translation_amplitude"], "big",
           "must be an array of 2 numbers")
scene_case("motion_translation_without_period",
           with_value(without(S, ["walls", 0, "motion", "period"]), ["walls", 0, "motion", "translation_amplitude"], [0.1, 0]),
           ["'walls[0].motion.period'", "must be > 0 when translation_amplitude"])
field_case("material_tangential_unknown", S, ["material", "tangential"], "sticky", 'must be "spring" or "viscous"')
field_case("material_tangential_is_number", S, ["material", "tangential"], 1, 'must be "spring" or "viscous"')
scene_case("material_rolling_friction_with_the_viscous_law",
           with_value(S, ["material", "tangential"], "viscous"),
           ["'material.tangential_stiffness_ratio'", "belongs to the spring law"])
field_case("body_velocity_is_number", S, ["bodies", 0, "velocity"], 3, "must be an array of 2 numbers")
field_case("body_friction_negative", S, ["bodies", 0, "friction"], -0.1, "must be >= 0")
field_case("body_restitution_over_one", S, ["bodies", 0, "restitution"], 1.5, "must be in [0, 1]")
field_case("small_fill_velocity_is_object", S, ["small", "fills", 0, "velocity"], {"x": 1}, "must be an array of 2 numbers")
field_case("large_fill_velocity_too_short", S, ["large", "fills", 0, "velocity"], [1], "must be an array of 2 numbers")

# ---------------------------------------------------------------------------
# Integers: counts, seeds, iterations.

for path, lowest in [(["small", "fills", 0, "count"], 1), (["small", "fills", 0, "seed"], 0),
                     (["large", "fills", 0, "count"], 1), (["large", "fills", 0, "seed"], 0)]:
    stem = "_".join(str(p) for p in path)
    bad = [("fraction", 2.5), ("exponent", 2e0), ("string", "2"), ("negative", -1), ("over_64_bits", 18446744073709551616)]
    if lowest == 1:
        bad.append(("zero", 0))
    for suffix, value in bad:
        scene_case(f"{stem}_{suffix}", with_value(S, path, value),
                   [f"'{path_text(path)}'", "1.8446744073709552e+19" if suffix == "over_64_bits" else quoted(value),
                    f"must be an integer from {lowest} to 18446744073709551615"])
field_case("small_fill_count_max_u64", S, ["small", "fills", 0, "count"], 18446744073709551615, "too many small particles")
field_case("small_fill_count_one_past_lattice", S, ["small", "fills", 0, "count"], 91, "the rect holds at most 90 particles")
field_case("large_fill_count_max_u64", S, ["large", "fills", 0, "count"], 18446744073709551615, "large")
field_case("large_fill_count_too_many_for_area", S, ["large", "fills", 0, "count"], 1000, "cannot fit")

# ---------------------------------------------------------------------------
# Structure: missing required fields, unknown keys, wrong containers.

for path in [["domain"], ["material"], ["domain", "min"], ["domain", "max"], ["material", "stiffness"],
             ["material", "restitution"], ["walls", 0, "segments"], ["bodies", 0, "shape"], ["bodies", 0, "size"],
             ["bodies", 1, "vertices"], ["bodies", 2, "radius"], ["bodies", 0, "position"], ["bodies", 0, "density"],
             ["small", "radius"], ["small", "density"], ["small", "fills", 0, "rect"], ["large", "density"],
             ["large", "fills", 0, "rect"], ["large", "fills", 0, "count"], ["large", "fills", 0, "radius"]]:
    missing_case("missing_" + "_".join(str(p) for p in path), S, path)

for path in [[], ["domain"], ["material"], ["walls", 0], ["walls", 0, "motion"], ["bodies", 0], ["small"],
             ["small", "fills", 0], ["large"], ["large", "fills", 0]]:
    key = "raduis"
    scene = copy.deepcopy(S)
    get(scene, path)[key] = 1
    scene_case("unknown_key_in_" + ("_".join(str(p) for p in path) or "top"), scene,
               [f"'{path_text(path + [key])}'", "unknown field (expected one of:"])

for path, value, reason in [([], [1, 2], "must be an object"), (["domain"], [0, 1], "must be an object"),
                            (["material"], "steel", "must be an object"), (["walls"], {"segments": []}, "must be an array"),
                            (["walls", 0], [[0, 0, 1, 1]], "must be an object"), (["bodies"], 3, "must be an array"),
                            (["small"], True, "must be an object"), (["small", "particles"], {}, "must be an array"),
                            (["small", "fills"], "all", "must be an array"), (["large", "fills", 0], 1, "must be an object"),
                            (["large", "particles", 0], [0.5, 0.5, 0, 0], "must be an array of 5 numbers"),
                            (["small", "particles", 0], [0.5, 0.5, 0, 0, 0], "must be an array of 4 numbers"),
                            (["small", "fills", 0, "rect"], [0.1, 0.1, 0.3], "must be an array of 4 numbers"),
                            (["domain", "min"], [0, 0, 0], "must be an array of 2 numbers")]:
    if not path:
        scene_case("top_level_is_array", json.dumps(value).encode(), ["must be an object"])
        continue
    field_case("wrong_container_" + "_".join(str(p) for p in path), S, path, value, reason)

# A field given twice: the parser refuses it, naming the path.
scene_case("duplicate_top_level_key", (json.dumps(BASE)[:-1] + ', "small": {"radius": 1}}').encode(),
           ["'small'", "given twice"])
scene_case("duplicate_nested_key",
           b'{"domain": {"min": [0, 0], "max": [1, 1], "min": [0, 0]}, "material": {"stiffness": 1, "restitution": 0}}',
           ["'domain.min'", "given twice"])
scene_case("duplicate_key_in_fill",
           json.dumps(with_value(BASE, ["small", "fills"], [SMALL_FILL]))
           .replace('"count": 4', '"count": 4, "count": 5').encode(),
           ["'small.fills[0].count'", "given twice"])

# ---------------------------------------------------------------------------
# Domain, walls, bodies, fluids: the rules between fields.

field_case("domain_max_equals_min", S, ["domain", "max"], [0, 0], "must be greater than domain.min")
field_case("domain_max_below_min_on_y", S, ["domain", "max"], [1, -1], "must be greater than domain.min")
field_case("wall_segment_zero_length", S, ["walls", 0, "segments", 0], [0.5, 0.5, 0.5, 0.5], "has zero length")
field_case("wall_segments_empty", S, ["walls", 0, "segments"], [], "must hold at least one segment")
field_case("wall_segment_three_numbers", S, ["walls", 0, "segments", 0], [0, 0, 1], "must be an array of 4 numbers")
field_case("body_shape_unknown", S, ["bodies", 0, "shape"], "triangle", "must be \"box\", \"polygon\" or \"circle\"")
field_case("body_shape_is_number", S, ["bodies", 0, "shape"], 3, "must be \"box\"")
field_case("body_box_too_thin", S, ["bodies", 0, "size"], [0.1, 0.004], "both sides must be >= 0.005")
field_case("body_box_negative_size", S, ["bodies", 0, "size"], [-0.1, 0.1], "both sides must be >= 0.005")
field_case("body_position_outside_domain", S, ["bodies", 0, "position"], [1.5, 0.5], "center lies outside the domain")
scene_case("body_box_given_radius", with_value(S, ["bodies", 0, "radius"], 0.1),
           ["'bodies[0].radius'", "does not apply to shape 'box'"])
scene_case("body_circle_given_vertices", with_value(S, ["bodies", 2, "vertices"], [[0, 0], [1, 0], [0, 1]]),
           ["'bodies[2].vertices'", "does not apply to shape 'circle'"])
field_case("polygon_two_points", S, ["bodies", 1, "vertices"], [[0, 0], [0.1, 0]], "3 to 8 points")
field_case("polygon_nine_points", S, ["bodies", 1, "vertices"],
           [[round(0.1 * __import__("math").cos(k * 0.698), 4), round(0.1 * __import__("math").sin(k * 0.698), 4)]
            for k in range(9)], "3 to 8 points")
scene_case("polygon_collinear", with_value(S, ["bodies", 1, "vertices"], [[0, 0], [0.05, 0], [0.1, 0]]),
           ["'bodies[1].vertices[", "non-convex or degenerate"])
scene_case("polygon_non_convex", with_value(S, ["bodies", 1, "vertices"], [[0, 0], [0.1, 0], [0.02, 0.02], [0, 0.1]]),
           ["'bodies[1].vertices[", "non-convex or degenerate"])
scene_case("polygon_repeated_point", with_value(S, ["bodies", 1, "vertices"], [[0, 0], [0.1, 0], [0.1, 0], [0, 0.1]]),
           ["'bodies[1].vertices[2]'", "closer than 0.005 m"])
scene_case("polygon_short_edge", with_value(S, ["bodies", 1, "vertices"], [[0, 0], [0.1, 0], [0.1, 0.004], [0, 0.1]]),
           ["'bodies[1].vertices[2]'", "closer than 0.005 m"])
field_case("polygon_vertex_is_string", S, ["bodies", 1, "vertices", 1], "0,0", "must be an array of 2 numbers")
scene_case("polygon_self_intersecting",
           with_value(S, ["bodies", 1, "vertices"], [[0, 0], [0.1, 0.1], [0.1, 0], [0, 0.1]]),
           ["'bodies[1].vertices[", "non-convex or degenerate"])

for solver in ["pbf", "sph"]:
    F = fluid_scene(solver)
    field_case(f"fluid_{solver}_rest_density_zero", F, ["small", "fluid", "rest_density"], 0, "must be > 0")
    field_case(f"fluid_{solver}_smoothing_below_one", F, ["small", "fluid", "smoothing"], 0.99, "must be in [1, 4]")
    field_case(f"fluid_{solver}_smoothing_above_four", F, ["small", "fluid", "smoothing"], 4.01, "must be in [1, 4]")
    field_case(f"fluid_{solver}_viscosity_above_one", F, ["small", "fluid", "viscosity"], 1.5, "must be in [0, 1]")
    field_case(f"fluid_{solver}_viscosity_negative", F, ["small", "fluid", "viscosity"], -0.1, "must be in [0, 1]")
    other = "sph" if solver == "pbf" else "pbf"
    foreign = ["pressure_stiffness", "near_pressure_stiffness"] if solver == "pbf" else ["iterations", "relaxation"]
    for key in foreign:
        field_case(f"fluid_{solver}_given_{key}", F, ["small", "fluid", key], 1, f"belongs to the {other} solver only")
P = fluid_scene("pbf")
field_case("fluid_solver_unknown", P, ["small", "fluid", "solver"], "flip", "must be \"pbf\"")
field_case("fluid_solver_is_null", P, ["small", "fluid", "solver"], None, "must be \"pbf\"")
field_case("fluid_solver_uppercase", P, ["small", "fluid", "solver"], "PBF", "must be \"pbf\"")
field_case("fluid_iterations_zero", P, ["small", "fluid", "iterations"], 0, "must be an integer from 1")
field_case("fluid_iterations_101", P, ["small", "fluid", "iterations"], 101, "must be in [1, 100]")
field_case("fluid_iterations_fraction", P, ["small", "fluid", "iterations"], 4.5, "must be an integer from 1")
field_case("fluid_relaxation_zero", P, ["small", "fluid", "relaxation"], 0, "must be > 0")
field_case("fluid_is_array", P, ["small", "fluid"], ["pbf"], "must be an object")
Q = fluid_scene("sph")
field_case("fluid_sph_pressure_stiffness_zero", Q, ["small", "fluid", "pressure_stiffness"], 0, "must be > 0")
field_case("fluid_sph_near_pressure_negative", Q, ["small", "fluid", "near_pressure_stiffness"], -1, "must be >= 0")
scene_case("fluid_sph_with_bodies", with_value(Q, ["bodies"], [BODY_BOX]),
           ["'small.fluid.solver'", "does not couple with rigid bodies"])
scene_case("fluid_sph_with_large", with_value(Q, ["large"], {"density": 700, "particles": [[0.8, 0.8, 0, 0, 0.05]]}),
           ["'small.fluid.solver'", "does not couple with large particles"])
scene_case("fluid_sph_dt_above_sound_limit", with_value(Q, ["dt"], 0.01), ["'dt'", "above h / c"])
scene_case("fluid_sph_nothing_moves", without(Q, ["gravity"]), ["'small.fluid.pressure_stiffness'", "nothing moves"])
scene_case("fluid_pbf_nothing_moves", without(P, ["gravity"]), ["'dt'", "nothing moves"])

# Physics derivation at construction: dt past the contact's stability limit,
# a domain too fine for the grid, no particles at all.
scene_case("dt_above_stability_limit", with_value(BASE, ["dt"], 1), ["'dt'", "above the stability limit"])
scene_case("domain_too_fine_for_grid",
           with_value(with_value(BASE, ["domain"], {"min": [-1000, -1000], "max": [1000, 1000]}), ["small", "radius"], 1e-5),
           ["'domain'", "grid cells"])
scene_case("large_radii_ratio_too_wide",
           with_value(BASE, ["large"], {"density": 700, "particles": [[0.2, 0.5, 0, 0, 1e-9], [0.8, 0.5, 0, 0, 0.1]]}),
           ["'large'", "large radii 1e-09..0.1", "entries per large particle"])
scene_case("large_contact_tables_too_big",
           with_value(BASE, ["large"], {"density": 700, "particles": [[0.5, 0.5, 0, 0, 0.2]],
                                        "fills": [{"rect": [0, 0, 1, 0.2], "count": 40000, "radius": 2e-5}]}),
           ["'large'", "40001 large particles", "contact-table entries"])
scene_case("no_particles", {"domain": BASE["domain"], "material": BASE["material"]}, ["the scene has no particles"])
scene_case("no_particles_empty_lists",
           {"domain": BASE["domain"], "material": BASE["material"],
            "small": {"radius": 0.01, "density": 1, "particles": [], "fills": []}}, ["the scene has no particles"])
field_case("small_particle_outside_domain", BASE, ["small", "particles", 0], [1.5, 0.5, 0, 0], "center lies outside the domain")
scene_case("small_particle_on_nan_like_string", with_value(BASE, ["small", "particles", 0], ["NaN", 0.5, 0, 0]),
           ["'small.particles[0][0]'", '"NaN"', "must be a number"])

# ---------------------------------------------------------------------------
# Fills that cannot be placed.

FILL = with_value(BASE, ["small"], {"radius": 0.01, "density": 1, "fills": [SMALL_FILL]})
field_case("small_fill_rect_outside_domain", FILL, ["small", "fills", 0, "rect"], [0.5, 0.5, 1.5, 0.9], "must lie inside the domain")
field_case("small_fill_rect_inverted", FILL, ["small", "fills", 0, "rect"], [0.3, 0.1, 0.1, 0.3], "must have x0 < x1")
field_case("small_fill_rect_zero_area", FILL, ["small", "fills", 0, "rect"], [0.1, 0.1, 0.1, 0.3], "must have x0 < x1")
scene_case("small_fill_rect_smaller_than_a_disk", with_value(FILL, ["small", "fills", 0, "rect"], [0.1, 0.1, 0.115, 0.115]),
           ["'small.fills[0].count'", "holds at most 0"])
scene_case("small_fill_no_count_places_nothing",
           with_value(FILL, ["small", "fills", 0], {"rect": [0.1, 0.1, 0.115, 0.115]}), ["'small.fills[0]", "0"])
scene_case("small_fill_covered_by_large_particle",
           with_value(with_value(FILL, ["small", "fills", 0], {"rect": [0.1, 0.1, 0.3, 0.3], "count": 4}),
                      ["large"], {"density": 700, "particles": [[0.2, 0.2, 0, 0, 0.2]]}),
           ["'small.fills[0].count'", "after leaving room for large particles and bodies"])
scene_case("small_fill_covered_by_body",
           with_value(with_value(FILL, ["small", "fills", 0], {"rect": [0.1, 0.1, 0.3, 0.3], "count": 4}),
                      ["bodies"], [{"shape": "circle", "radius": 0.2, "position": [0.2, 0.2], "density": 300}]),
           ["'small.fills[0].count'", "after leaving room for large particles and bodies"])
# D3: a tiny count in a huge rect at a tiny radius, behind a large particle.
scene_case("small_fill_lattice_walk_bound",
           {"domain": {"min": [0, 0], "max": [100, 100]}, "material": BASE["material"],
            "large": {"density": 700, "particles": [[50, 50, 0, 0, 90]]},
            "small": {"radius": 0.001, "density": 1, "fills": [{"rect": [0, 0, 100, 100], "count": 1}]}},
           ["'small.fills[0].count'", "10,000,000 of its lattice points"])
scene_case("small_fill_over_particle_limit",
           with_value(FILL, ["small", "fills", 0], {"rect": [0, 0, 1, 1], "count": 100000001}),
           ["'small.fills[0].count'", "100000001"])
scene_case("large_fill_rect_smaller_than_rmax",
           with_value(BASE, ["large"], {"density": 700, "fills": [{"rect": [0.1, 0.1, 0.15, 0.5], "count": 1, "radius": 0.03}]}),
           ["'large.fills[0].rect'", "is too small for the radius"])
scene_case("large_fill_radius_inverted",
           with_value(BASE, ["large"], {"density": 700, "fills": [{"rect": [0.1, 0.1, 0.5, 0.5], "count": 1, "radius": [0.03, 0.02]}]}),
           ["'large.fills[0].radius'", "0 < rmin <= rmax"])
scene_case("large_fill_radius_is_string",
           with_value(BASE, ["large"], {"density": 700, "fills": [{"rect": [0.1, 0.1, 0.5, 0.5], "count": 1, "radius": "big"}]}),
           ["'large.fills[0].radius'", "must be a number or an array"])
scene_case("large_fill_radius_zero",
           with_value(BASE, ["large"], {"density": 700, "fills": [{"rect": [0.1, 0.1, 0.5, 0.5], "count": 1, "radius": 0}]}),
           ["'large.fills[0].radius'", "must be > 0"])
scene_case("large_fill_jams",
           with_value(BASE, ["large"], {"density": 700, "fills": [{"rect": [0, 0, 1, 1], "count": 60, "radius": 0.07}]}),
           ["'large.fills[0].count'", "the rect is too crowded"])
# D4: a large fill under the area bound that jams only after many placements.
scene_case("large_fill_jams_after_many",
           with_value(with_value(BASE, ["domain"], {"min": [0, 0], "max": [100, 100]}),
                      ["large"], {"density": 700, "fills": [{"rect": [0, 0, 100, 100], "count": 600000, "radius": 0.07}]}),
           ["'large.fills[0].count'", "the rect is too crowded"])
scene_case("large_fill_covered_by_explicit",
           with_value(BASE, ["large"], {"density": 700, "particles": [[0.5, 0.5, 0, 0, 0.6]],
                                        "fills": [{"rect": [0.2, 0.2, 0.8, 0.8], "count": 1, "radius": 0.05}]}),
           ["'large.fills[0].count'", "too crowded"])
scene_case("large_fill_over_particle_limit",
           with_value(with_value(BASE, ["domain"], {"min": [0, 0], "max": [100000, 100000]}), ["large"],
                      {"density": 700, "fills": [{"rect": [0, 0, 100000, 100000], "count": 10000001, "radius": 0.01}]}),
           ["'large.fills[0].count'", "10000001"])
field_case("large_particle_outside_domain", with_value(BASE, ["large"], LARGE), ["large", "particles", 0],
           [2, 0.5, 0, 0, 0.05], "center lies outside the domain")

# ---------------------------------------------------------------------------
# Text that is not a scene: JSON errors, encodings, bytes.

MIN = json.dumps(BASE).encode()
for name, text in [
    ("empty_file", b""),
    ("only_whitespace", b"  \n\t \n"),
    ("truncated_half", MIN[: len(MIN) // 2]),
    ("truncated_last_brace", MIN[:-1]),
    ("trailing_garbage", MIN + b" x"),
    ("two_documents", MIN + MIN),
    ("trailing_comma", MIN[:-1] + b",}"),
    ("single_quotes", MIN.replace(b'"', b"'")),
    ("comment", b"// scene\n" + MIN),
    ("nan_literal", MIN.replace(b'"restitution": 0.5', b'"restitution": NaN')),
    ("infinity_literal", MIN.replace(b'"restitution": 0.5', b'"restitution": Infinity')),
    ("minus_infinity_literal", MIN.replace(b'"restitution": 0.5', b'"restitution": -Infinity')),
    ("leading_zero_number", MIN.replace(b'"restitution": 0.5', b'"restitution": 00.5')),
    ("hex_number", MIN.replace(b'"stiffness": 100000', b'"stiffness": 0x10')),
    ("utf16_bom", b"\xff\xfe" + MIN.decode().encode("utf-16-le")),
    ("nul_byte_inside", MIN[:10] + b"\x00" + MIN[10:]),
    ("nul_byte_in_key", MIN.replace(b'"domain"', b'"dom\x00ain"')),
    ("invalid_utf8_in_key", MIN.replace(b'"domain"', b'"dom\xff\xfeain"')),
    ("overlong_utf8_in_string", MIN[:-1] + b', "x\xc0\xaf": 1}'),
    ("lone_surrogate_escape", MIN[:-1] + b', "\\ud800": 1}'),
    ("control_char_in_string", MIN[:-1] + b', "a\x01b": 1}'),
    ("binary_garbage", bytes(range(256)) * 4),
]:
    scene_case(f"json_{name}", text, ["invalid JSON"])
# Non-finite numbers JSON does allow to be written: 1e999 overflows a double.
for path in [["dt"], ["material", "stiffness"], ["small", "particles", 0, 1]]:
    for sign in ["", "-"]:
        text = json.dumps(with_value(BASE, path, 12345.678)).replace("12345.678", sign + "1e999").encode()
        scene_case(f"overflow_{'minus_' if sign else ''}{'_'.join(str(p) for p in path)}", text,
                   [f"'{path_text(path)}'", sign + "1e999", "number overflow"])
field_case("invalid_utf8_unknown_key_is_printable", BASE, ["x\u00e9"], 1, "unknown field")
scene_case("unknown_key_with_newline", with_value(BASE, ["a\nb"], 1), ["unknown field"])
field_case("emoji_key_cut_inside_limit", BASE, ["\U0001F600" * 40], 1, "unknown field")
field_case("long_array_value_cut", S, ["gravity"], list(range(1000)), "must be an array of 2 numbers")
field_case("long_string_value_cut", S, ["bodies", 0, "shape"], "b" * 5000, "must be \"box\"")
scene_case("many_small_particles_one_bad",
           with_value(BASE, ["small", "particles"], [[0.5, 0.5, 0, 0]] * 999 + [[0.5, 0.5, 0, "fast"]]),
           ["'small.particles[999][3]'", '"fast"', "must be a number"])
scene_case("nesting_65_deep", ("[" * 65 + "]" * 65).encode(), ["nested more than 64"])
scene_case("nesting_65_deep_in_field", (MIN[:-1] + b', "x": ' + b"[" * 64 + b"]" * 64 + b"}"), ["'x", "nested more than 64"])

# ---------------------------------------------------------------------------
# Files that are not scenes, made at test time (run_corpus.py's makers).

RUN_ARGS = ["run", "{scene}", "--steps", "1", "--quiet", "--out", "{out}", "--report", "{report}"]
for make, expect in [
    ("fifo", ["not a regular file"]),
    ("directory", ["is a directory"]),
    ("dangling_symlink", ["cannot open the scene file"]),
    ("symlink_to_directory", ["is a directory"]),
    ("sparse_over_bound", ["more than the 64 MiB allowed"]),
    ("sparse_at_bound_nul", ["invalid JSON"]),
    ("deep_arrays_100000", ["nested more than 64"]),
    ("deep_objects_100000", ["nested more than 64"]),
    ("huge_unknown_key", ["unknown field", "kkk..."]),
    ("huge_string_value", ["'small.fluid.solver'", "sss..."]),
    ("huge_array_value", ["'gravity'", "[0,0,0,"]),
    ("unreadable_file", ["Permission denied"]),
    ("long_path", ["File name too long"]),
]:
    cli_case(f"file_{make}", RUN_ARGS, 1, ["{scene}"] + expect, make=make)
for path, expect in [("/dev/zero", "not a regular file"), ("/dev/null", "not a regular file"),
                     ("/dev/full", "not a regular file"), ("/", "is a directory"),
                     ("/nonexistent/scene.json", "No such file or directory"), ("/proc/self/status", "invalid JSON"),
                     ("/etc/hostname/x.json", "Not a directory")]:
    cli_case("path_" + path.strip("/").replace("/", "_").replace(".", "_") or "path_root", 
             ["run", path, "--steps", "1", "--quiet", "--out", "{out}"], 1, [path, expect])

# ---------------------------------------------------------------------------
# Flags: every option of run and profile at and past its limits.

RUN = ["run", "{good}", "--quiet", "--mode", "reference", "--out", "{out}", "--report", "{report}"]
for flag, values in [
    ("--steps", ["-1", "abc", "1.5", "1e3", "", "+1", " 1", "0x10", "9223372036854775808", "99999999999999999999"]),
    ("--threads", ["-1", "4097", "4294967297", "abc", "", "1.0"]),
    ("--pocl-threads", ["-1", "4097", "100000", "2.5", ""]),
]:
    for v in values:
        tag = {"": "empty", " 1": "space_1", "+1": "plus_1"}.get(v, v.replace("-", "minus_").replace(".", "_"))
        cli_case(f"flag_run{flag[1:].replace('-', '_')}_{tag}", RUN + [flag, v], 2, [flag + ": ", f"'{v}'"])
for flag, values in [("--mode", ["quantum", "", "HETERO", "hetero,cpu"]), ("--memory", ["both", ""]),
                     ("--sort", ["sideways", "on", ""])]:
    for v in values:
        cli_case(f"flag_run{flag[1:]}_{v.replace(',', '_') or 'empty'}", RUN + [flag, v], 2, [flag + ": ", f"'{v}'"])
for flag in ["--steps", "--threads", "--pocl-threads", "--mode", "--memory", "--sort", "--device", "--out", "--report"]:
    cli_case(f"flag_run{flag[1:].replace('-', '_')}_without_value", ["run", "{good}", flag], 2, [flag, "missing"])
cli_case("flag_run_huge_steps_value", RUN + ["--steps", "9" * 100000], 2, ["--steps: ", "'999", "...'"])
cli_case("flag_run_huge_mode_value", RUN + ["--mode", "q" * 100000], 2, ["--mode: ", "qqq..."])
cli_case("flag_run_unknown_flag", RUN + ["--bogus"], 2, ["--bogus"])
cli_case("flag_run_quiet_with_value", ["run", "{good}", "--quiet=maybe"], 2, ["--quiet"])
cli_case("flag_run_extra_argument", RUN + ["extra.json"], 2, ["not expected", "extra.json"])
cli_case("flag_run_huge_extra_argument", RUN + ["x" * 100000], 2, ["not expected", "xxx..."])
cli_case("flag_run_no_scene", ["run"], 2, ["SCENE is required"])
cli_case("flag_run_no_scene_only_flags", ["run", "--steps", "1"], 2, ["SCENE is required"])
cli_case("flag_no_command", [], 2, ["run, profile or devices"])
cli_case("flag_unknown_command", ["frobnicate"], 2, ["unknown command 'frobnicate'"])
cli_case("flag_unknown_command_huge", ["f" * 100000], 2, ["unknown command", "fff..."])
cli_case("flag_unknown_top_level_option", ["--frob"], 2, ["--frob"])
cli_case("flag_devices_extra_argument", ["devices", "extra"], 2, ["not expected", "extra"])
cli_case("flag_devices_unknown_flag", ["devices", "--all"], 2, ["--all"])

# --device: exit 1, no such device.
for tag, v in [("index_past_end", "999"), ("index_huge", "99999999999999999999"), ("no_match", "quantum-chip"),
               ("negative", "-1"), ("huge_name", "z" * 100000)]:
    cli_case(f"flag_run_device_{tag}", ["run", "{good}", "--steps", "1", "--quiet", "--out", "{out}", "--device", v], 1,
             ["--device", v if len(v) < 60 else "zzz..."])

# --out and --report: refused before the scene loads (exit 1) or as usage (2).
for flag in ["--out", "--report"]:
    f = flag[2:]
    base = ["run", "{good}", "--steps", "1", "--quiet", "--mode", "reference"]
    cli_case(f"output_{f}_missing_folder", base + [flag, "{tmp}/no/such/folder/x"], 1, [flag, "cannot write '{tmp}/no/such/folder/x'"])
    cli_case(f"output_{f}_is_directory", base + [flag, "{outdir}"], 1, [flag, "cannot write '{outdir}'", "it is a directory"])
    cli_case(f"output_{f}_under_a_file", base + [flag, "{good}/x"], 1, [flag, "cannot write '{good}/x'"])
    cli_case(f"output_{f}_empty_name", base + [flag, ""], 1, [flag, "cannot write ''", "the name is empty"])
    cli_case(f"output_{f}_full_disk", base + [flag, "/dev/full"], 1, [flag, "'/dev/full'", "No space left on device"])
    cli_case(f"output_{f}_is_the_scene", base + [flag, "{good}"], 2, [flag, "names the scene file"])
    cli_case(f"output_{f}_fifo_without_reader", base + [flag, "{tmp}/fifo"], 1, [flag, "a FIFO that no process reads"],
             make_output="fifo")
    cli_case(f"output_{f}_huge_name", base + [flag, "{tmp}/" + "n" * 100000], 1, [flag, "cannot write", "nnn..."])
cli_case("output_out_and_report_same_file", ["run", "{good}", "--out", "{out}", "--report", "{out}"], 2,
         ["--out and --report name the same file"])
# An old output survives a bad scene: with the corpus's own bad scene.
cli_case("output_old_file_survives_bad_scene",
         ["run", "{scene}", "--steps", "1", "--quiet", "--out", "{out}", "--report", "{report}"], 1,
         ["{scene}", "'material.restitution'"], scene="scenes/material_restitution_over_one.json", keep_old=True)

# hetsim profile.
PROFILE = ["profile", "{good}", "--out", "{outdir}/profile"]
for flag, values in [("--steps", ["0", "10001", "-1", "abc", "", "99999999999999999999"]),
                     ("--window-ms", ["inf", "-inf", "nan", "-1", "1e12", "10000.001", "abc", "", "0x10"]),
                     ("--runs", ["warp", ","])]:
    for v in values:
        tag = v.replace("-", "minus_").replace(".", "_").replace(",", "_comma_") or "empty"
        cli_case(f"flag_profile{flag[1:].replace('-', '_')}_{tag}", PROFILE + [flag, v], 2, [flag + ": "] + ([f"'{v}'"] if v == "warp" else []))
cli_case("flag_profile_runs_one_unknown", PROFILE + ["--runs", "shared,warp"], 2, ["--runs: ", "unknown run 'warp'"])
cli_case("flag_profile_runs_empty", PROFILE + ["--runs", ""], 2, ["--runs: ", "unknown run ''"])
cli_case("flag_profile_runs_twice", PROFILE + ["--runs", "shared,shared"], 2, ["--runs: ", "'shared' is given twice"])
cli_case("flag_profile_runs_huge", PROFILE + ["--runs", "r" * 100000], 2, ["--runs: ", "rrr..."])
cli_case("flag_profile_no_scene", ["profile"], 2, ["SCENE is required"])
cli_case("flag_profile_out_under_a_file", ["profile", "{good}", "--steps", "1", "--runs", "reference", "--out", "{good}/p"],
         1, ["--out", "{good}/p"])
cli_case("profile_bad_scene", ["profile", "{scene}", "--steps", "1", "--runs", "reference", "--out", "{outdir}/profile"], 1,
         ["{scene}", "'material.restitution'"], scene="scenes/material_restitution_over_one.json")

# ---------------------------------------------------------------------------
# Good controls: the runner must see these pass, or it tests nothing.

cli_case("good_run_reference", ["run", "{good}", "--steps", "1", "--quiet", "--mode", "reference", "--out", "{out}",
                                "--report", "{report}"], 0, [], produces=["out.csv", "report.json"])
cli_case("good_run_hetero", ["run", "{good}", "--steps", "1", "--quiet", "--out", "{out}"], 0, [], produces=["out.csv"])
cli_case("good_run_zero_steps", ["run", "{good}", "--steps", "0", "--quiet", "--mode", "cpu", "--threads", "1",
                                 "--report", "{report}"], 0, [], produces=["report.json"])
cli_case("good_run_limits", ["run", "{good}", "--steps", "1", "--quiet", "--mode", "cpu", "--threads", "4096",
                             "--pocl-threads", "4096", "--sort", "full"], 0, [])
cli_case("good_run_full_scene", ["run", "{scene}", "--steps", "1", "--quiet", "--mode", "reference", "--out", "{out}"], 0, [],
         scene="scenes/good_full.json", produces=["out.csv"])
cli_case("good_profile", ["profile", "{good}", "--steps", "1", "--runs", "reference", "--window-ms", "10000",
                          "--out", "{outdir}/profile"], 0, [], produces=["profile"], stdout=True)
cli_case("good_devices", ["devices"], 0, [], stdout=True)
# nlohmann skips a UTF-8 byte-order mark: such a scene is valid.
cli_case("good_utf8_bom", ["run", "{scene}", "--steps", "1", "--quiet", "--mode", "reference"], 0, [],
         scene="scenes/good_utf8_bom.json")


def main():
    scenes = os.path.join(HERE, "scenes")
    shutil.rmtree(scenes, ignore_errors=True)
    os.makedirs(scenes)
    SCENES["good_minimal"] = (json.dumps(BASE, indent=1) + "\n").encode()
    SCENES["good_utf8_bom"] = b"\xef\xbb\xbf" + json.dumps(BASE).encode()
    SCENES["good_full"] = (json.dumps(full_scene(), indent=1) + "\n").encode()
    for name, text in SCENES.items():
        with open(os.path.join(scenes, name + ".json"), "wb") as f:
            f.write(text)
    names = [c["name"] for c in CASES]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        sys.exit(f"duplicate case names: {duplicates}")
    for c in CASES:
        if "scene" in c and c["scene"][len("scenes/"):-len(".json")] not in SCENES:
            sys.exit(f"{c['name']}: no scene {c['scene']}")
    with open(os.path.join(HERE, "cases.json"), "w") as f:
        json.dump({"good_scene": "scenes/good_minimal.json", "cases": CASES}, f, indent=1, ensure_ascii=True)
        f.write("\n")
    print(f"{len(CASES)} cases, {len(SCENES)} scene files")


if __name__ == "__main__":
    main()
