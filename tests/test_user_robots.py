"""User robots: a robot file named by a study, an installed entry point, and clear errors (exit 2).

The README's "Adding a robot" tutorial is this file's first test: a robot module and a study
in a temporary directory outside the repository, run through ``isocull run`` in two separate
processes with an edit of the kernel in between (the compile cache must not serve stale code).
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import pytest

from isocull.cli.main import main
from isocull.api import cull
from isocull.robots import get_robot
from isocull.study import load_study, parse_study

ARM = '''
import math
from dataclasses import dataclass
from typing import ClassVar

from numba import njit

from isocull.robots import MatrixSpec, RobotBase


@njit(cache=True)
def _jacobian(p, x, out):            # p: the fields' values in field order; x: the pose
    l = p[0]
    r = math.hypot(x[0], x[1])
    if r > l:                        # unreachable: return the distance to the reachable set
        return r - l
    out[0, 0] = 1.0
    out[0, 1] = 0.0
    out[1, 0] = 0.0
    out[1, 1] = SCALE * l            # J = Diag(1, SCALE·l): isotropic at l = 1/SCALE
    return 0.0


@dataclass(frozen=True)
class MyArm(RobotBase):
    l: float = 1.0
    name: ClassVar[str] = "my-arm"
    pose: ClassVar[tuple[str, ...]] = ("x", "y")
    matrices: ClassVar[dict] = {"jacobian": MatrixSpec(2, 2, _jacobian, "v = J q̇", "serial")}
'''

STUDY = '''
robot = "my_arm.py:MyArm"      # relative to this file
matrix = "jacobian"

[design.axes]
l = { min = 1.0, max = 4.0, step = 0.5 }

[workspace.axes]
x = { min = 0.0, max = 0.5, step = 0.25 }
y = { value = 0.5 }
'''


def _write(d, scale: float, kernel_extra: str = ""):
    (d / "my_arm.py").write_text(ARM.replace("SCALE", repr(scale)) + kernel_extra)
    (d / "study.toml").write_text(STUDY)


def _run_cli(d) -> dict:
    out = subprocess.run([sys.executable, "-m", "isocull", "run", "study.toml", "--json"], cwd=d,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def test_robot_file_through_the_cli_in_two_processes_sees_an_edited_kernel(tmp_path):
    """The tutorial: edit the kernel between two runs; the second run computes with the new code."""
    _write(tmp_path, 0.5)
    first = _run_cli(tmp_path)
    assert first["optimum"] == {"l": 2.0} and first["value"] == pytest.approx(1.0)
    assert first["on_boundary"] == []
    _write(tmp_path, 0.25)  # J22 = l/4: isotropic at l = 4, the edge of the range
    second = _run_cli(tmp_path)
    assert second["optimum"] == {"l": 4.0} and second["value"] == pytest.approx(1.0)
    assert second["on_boundary"] == ["l"]
    again = _run_cli(tmp_path)  # the same code again: same answer (from the disk cache)
    assert again["optimum"] == second["optimum"] and again["value"] == second["value"]


def test_robot_file_through_the_python_api(tmp_path, monkeypatch):
    """load_study resolves the file against the study's folder; parse_study against the working directory."""
    _write(tmp_path, 0.5)
    res = cull(load_study(tmp_path / "study.toml"))
    assert res.optimum == {"l": 2.0} and res.value == pytest.approx(1.0)
    monkeypatch.chdir(tmp_path)
    import tomllib

    res2 = cull(parse_study(tomllib.loads(STUDY)))
    assert res2.optimum == res.optimum and res2.value == res.value
    _write(tmp_path, 1.0)  # edited in the same process: loaded again
    assert cull(load_study(tmp_path / "study.toml")).optimum == {"l": 1.0}


