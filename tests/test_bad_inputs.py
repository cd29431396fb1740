"""Bad input through the command line: each case exits with code 2 and a message that names the field
(and the value given, the file or the option): the names, not the wording, are checked.

Scene files, ``--set`` values, command-line options, result files and sweep
specs; nothing is solved for any of them (issue 6 §3).
"""
from __future__ import annotations

import numpy as np
import pytest

from fem_rod.cli import main
from tests.conftest import SCENES, assert_names

NOMINAL = str(SCENES / "nominal.toml")

# case: (file text, what the message names: the field, and the value given where there is one)
SCENE_FILES = {
    "unknown key": ("[body]\nEIx = 1.0\n", ["EIx", "[body]"]),
    "unknown section": ("[bodyy]\nEI = 1.0\n", ["bodyy"]),
    "not toml": ("[body\nEI = 1", ["TOML"]),
    "negative stiffness": ("[body]\nEI = -2.0\n", ["body.EI", "-2.0"]),
    "zero axial stiffness": ("[body]\nEA = 0.0\n", ["body.EA", "0.0"]),
    "nan damping": ("[body]\nalpha = nan\n", ["body.alpha", "nan"]),
    "infinite friction": ("[ground]\nkappa2 = inf\n", ["ground.kappa2", "inf"]),
    "string for number": ("[ground]\nkappa1 = \"low\"\n", ["ground.kappa1", "low"]),
    "bool for number": ("[numerics]\nN = true\n", ["numerics.N", "True"]),
    "float node count": ("[numerics]\nN = 10.5\n", ["numerics.N", "10.5"]),
    "one node": ("[numerics]\nN = 1\n", ["numerics.N", "1"]),
    "zero time step": ("[numerics]\ndt = 0.0\n", ["numerics.dt", "0.0"]),
    "unknown scheme": ("[numerics]\nscheme = \"rk45\"\n", ["numerics.scheme", "rk45"]),
    "unknown units": ("units = \"imperial\"\n", ["units", "imperial"]),
    "si without length": ("units = \"SI\"\n[body]\nmass_per_length = 1.0\nEI = 1.0\n", ["body.length"]),
    "si negative mass": ("units = \"SI\"\n[body]\nlength = 1.0\nmass_per_length = -1.0\nEI = 1.0\n",
                         ["body.mass_per_length", "-1.0"]),
    "bad envelope": ("[actuation]\nenvelope = [[0.5, 1.0], [0.2, 1.0]]\n", ["actuation", "envelope"]),
    "half directional friction": ("[ground]\nkappa1_forward = 0.2\n", ["ground", "kappa1_forward", "kappa1_backward"]),
    "velocity with 4 components": ("[initial]\nvelocity = [1.0, 0.0, 0.0, 0.0]\n", ["initial", "velocity"]),
    "mode velocity without mode": ("[initial]\nmode_velocity = 1.0\n", ["initial", "mode_velocity", "mode"]),
    "unknown end kind": ("[ends]\ntail = \"welded\"\n", ["ends.tail.kind", "welded"]),
    "force on a clamp": ("[ends.head]\nkind = \"clamped\"\nforce = [1.0, 0.0, 0.0]\n",
                         ["ends.head", "force", "kind", "free"]),
    "natural shape without curvature": ("[initial]\nshape = \"natural\"\n",
                                        ["initial.shape", "body.natural_curvature"]),
    "out-of-plane spin in 2D": ("[initial]\nspin = 1.0\nspin_axis = [1.0, 0.0, 0.0]\n",
                                ["initial", "spin_axis", "dim"]),
    "bad dimension": ("dim = 4\n", ["dim", "4"]),
    "bad protocol": ("[run]\nprotocol = \"forever\"\n", ["run.protocol", "forever"]),
    "zero periods": ("[run]\nperiods = 0\n", ["run.periods", "0"]),
}


@pytest.mark.parametrize("case", sorted(SCENE_FILES))
def test_bad_scene_file(case, tmp_path, capsys):
    text, names = SCENE_FILES[case]
    path = tmp_path / "scene.toml"
    path.write_text(text)
    assert main(["run", str(path), "--quiet"]) == 2
    assert_names(capsys.readouterr().err, path, *names)


