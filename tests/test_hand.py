"""Hand capability presets (Table 6.1, Fig 6.9) and their use as named task scalings."""

import numpy as np
import pytest

from isocull.cli.main import main
from isocull.errors import StudyError
from isocull.model.hand import PRESETS, task_preset
from isocull.study import Problem, parse_study


def test_presets_are_the_thesis_scalings():
    """(7.3) from Table 6.1, (7.8) from (7.5)–(7.7); the pen variants drop the roll axis j."""
    assert task_preset("hand-force") == [1.0, 1.0, 1.5, 3.6, 0.5, 3.9]  # (7.3) as printed
    assert task_preset("hand-force-pen") == [1.0, 1.0, 1.5, 3.6, 3.9]
    assert task_preset("hand-velocity-pen") == pytest.approx([1, 1, 1, 0.06, 0.06])  # (7.8) as printed
    assert len(task_preset("hand-velocity")) == 6
    assert all(len(v) in (5, 6) for _, v in PRESETS.values())


def _study(task):
    return {"robot": "twin-pantograph", "matrix": "pen_jacobian", "robot_parameters": {"l4": 8.0},
            "design": {"axes": {"l1": {"values": [2.4]}}, "derived": {"l8": "l6"}},
            "workspace": {"axes": {"x": {"values": [0.0]}, "y": {"values": [0.0]}, "z": {"values": [25.0]},
                                   "roll": {"value": 0.0}},
                          "solid_angle": {"tip": "tip", "sweep": "sweep", "tip_max_deg": 45, "N": 2}},
            "scaling": {"task": task}}


def test_a_study_can_name_a_preset():
    """task = "hand-force-pen" builds the same problem as the numbers it stands for."""
    a = Problem.from_study(parse_study(_study("hand-force-pen")))
    b = Problem.from_study(parse_study(_study([1.0, 1.0, 1.5, 3.6, 3.9])))
    assert np.array_equal(a.normalization.T, b.normalization.T) and np.array_equal(a.normalization.task, b.normalization.task)


def test_wrong_or_unknown_preset_is_a_clear_error(tmp_path, capsys):
    with pytest.raises(StudyError, match="has 6 entries, the 6×5 pen_jacobian has 5"):
        Problem.from_study(parse_study(_study("hand-force")))
    with pytest.raises(StudyError, match="unknown task preset; known: hand-force"):
        Problem.from_study(parse_study(_study("hand-grip")))
    f = tmp_path / "s.toml"
    f.write_text('robot = "planar-rr"\nmatrix = "jacobian"\n[design.axes]\nl1 = { values = [1.0] }\n'
                 '[workspace.axes]\nx = { value = 0.5 }\ny = { value = 1.0 }\n[scaling]\ntask = "hand-grip"\n')
    assert main(["run", str(f)]) == 2
    err = capsys.readouterr().err
    assert "scaling.task" in err and "hand-grip" in err and "Traceback" not in err
