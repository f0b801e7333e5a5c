"""The layer contract (pyproject.toml, [tool.importlinter]): arrows point down only, no cycles anywhere."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = Path(__import__("isocull").__file__).resolve().parent


def _lint(pythonpath: Path | None = None) -> subprocess.CompletedProcess:
    exe = Path(sys.executable).with_name("lint-imports")
    if not exe.exists():
        pytest.fail(f"lint-imports is not installed beside {sys.executable} (import-linter is in the [test] extra)")
    env = {"PATH": str(exe.parent), "PYTHONDONTWRITEBYTECODE": "1"}
    if pythonpath is not None:
        env["PYTHONPATH"] = str(pythonpath)
    return subprocess.run([str(exe), "--no-cache"], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=300)


def _copy(tmp_path: Path) -> Path:
    dst = tmp_path / "isocull"
    shutil.copytree(PACKAGE, dst, ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc", "static"))
    return dst


def test_the_package_keeps_its_layer_contract(tmp_path):
    """lint-imports finds every contract kept on the package as shipped (a copy of its sources)."""
    _copy(tmp_path)
    r = _lint(tmp_path)
    assert r.returncode == 0 and "BROKEN" not in r.stdout, r.stdout[-3000:] + r.stderr[-2000:]
    assert r.stdout.count("KEPT") >= 2


@pytest.mark.parametrize("where, what", [
    ("model/_upward.py", "from isocull.engine import Engine\n"),  # the model may not know the engine
    ("robots/_upward.py", "import isocull.search.culling\n"),  # nor the robots the search
    ("haptics/_upward.py", "from isocull.viz import plots\n"),  # haptics never draws
    ("engine/_upward.py", "def f():\n    from isocull.api import cull\n    return cull\n"),  # a late import counts too
])
def test_an_upward_import_breaks_the_contract(tmp_path, where, what):
    """A module that imports a layer above its own makes lint-imports fail, naming the import."""
    pkg = _copy(tmp_path)
    (pkg / where).write_text(what)
    r = _lint(tmp_path)
    assert r.returncode != 0 and "BROKEN" in r.stdout, r.stdout[-3000:]
    assert f"isocull.{where[:-3].replace('/', '.')}" in r.stdout


def test_a_cycle_inside_a_package_breaks_the_contract(tmp_path):
    """Two sibling modules that import each other make the acyclic-siblings contract fail."""
    pkg = _copy(tmp_path)
    (pkg / "model" / "_a.py").write_text("from isocull.model import _b\n")
    (pkg / "model" / "_b.py").write_text("from isocull.model import _a\n")
    r = _lint(tmp_path)
    assert r.returncode != 0 and "BROKEN" in r.stdout, r.stdout[-3000:]
