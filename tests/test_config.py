"""Bad configuration stops before any solve, with a message that names the key."""

import argparse
import copy
import os
import tomllib

import numpy as np
import pytest
from conftest import cli

from design.config import CONFIG_DIR, ConfigError, config_from_dict, load_axis


def _data(axis="pitch"):
    return tomllib.loads((CONFIG_DIR / f"{axis}.toml").read_text())


@pytest.mark.parametrize("mutate, key", [
    (lambda d: d["physical"].update(empty_mass=-2.5), "physical.empty_mass"),
    (lambda d: d["physical"].update(empty_mass=0.0), "physical.empty_mass"),
    (lambda d: d["plant"].update(torque_limit=0.5), "plant.torque_limit"),
    (lambda d: d["plant"].update(torque_limit=-1.0), "plant.torque_limit"),
    (lambda d: d["plant"].update(torque_lag=0.0), "plant.torque_lag"),
    (lambda d: d["grid"].update(x3=[], x2_halfwidth=[]), "grid.x3"),
    (lambda d: d["grid"].update(x3=[10.32], x2_halfwidth=[9.5]), "grid.x3"),
    (lambda d: d["grid"].update(x2_halfwidth=[9.5, 9.0]), "grid.x2_halfwidth"),
    (lambda d: d["grid"].update(x3=[10.32, -9.699, 9.017, 8.190, 7.236, 6.215]), "grid.x3[1]"),
    (lambda d: d["plant"].update(dampning=0.02), "plant.dampning"),
    (lambda d: d.update(colour="red"), "colour"),
    (lambda d: d["plant"].pop("damping"), "plant.damping"),
    (lambda d: d["gains"]["kd"].update(lower=5.0, upper=1.0), "gains.kd.upper"),
    (lambda d: d["surfaces"].update(kp="lowess"), "surfaces.kp"),
    (lambda d: d["objective"].update(max_sensitivity=0.9), "objective.max_sensitivity"),
    (lambda d: d["objective"].update(max_sensitivity=[2.0, 2.0]), "objective.max_sensitivity: 2 values for 6"),
    (lambda d: d["objective"].update(max_sensitivity=[2.0, 2.0, 0.8, 2.0, 2.0, 2.0]), "objective.max_sensitivity[2]"),
    (lambda d: d["cases"]["5kg"].update(inertia=0.0), "cases.5kg.inertia"),
    (lambda d: d["physical"].update(empty_cp=-0.5), "physical"),
    # sizes and ranges no real design has: refused before any work, naming the key
    (lambda d: d["grid"].update(x3=[10.32, 9.699, 9.699, 8.190, 7.236, 6.215]), "grid.x3[2]"),  # a level twice
    (lambda d: d["grid"].update(x2_points=10**9), "grid.x2_points"),
    (lambda d: d["scenario"].update(step=1e-9), "scenario.step"),
    (lambda d: d["objective"].update(frequency_points=10**8), "objective.frequency_points"),
    (lambda d: d["scenario"].update(tilt_deg=1e308), "scenario.tilt_deg"),
    (lambda d: d["stairs"].update(tilt_deg=-1e308), "stairs.tilt_deg"),
    (lambda d: d["gains"]["kp"].update(typical=500.0), "gains.kp.typical"),  # bounds [0.1, 50]
    (lambda d: d["physical"].update(luggage_mass=[0.0, 2.0, 1.0, 3.0, 4.0, 5.0]), "physical.luggage_mass[2]"),
])
def test_bad_configuration_names_the_key(mutate, key):
    data = copy.deepcopy(_data())
    mutate(data)
    with pytest.raises(ConfigError) as info:
        config_from_dict(data)
    assert str(info.value).startswith(key), str(info.value)


def test_per_level_ms_bound_is_linear_in_x3_between_levels():
    cfg = load_axis("roll")  # [1.9, 1.75, 1.8, ...] at X3 = 98.039, 66.445, 50.251, ...
    assert cfg.max_sensitivity_at(98.039) == pytest.approx(1.9)
    assert cfg.max_sensitivity_at(66.445) == pytest.approx(1.75)
    assert cfg.max_sensitivity_at((98.039 + 66.445) / 2) == pytest.approx(1.825)
    assert cfg.max_sensitivity_at(200.0) == pytest.approx(1.9)  # constant beyond the grid
    assert load_axis("pitch").max_sensitivity_at(7.0) == 2.0