COMMAND_LINES = {
    "set without equals": (["run", NOMINAL, "--set", "alpha"], ["--set", "alpha", "NAME=VALUE"]),
    "set unknown name": (["run", NOMINAL, "--set", "damping=1"], ["--set", "damping"]),
    "set out of range": (["run", NOMINAL, "--set", "kappa1=-1"], ["ground.kappa1", "-1"]),
    "set into a value": (["run", NOMINAL, "--set", "body.EI.x=1"], ["--set", "body.EI.x"]),
    "missing scene file": (["run", "no/such/scene.toml"], ["no/such/scene.toml"]),
    "vtk without out": (["run", NOMINAL, "--vtk"], ["--vtk", "--out"]),
    "convergence two levels": (["convergence", NOMINAL, "--nodes", "10,20"], ["--nodes", "--steps-per-period"]),
    "convergence bad numbers": (["convergence", NOMINAL, "--nodes", "a,b,c"], ["--nodes", "a"]),
    "steady protocol in 3D": (["run", NOMINAL, "--protocol", "steady", "--set", "dim=3"],
                              ["run.protocol", "steady", "dim", "3"]),
    "overwrite without out": (["run", NOMINAL, "--overwrite"], ["--overwrite", "--out"]),
    "restart without out": (["run", NOMINAL, "--restart"], ["--restart", "--out"]),
    "same name twice": (["run", NOMINAL, "--set", "alpha=1", "--set", "alpha=2"], ["alpha=1", "alpha=2", "body.alpha"]),
    "si key and group for one field": (["describe", NOMINAL, "--set", "kappa2=1", "--set", "ground.kappa2=2"],
                                       ["kappa2=1", "ground.kappa2=2", "ground.kappa2"]),
    "unset a section that is required": (["run", NOMINAL, "--set", "body=none"], ["[body]"]),
    "unset an unknown key": (["run", NOMINAL, "--set", "numerics.dtt=none"], ["numerics.dtt", "[numerics]"]),
    "adaptive largest step too coarse": (["run", NOMINAL, "--set", "numerics.adaptive=true",
                                          "--set", "numerics.dt_max=0.5"], ["numerics.dt_max", "0.5"]),
    "prescribed end oscillating too fast": (["run", NOMINAL, "--set", "actuation=none", "--set", "ground=none",
                                             "--set", 'ends.head.kind="prescribed"', "--set",
                                             "ends.head.amplitude=[0.0, 0.1, 0.0]", "--set",
                                             "ends.head.frequency=20.0"], ["numerics.dt", "ends.head.frequency"]),
}


@pytest.mark.parametrize("case", sorted(COMMAND_LINES))
def test_bad_command_line(case, capsys):
    argv, names = COMMAND_LINES[case]
    assert main(argv) == 2
    assert_names(capsys.readouterr().err, *names)


def test_missing_result_file(tmp_path, capsys):
    assert main(["animate", str(tmp_path / "none.npz")]) == 2
    assert_names(capsys.readouterr().err, tmp_path / "none.npz")


def test_result_file_that_is_not_a_result(tmp_path, capsys):
    path = tmp_path / "other.npz"
    np.savez(path, x=np.zeros(3))
    assert main(["animate", str(path)]) == 2
    assert_names(capsys.readouterr().err, path)


def test_truncated_result_file(tmp_path, capsys):
    assert main(["run", NOMINAL, "--periods", "1", "--quiet", "--out", str(tmp_path)]) == 0
    path = tmp_path / "result.npz"
    path.write_bytes(path.read_bytes()[:1000])
    assert main(["animate", str(path)]) == 2
    assert_names(capsys.readouterr().err, path)


def test_bad_sweep_spec(tmp_path, capsys):
    pytest.importorskip("xarray")
    spec = tmp_path / "spec.toml"
    spec.write_text(f'scene = "{NOMINAL}"\noutput = "x.nc"\n[axes.alpah]\nvalues = [1.0, 2.0]\n')
    assert main(["sweep", str(spec)]) == 2
    assert_names(capsys.readouterr().err, spec, "alpah")
