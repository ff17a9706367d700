"""Packaging: the wheel carries the grammar and the CLI, and CI tests the installed wheel.

`.ci/run` installs the package non-editable into a fresh venv and runs pytest so that
``import gcodetraj`` resolves to site-packages; ``test_ci_imports_installed_package``
proves it. ``test_wheel_contents`` builds a wheel from the source tree and looks inside.
"""

from __future__ import annotations

import configparser
import importlib.metadata
import importlib.resources
import os
import site
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

import gcodetraj

GRAMMAR = "rs274ngc.lark"
ENTRY_POINT = ("gcodetraj", "gcodetraj.cli:main")


def _source_tree() -> Path | None:
    """The repository root next to this test file, if this file sits in the source tree."""
    root = Path(__file__).resolve().parents[1]
    pyproject = root / "pyproject.toml"
    if not pyproject.is_file() or not (root / "gcodetraj").is_dir() or not (root / "grammars").is_dir():
        return None
    if 'name = "gcodetraj"' not in pyproject.read_text(encoding="utf-8"):
        return None
    return root


def _source_tree_import() -> bool:
    """True when gcodetraj is imported from a checkout (where grammars/ sits at the top level)."""
    return (Path(gcodetraj.__file__).resolve().parents[1] / "grammars" / GRAMMAR).is_file()


def _site_dirs() -> list[Path]:
    dirs = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    dirs.update(site.getsitepackages())
    if site.ENABLE_USER_SITE and site.getusersitepackages():
        dirs.add(site.getusersitepackages())
    return [Path(d).resolve() for d in dirs]


@pytest.mark.skipif(_source_tree_import(), reason="running from a source checkout; the wheel's copy is tested in CI")
def test_grammar_resource_is_loadable():
    resource = importlib.resources.files("gcodetraj") / "grammars" / GRAMMAR
    assert resource.is_file(), f"{resource} missing: is grammars/ force-included into the wheel?"
    text = resource.read_text(encoding="utf-8")
    assert text.strip(), f"{resource} is empty"


@pytest.mark.skipif(not os.environ.get("CI"), reason="only under CI, where .ci/run installs the wheel")
def test_ci_imports_installed_package():
    pkg_file = Path(gcodetraj.__file__).resolve()
    sites = _site_dirs()
    assert any(pkg_file.is_relative_to(d) for d in sites), (
        f"gcodetraj imported from {pkg_file}, not from site-packages {[str(d) for d in sites]}: "
        "the tests ran against the source tree, not the installed wheel"
    )
    src = _source_tree()
    if src is not None:
        assert pkg_file.parent != (src / "gcodetraj").resolve(), f"gcodetraj imported from the source tree {src}"
    # a real (non-editable) install: the distribution's files include the package itself
    dist = importlib.metadata.distribution("gcodetraj")
    assert dist.version == gcodetraj.__version__
    files = {str(f).replace("\\", "/") for f in (dist.files or [])}
    assert "gcodetraj/__init__.py" in files, "gcodetraj is not installed as a wheel (editable install?)"
    assert f"gcodetraj/grammars/{GRAMMAR}" in files


def test_wheel_contents(tmp_path):
    src = _source_tree()
    if src is None:
        pytest.skip("source tree (pyproject.toml, gcodetraj/, grammars/) not found next to tests/")
    pytest.importorskip("hatchling", reason="hatchling (in the [test] extra) is needed to build the wheel")
    out = tmp_path / "wheel"
    proc = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
         "--disable-pip-version-check", "--no-input", "-q", "-w", str(out), str(src)],
        capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 0, f"pip wheel failed:\n{proc.stdout}\n{proc.stderr}"
    wheels = list(out.glob("gcodetraj-*.whl"))
    assert len(wheels) == 1, f"expected one wheel, got {wheels}"

    with zipfile.ZipFile(wheels[0]) as zf:
        names = set(zf.namelist())
        assert f"gcodetraj/grammars/{GRAMMAR}" in names, "grammar missing from the wheel"
        assert zf.read(f"gcodetraj/grammars/{GRAMMAR}").strip(), "grammar in the wheel is empty"
        assert "gcodetraj/cli/__init__.py" in names, "gcodetraj/cli/ missing from the wheel"
        ep_names = [n for n in names if n.endswith(".dist-info/entry_points.txt")]
        assert len(ep_names) == 1, f"no entry_points.txt in the wheel: {sorted(names)}"
        entry_points = zf.read(ep_names[0]).decode("utf-8")

    parser = configparser.ConfigParser(delimiters=("=",))
    parser.optionxform = str  # keep case
    parser.read_string(entry_points)
    assert parser.has_section("console_scripts"), entry_points
    name, target = ENTRY_POINT
    assert parser.get("console_scripts", name, fallback=None) == target, entry_points