def test_torque_limit_message_gives_holding_torque():
    data = _data()
    data["plant"]["torque_limit"] = 0.8
    with pytest.raises(ConfigError, match=r"holding torque 0\.928"):  # 9.5 / 10.32 (docs/method.md §5)
        config_from_dict(data)


def test_shipped_configurations_load():
    for axis in ("pitch", "roll"):
        cfg = load_axis(axis)
        assert cfg.axis == axis
        assert len(cfg.grid.points()[1]) == 246
    # roll empty box is Table 1's (paper §2.4): X1 = -M g CP / J = -44.333, X3 = 98.039
    roll = load_axis("roll")
    assert roll.x_empty[0] == pytest.approx(-44.333, abs=5e-4)
    assert roll.gains["kp"].fixed == 1.2 and roll.gains["kp"].bounds == (1.2, 1.2)   # paper §3.1


def test_digest_changes_with_content():
    a = load_axis("pitch")
    data = _data()
    data["plant"]["damping"] = 0.03
    assert config_from_dict(data).digest() != a.digest()
    assert load_axis("pitch").digest() == a.digest()


def test_cli_bad_configuration_exits_2_before_solving(tmp_path):
    data = (CONFIG_DIR / "pitch.toml").read_text().replace("empty_mass = 2.5", "empty_mass = -2.5")
    path = tmp_path / "bad.toml"
    path.write_text(data)
    out = tmp_path / "out"
    code, _, err = cli("surfaces", "--axis", path, "--out", out, "--no-cache")
    assert code == 2
    assert "physical.empty_mass" in err
    assert not out.exists()


def test_dense_config_carries_the_per_level_ms_bound():
    from design.studies.validation import dense_config

    cfg = load_axis("roll")
    dense = dense_config(cfg, 2)
    assert len(dense.grid.x3) == len(dense.objective.max_sensitivity) == 11
    assert dense.objective.max_sensitivity[::2] == pytest.approx(cfg.objective.max_sensitivity)
    for x3 in np.linspace(min(cfg.grid.x3), max(cfg.grid.x3), 23):
        assert dense.max_sensitivity_at(x3) == pytest.approx(cfg.max_sensitivity_at(x3))


@pytest.mark.parametrize("content, says", [
    (b"axis = \"pitch\xff\"\n", "not UTF-8 text"),
    (b"[grid\n", "not valid TOML"),
    (None, "a folder, expected a configuration file"),
])
def test_unreadable_configuration_is_one_line_exit_2(tmp_path, content, says):
    """A configuration that is not UTF-8, not TOML or a folder: one line naming it, exit 2, no
    traceback, before any work."""
    path = tmp_path / "axis.toml"
    if content is None:
        path.mkdir()
    else:
        path.write_bytes(content)
    code, _, err = cli("montecarlo", "--axis", path, "--runs", "1", "--out", tmp_path / "mc.json")
    assert code == 2, err
    assert err.strip().splitlines() == [f"configuration error: {path}: " + err.split(": ", 2)[2].strip()]
    assert says in err


