"""Errors arrive as hetsim exceptions whose str() is the CLI's line without its prefix."""
import json

import pytest

import hetsim
from conftest import mixed_scene, run_cli

CLI_ERROR = "hetsim: error: "


def cli_error(*args, prefix=CLI_ERROR):
    """The CLI's one error line, without its prefix."""
    status, stderr = run_cli(*args)
    lines = [line for line in stderr.splitlines() if line.startswith(prefix)]
    assert len(lines) == 1, stderr
    return status, lines[0][len(prefix):]


def test_a_bad_scene_file_is_a_scene_error_with_the_clis_message(scene_file):
    scene = mixed_scene()
    scene["small"]["fills"][0]["count"] = -3
    path = scene_file(scene)
    status, message = cli_error("run", path, "--steps", 1, "--quiet")
    assert status == 1
    with pytest.raises(hetsim.SceneError) as raised:
        hetsim.Simulation(path)
    assert str(raised.value) == message
    assert isinstance(raised.value, ValueError) and isinstance(raised.value, hetsim.Error)
    assert str(path) in message and "count" in message  # it names the file and the field


def test_a_bad_dict_names_the_field_as_the_file_does(scene_file):
    scene = mixed_scene()
    scene["gravity"] = [0, "down"]
    _, message = cli_error("run", scene_file(scene), "--steps", 1, "--quiet")
    with pytest.raises(hetsim.SceneError) as raised:
        hetsim.Simulation(scene)
    assert str(raised.value).startswith("<dict>: ")
    assert str(raised.value)[len("<dict>"):] == message[len(str(scene_file(scene))):]


def test_a_missing_or_unreadable_scene_is_a_scene_error(tmp_path):
    for path in (tmp_path / "missing.json", tmp_path):
        status, message = cli_error("run", path, "--steps", 1, "--quiet")
        with pytest.raises(hetsim.SceneError) as raised:
            hetsim.Simulation(path)
        assert str(raised.value) == message


def test_an_unknown_device_is_a_device_error_with_the_clis_message(scene_file):
    path = scene_file(mixed_scene())
    status, message = cli_error("run", path, "--steps", 1, "--quiet", "--device", "no-such-device")
    assert status == 1
    with pytest.raises(hetsim.DeviceError) as raised:
        hetsim.Simulation(path, device="no-such-device")
    assert str(raised.value) == message and "no-such-device" in message


def test_a_blow_up_is_a_blow_up_error_and_the_report_says_so(scene_file, tmp_path):
    scene = mixed_scene()
    del scene["large"]
    scene["small"] = {"radius": 0.01, "density": 1000, "particles": [[0.5, 0.5, 0, 0], [0.3, 0.5, 1e4, 0]]}
    path = scene_file(scene)
    cli_report = tmp_path / "cli.json"
    status, message = cli_error("run", path, "--steps", 5, "--quiet", "--mode", "cpu", "--report", cli_report,
                                prefix="hetsim: ")
    assert status == 3
    sim = hetsim.Simulation(path, mode="cpu")
    start = sim.positions.copy()
    with pytest.raises(hetsim.BlowUpError) as raised:
        sim.step(5)
    error = raised.value
    assert str(error) == message
    assert (error.step, error.group, error.id, error.non_finite) == (0, "small", 1, False)
    assert sim.steps == 0 and (sim.positions == start).all()  # the last good state
    sim.write_report(tmp_path / "module.json")
    mine, cli = json.loads((tmp_path / "module.json").read_text()), json.loads(cli_report.read_text())
    assert mine["status"] == cli["status"] == "blow_up" and mine["error"] == cli["error"] == message


def test_an_output_that_cannot_be_written_is_an_output_error_and_leaves_nothing(scene_file, tmp_path):
    path = scene_file(mixed_scene())
    target = tmp_path / "no-such-folder" / "out.csv"
    status, message = cli_error("run", path, "--steps", 1, "--quiet", "--out", target)
    assert status == 1 and message.startswith("--out: ")
    sim = hetsim.Simulation(path, mode="cpu")
    for write in (sim.write_csv, sim.write_report):
        with pytest.raises(hetsim.OutputError) as raised:
            write(target)
        assert str(raised.value) == message[len("--out: "):]
        assert isinstance(raised.value, OSError)
    assert not target.parent.exists()


@pytest.mark.parametrize("options,expected", [
    (dict(mode="warp"), "unknown mode 'warp' (expected hetero, gpu, cpu or reference)"),
    (dict(memory="virtual"), "unknown memory mode 'virtual' (expected shared or copy)"),
    (dict(sort="bubble"), "unknown sort mode 'bubble' (expected off, incremental or full)"),
    (dict(threads=-1), "threads must be >= 0 (0 = all cores), got -1"),
    (dict(mode="gpu", sort="full"), "Z-order sorting runs on the CPU threads of the hetero and cpu modes, not in mode gpu; use --sort off"),
])
def test_a_bad_option_is_an_option_error(options, expected):
    with pytest.raises(hetsim.OptionError) as raised:
        hetsim.Simulation(mixed_scene(), **options)
    assert str(raised.value) == expected and isinstance(raised.value, ValueError)


def test_a_scene_of_another_type_or_a_negative_step_count_is_refused():
    with pytest.raises(TypeError, match="scene must be a path"):
        hetsim.Simulation(42)
    with pytest.raises(hetsim.OptionError, match="n must be >= 0, got -1"):
        hetsim.Simulation(mixed_scene(), mode="cpu").step(-1)
