"""hetsim.Simulation against the CLI: the same bits, the same outputs and the same error messages."""
import _thread
import json
import threading

import numpy as np
import pytest

import hetsim
from conftest import CLI, MODES, fluid_scene, mixed_scene, read_csv, run_cli, same_bits

STEPS = 40


def arrays(sim):
    return sim.groups, sim.ids, sim.positions, sim.velocities, sim.radii, sim.angles, sim.angular_velocities


def test_a_scene_from_a_file_and_from_a_dict_step_to_the_same_bits(scene_file):
    path = scene_file(mixed_scene())
    from_file = hetsim.Simulation(path, mode="cpu")
    from_str = hetsim.Simulation(str(path), mode="cpu")
    from_dict = hetsim.Simulation(json.loads(path.read_text()), mode="cpu")
    for sim in (from_file, from_str, from_dict):
        sim.step(STEPS)
    for a, b, c in zip(arrays(from_file), arrays(from_str), arrays(from_dict)):
        assert same_bits(a, b) and same_bits(a, c)
    assert from_file.positions.shape == (612, 2)


@pytest.mark.parametrize("name,options,flags", MODES, ids=[m[0] for m in MODES])
def test_stepping_matches_the_cli_csv_bit_for_bit_in_every_mode(name, options, flags, scene_file, tmp_path):
    path = scene_file(mixed_scene())
    out = tmp_path / "cli.csv"
    status, stderr = run_cli("run", path, "--steps", STEPS, "--out", out, "--quiet", *flags)
    assert status == 0, stderr
    sim = hetsim.Simulation(path, **options)
    sim.step(STEPS // 2)  # two calls: step(n) continues where the last one stopped
    sim.step(STEPS - STEPS // 2)
    assert sim.steps == STEPS and sim.time == pytest.approx(STEPS * sim.dt)
    moved = np.any(sim.positions != hetsim.Simulation(path, mode="reference").positions)
    assert moved
    for mine, cli in zip(arrays(sim), read_csv(out)):
        assert same_bits(mine, cli)
    # The module's own CSV is the CLI's, byte for byte.
    sim.write_csv(tmp_path / "module.csv")
    assert (tmp_path / "module.csv").read_bytes() == out.read_bytes()


def test_a_fluid_steps_as_the_cli_and_reports_its_density(scene_file, tmp_path):
    path = scene_file(fluid_scene())
    out, report = tmp_path / "cli.csv", tmp_path / "cli.json"
    status, stderr = run_cli("run", path, "--steps", 20, "--mode", "cpu", "--out", out, "--report", report, "--quiet")
    assert status == 0, stderr
    sim = hetsim.Simulation(path, mode="cpu")
    sim.step(20)
    for mine, cli in zip(arrays(sim), read_csv(out)):
        assert same_bits(mine, cli)
    density = sim.fluid_relative_density()
    assert density.dtype == np.float32 and density.shape == (len(sim.ids),)
    cli_density = json.loads(report.read_text())["fluid"]["relative_density"]
    assert float(density.min()) == cli_density["min"] and float(density.max()) == cli_density["max"]
    assert hetsim.Simulation(scene_file(mixed_scene(), "grains.json"), mode="cpu").fluid_relative_density().size == 0


def test_the_arrays_are_read_only_views_that_follow_the_state(scene_file):
    sim = hetsim.Simulation(scene_file(mixed_scene()), mode="cpu")
    n = 612
    assert sim.positions.shape == (n, 2) and sim.positions.dtype == np.float32
    assert sim.velocities.shape == (n, 2) and sim.velocities.dtype == np.float32
    assert sim.radii.shape == (n,) and sim.radii.dtype == np.float32
    assert sim.ids.shape == (n,) and sim.ids.dtype == np.int32
    assert sim.groups.shape == (n,) and sim.groups.dtype == np.int32
    assert list(sim.groups[:600]) == [hetsim.SMALL] * 600 and list(sim.groups[600:]) == [hetsim.LARGE] * 12
    assert list(sim.ids) == list(range(600)) + list(range(12))
    for view in arrays(sim):
        assert view.base is sim  # no copy: a view whose base is the Simulation
        assert not view.flags.writeable
        with pytest.raises(ValueError):
            view[0] = 0
    before = sim.positions
    kept = np.array(before)
    sim.step(10)
    after = sim.positions
    assert np.shares_memory(before, after)  # the same records, refreshed in place
    assert same_bits(before, after) and not same_bits(kept, after)
    # The views of one record interleave: x, y and vx, vy sit side by side.
    assert np.shares_memory(sim.positions[:, 0], sim.positions) and not np.shares_memory(sim.positions, sim.velocities)
    del sim  # a view keeps the Simulation alive
    assert same_bits(after, np.array(after))


def test_kinetic_energy_and_the_report_match_the_cli(scene_file, tmp_path):
    path = scene_file(mixed_scene())
    report = tmp_path / "cli.json"
    status, stderr = run_cli("run", path, "--steps", STEPS, "--mode", "cpu", "--report", report, "--quiet")
    assert status == 0, stderr
    sim = hetsim.Simulation(path, mode="cpu")
    sim.step(STEPS)
    sim.write_report(tmp_path / "module.json")
    cli, mine = json.loads(report.read_text()), json.loads((tmp_path / "module.json").read_text())
    assert list(mine) == list(cli)
    timed = {"step_ms", "wall_s_per_simulated_s", "phase_ms"}
    for key in cli:
        if key not in timed:
            assert mine[key] == cli[key], key
    assert list(mine["phase_ms"]) == list(cli["phase_ms"])
    assert sim.kinetic_energy() == cli["kinetic_energy"] and list(sim.momentum()) == cli["momentum"]


def test_the_profile_names_every_phase_of_the_last_step(scene_file, tmp_path):
    path = scene_file(mixed_scene())
    report = tmp_path / "cli.json"
    run_cli("run", path, "--steps", 1, "--mode", "cpu", "--report", report, "--quiet")
    sim = hetsim.Simulation(path, mode="cpu")
    sim.step()
    profile = sim.profile()
    assert list(profile) == list(json.loads(report.read_text())["phase_ms"])
    assert profile["step"] > 0 and profile["small_collision"] > 0 and profile["fluid_force"] == 0
    assert all(ms >= 0 for ms in profile.values())


def test_bodies_are_listed(scene_file):
    scene = mixed_scene()
    scene["bodies"] = [{"shape": "box", "size": [0.1, 0.1], "position": [0.5, 0.7], "density": 300}]
    sim = hetsim.Simulation(scene, mode="cpu")
    assert len(sim.bodies()) == 1
    start = sim.bodies()[0]
    sim.step(STEPS)
    body = sim.bodies()[0]
    assert body["shape"] == "box" and len(body["outline"]) == 4
    assert body["mass"] == pytest.approx(0.1 * 0.1 * 300)
    assert body["position"][1] < start["position"][1]  # it falls
    assert hetsim.Simulation(mixed_scene(), mode="cpu").bodies() == []


def test_devices_are_the_clis():
    devices = hetsim.devices()
    assert devices
    status, _ = run_cli("devices")
    assert status == 0
    import subprocess
    listing = subprocess.run([CLI, "devices"], capture_output=True, text=True).stdout
    for d in devices:
        assert f"{d['index']}: {d['name']}\n" in listing
        assert d["type"] in ("gpu", "cpu", "accelerator", "other")


def test_step_releases_the_gil_and_ctrl_c_stops_after_a_step(scene_file, tmp_path):
    sim = hetsim.Simulation(scene_file(mixed_scene()), mode="cpu")
    # Another thread runs while the main one steps (it could not with the GIL
    # held), and its interrupt stops the run after the current step.
    interrupter = threading.Timer(0.5, _thread.interrupt_main)
    interrupter.start()
    with pytest.raises(KeyboardInterrupt):
        sim.step(10**8)
    interrupter.join()
    assert 0 < sim.steps < 10**8
    # A consistent state: the arrays are the one the CSV writes.
    sim.write_csv(tmp_path / "stopped.csv")
    for mine, written in zip(arrays(sim), read_csv(tmp_path / "stopped.csv")):
        assert same_bits(mine, written)
    sim.step()  # and it goes on


def test_a_simulation_stepping_in_one_thread_refuses_another():
    sim = hetsim.Simulation(mixed_scene(), mode="cpu")
    stepping = threading.Thread(target=sim.step, args=(2000,))
    stepping.start()
    refused = None
    while stepping.is_alive() and refused is None:
        try:
            sim.positions
        except hetsim.Error as e:
            refused = str(e)
    stepping.join()
    assert refused == "this Simulation is stepping in another thread"
    assert sim.steps == 2000


def test_grains_turn_and_their_rotation_counts_in_the_kinetic_energy(scene_file):
    scene = mixed_scene()
    sim = hetsim.Simulation(scene_file(scene), mode="cpu")
    sim.step(1500)  # the grains land and roll
    assert np.count_nonzero(sim.angular_velocities) > len(sim.ids) // 10
    assert np.all(np.abs(sim.angles) <= np.pi)
    assert 0.0 < sim.rotational_energy() < sim.kinetic_energy()
    scene["material"]["tangential"] = "viscous"
    still = hetsim.Simulation(scene_file(scene), mode="cpu")
    still.step(200)
    assert not np.any(still.angular_velocities) and still.rotational_energy() == 0.0


def test_neighbour_lists_are_counted_and_change_no_bit(scene_file):
    scene = mixed_scene()
    grid = hetsim.Simulation(scene_file(scene), mode="cpu")
    grid.step(300)
    scene["small"]["neighbour_skin"] = 0.05
    listed = hetsim.Simulation(scene_file(scene), mode="cpu")
    listed.step(300)
    assert grid.neighbour_list_builds == 0
    assert 1 <= listed.neighbour_list_builds <= 300
    assert 1 <= grid.large_list_builds <= 300  # the pool lists its candidates by default
    assert listed.neighbour_list_builds <= listed.large_list_builds <= 300
    assert same_bits(listed.positions, grid.positions) and same_bits(listed.velocities, grid.velocities)