@pytest.mark.parametrize("argv, says", [
    (["montecarlo", "--runs", "0"], "argument --runs: expected an integer >= 1, got '0'"),
    (["montecarlo", "--runs", "-3"], "argument --runs: expected an integer >= 1, got '-3'"),
    (["montecarlo", "--jobs", "0"], "argument --jobs: expected a number of workers >= 1 or -1"),
    (["coupled", "--seed", "-1"], "argument --seed: expected an integer in [0, 4294967295], got '-1'"),
    (["report", "--density", "0"], "argument --density: expected an integer >= 1"),
    (["montecarlo", "--out", "{tmp}"], "is a folder, expected a file"),
    (["montecarlo", "--out", "{tmp}/no/such/folder/mc.json"], "no folder"),
    (["coupled", "--out", "{tmp}/dangling.json"], "a link to nothing"),
    (["coupled", "--out", "{tmp}/file/mc.json"], "no folder"),
    (["surfaces", "--out", "{tmp}/file"], "not a folder"),
    (["front", "--out", "/dev/null"], "--out /dev/null: not a regular file"),   # renamed over, it would be gone
    (["calibrate", "--out", "{tmp}/fifo"], "not a regular file"),
    (["export-c", "surfaces/pitch.json", "--out", "/dev/null"], "--out /dev/null: not a folder"),
    (["simulate", "--axis", "roll", "--surfaces", "surfaces/pitch.json", "--case", "empty"],
     "the pitch axis's surfaces, not the roll axis's"),
    (["simulate", "--log", "{tmp}"], "--log {tmp}: is a folder, expected a file"),
    (["simulate", "--axis", "Pitch"], "--axis Pitch: not an axis (pitch, roll) nor a configuration file"),
    # inputs: a device or a FIFO would never end or fill the memory; a file beyond its kind's size limit
    (["export-c", "/dev/zero", "--out", "{tmp}"], "/dev/zero: not a regular file"),
    (["replay", "/dev/zero", "--surfaces", "surfaces/pitch.json", "--out", "{tmp}"], "/dev/zero: not a regular file"),
    (["replay", "{tmp}/fifo", "--surfaces", "surfaces/pitch.json", "--out", "{tmp}"], "not a regular file"),
    (["replay", "{tmp}/huge.json", "--surfaces", "surfaces/pitch.json", "--out", "{tmp}"],
     "300.0 MB, more than the 256 MB a sensor log may be"),
    (["replay", "examples/logs/pitch_stairs_3kg.csv", "--surfaces", "/dev/zero", "--out", "{tmp}"],
     "--surfaces /dev/zero: not a regular file"),
    (["simulate", "--axis", "/dev/zero"], "--axis /dev/zero: not a regular file"),
    (["simulate", "--surfaces", "{tmp}/fifo"], "--surfaces {tmp}/fifo: not a regular file"),
    (["montecarlo", "--axis", "{tmp}/huge.json", "--out", "{tmp}/mc.json"],
     "300.0 MB, more than the 1 MB a configuration may be"),
])
def test_bad_arguments_are_refused_before_any_work(tmp_path, argv, says):
    """Counts, workers, seeds and outputs are checked before the work starts (a study that found
    out at its end would lose its results): one line, exit 2."""
    (tmp_path / "dangling.json").symlink_to(tmp_path / "nothing")
    (tmp_path / "file").write_text("")
    os.mkfifo(tmp_path / "fifo")
    with open(tmp_path / "huge.json", "wb") as f:   # sparse: 300 MB on paper, nothing on the disk
        f.truncate(300 << 20)
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    code, _, err = cli(*argv)
    assert code == 2, err
    assert says.replace("{tmp}", str(tmp_path)) in err
    assert err.strip().splitlines()[-1].count("error") == 1


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="needs Linux's /proc, a folder no one can write a file in")
def test_an_output_folder_that_cannot_be_written_is_refused_first(tmp_path):
    """Writability is tried, not guessed from permission bits (root passes every os.access)."""
    code, _, err = cli("coupled", "--out", "/proc/coupled.json")
    assert code == 2 and "/proc cannot be written" in err, err


def test_every_option_has_its_help_and_every_command_an_example():
    from design.cli import _parser

    commands = next(a for a in _parser()._actions if isinstance(a, argparse._SubParsersAction)).choices
    for name, p in commands.items():
        assert [a.dest for a in p._actions if not a.help] == [], name
        assert p.epilog and p.epilog.startswith(f"example: python -m design {name}"), name


def test_check_refuses_a_device_a_fifo_and_a_huge_file_each_in_one_line(tmp_path):
    """check reports one line per problem on its output; a file it must not read is one of them."""
    os.mkfifo(tmp_path / "fifo")
    with open(tmp_path / "huge.json", "wb") as f:
        f.truncate(300 << 20)
    code, out, _ = cli("check", "/dev/zero", tmp_path / "fifo", tmp_path / "huge.json", "surfaces/pitch.json")
    assert code == 2
    assert out.strip().splitlines() == [
        "/dev/zero: not a regular file", f"{tmp_path / 'fifo'}: not a regular file",
        f"{tmp_path / 'huge.json'}: 300.0 MB, more than the 16 MB a surface file may be"]