def test_robot_from_an_installed_entry_point(tmp_path, monkeypatch):
    """A package that declares ``[project.entry-points."isocull.robots"]`` is found by name."""
    pkg = tmp_path / "site"
    pkg.mkdir()
    (pkg / "ep_arm_module.py").write_text(ARM.replace("SCALE", "0.5"))
    info = pkg / "ep_arm-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: ep-arm\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[isocull.robots]\nep-arm = ep_arm_module:MyArm\n")
    monkeypatch.syspath_prepend(str(pkg))
    assert get_robot("ep-arm").__name__ == "MyArm"
    st = parse_study({"robot": "ep-arm", "matrix": "jacobian", "design": {"axes": {"l": {"values": [1.0, 2.0, 3.0]}}},
                      "workspace": {"axes": {"x": {"values": [0.0]}, "y": {"value": 0.5}}}})
    assert cull(st).optimum == {"l": 2.0}


def test_robot_values_computed_once_per_design(tmp_path):
    """``parameter_extra``: values of the parameters the kernel reads after them, computed by the design decoder
    (as a study's derived parameters) and by ``vector()``; kept out of the reported optimum, and not a name a
    study may assign."""
    own = 'l: float = 1.0\n    parameter_extra: ClassVar[dict] = {"half": "0.5 * l"}'
    kernel = ARM.replace("SCALE * l ", "p[1]").replace("l: float = 1.0", own)
    (tmp_path / "my_arm.py").write_text(kernel)
    (tmp_path / "study.toml").write_text(STUDY)
    res = cull(load_study(tmp_path / "study.toml"))
    assert res.optimum == {"l": 2.0} and res.value == pytest.approx(1.0)  # J = Diag(1, l/2), as the tutorial's
    rob = get_robot(str(tmp_path / "my_arm.py") + ":MyArm")
    assert list(rob(l=3.0).vector()) == [3.0, 1.5]
    assert rob(l=3.0).matrix("jacobian", [0.0, 0.5])[0][1, 1] == 1.5
    (tmp_path / "study.toml").write_text(STUDY + '\n[design.derived]\nhalf = "l"\n')
    assert main(["run", str(tmp_path / "study.toml")]) == 2


BAD = {
    "no such file": ("robot = 'nothere.py:MyArm'", None, "no such file"),
    "no such class": ("robot = 'my_arm.py:Other'", None, "defines no 'Other'"),
    "import fails": (None, "\nraise RuntimeError('broken module')\n", "importing"),
    "not a robot": ("robot = 'my_arm.py:math'", None, "not a robot class"),
    "kernel raises": (None, textwrap.dedent('''
        @njit
        def _raising(p, x, out):
            raise ValueError("kernel boom")

        MyArm.matrices["boom"] = MatrixSpec(2, 2, _raising, "", "serial")
        '''), "raised"),
    "wrong shape": (None, textwrap.dedent('''
        @njit
        def _wide(p, x, out):
            for i in range(3):
                for j in range(3):
                    out[i, j] = 1.0
            return 0.0

        MyArm.matrices["boom"] = MatrixSpec(2, 2, _wide, "", "serial")
        '''), "outside its declared 2×2"),
    "does not compile": (None, textwrap.dedent('''
        @njit
        def _untyped(p, x, out):
            return {"a": object()}

        MyArm.matrices["boom"] = MatrixSpec(2, 2, _untyped, "", "serial")
        '''), "does not compile"),
    "bad spec": (None, '\nMyArm.matrices["boom"] = MatrixSpec(9, 2, _jacobian, "", "serial")\n', "rows and cols"),
    "parameter_extra reads an unknown name": (None, '\nMyArm.parameter_extra = {"h": "0.5 * k"}\n',
                                              "parameter_extra 'h'"),
    "parameter_extra names a parameter": (None, '\nMyArm.parameter_extra = {"l": "2 * l"}\n', "already a parameter"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_user_robot_errors_name_the_robot_and_exit_2(tmp_path, capsys, case):
    robot_line, extra, needle = BAD[case]
    _write(tmp_path, 0.5, extra or "")
    study = STUDY
    if robot_line:
        study = study.replace('robot = "my_arm.py:MyArm"      # relative to this file', robot_line)
    if extra and "boom" in extra:
        study = study.replace('matrix = "jacobian"', 'matrix = "boom"')
    (tmp_path / "study.toml").write_text(study)
    assert main(["run", str(tmp_path / "study.toml")]) == 2
    err = capsys.readouterr().err
    assert "robot" in err and needle in err, err
    assert "Traceback" not in err
