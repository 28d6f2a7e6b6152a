"""The checkpoint and the ParaView time series from Python: the same files,
and the same bits, as `hetsim run --checkpoint/--resume` and `--vtk`."""
import xml.etree.ElementTree as ET

import pytest

import hetsim
from conftest import fluid_scene, mixed_scene, same_bits


def state(sim):
    return [sim.positions.copy(), sim.velocities.copy(), sim.ids.copy(), sim.groups.copy()]


@pytest.mark.parametrize("mode", ["cpu", "hetero", "reference"])
def test_a_resumed_simulation_continues_bit_for_bit(mode, tmp_path):
    straight = hetsim.Simulation(mixed_scene(), mode=mode, sort="incremental" if mode != "reference" else "off")
    straight.step(40)
    checkpoint = tmp_path / "run.ck"
    straight.write_checkpoint(checkpoint)
    straight.step(40)

    # Resumed in another mode and thread count than the one that wrote it.
    resumed = hetsim.Simulation(mixed_scene(), mode="cpu", threads=1)
    resumed.resume(checkpoint)
    assert resumed.steps == 40
    resumed.step(40)
    assert resumed.steps == straight.steps and resumed.time == straight.time
    for a, b in zip(state(straight), state(resumed)):
        assert same_bits(a, b)


def test_a_checkpoint_of_another_scene_is_refused_and_changes_nothing(tmp_path):
    sim = hetsim.Simulation(mixed_scene(), mode="cpu")
    sim.step(5)
    checkpoint = tmp_path / "run.ck"
    sim.write_checkpoint(checkpoint)
    other = hetsim.Simulation(fluid_scene(), mode="cpu")
    before = state(other)
    with pytest.raises(hetsim.Error, match="another scene"):
        other.resume(checkpoint)
    assert other.steps == 0
    for a, b in zip(before, state(other)):
        assert same_bits(a, b)


def test_a_vtk_series_lists_each_written_step_with_its_time(tmp_path):
    sim = hetsim.Simulation(fluid_scene(), mode="cpu")
    series = hetsim.VtkSeries(tmp_path / "series")
    for _ in range(3):
        series.write(sim)
        sim.step(2)
    assert series.steps_written == 3
    datasets = ET.parse(tmp_path / "series" / "particles.pvd").getroot().iter("DataSet")
    times = [float(d.get("timestep")) for d in datasets]
    assert times == pytest.approx([0.0, 2 * sim.dt, 4 * sim.dt], rel=1e-6)
    for name in ("particles_000000.vtp", "particles_000002.vtp", "particles_000004.vtp"):
        assert (tmp_path / "series" / name).stat().st_size > 0


def test_an_unwritable_vtk_folder_is_an_output_error():
    with pytest.raises(hetsim.OutputError):
        hetsim.VtkSeries("/proc/hetsim-cannot-write-here")
