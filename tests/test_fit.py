"""Via-point fitting (thesis ch. 2.2, METHOD.md errata 1 and 2): gcodetraj/spline/fit.py."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from gcodetraj.cli import main
from gcodetraj.spline.bspline import basis_matrix
from gcodetraj.spline.fit import DEGREE, FitError, centripetal_params, fit_curve

SAMPLES = Path(__file__).resolve().parents[1] / "samples"


def _via(path: Path) -> np.ndarray:
    """The start point and every G1 end point of a sample chain."""
    pts = [(0.0, 0.0, 0.0)]
    for line in path.read_text().splitlines():
        if line.startswith("G1 "):
            words = {w[0]: float(w[1:]) for w in line.split()[1:]}
            pts.append((words.get("X", pts[-1][0]), words.get("Y", pts[-1][1]), 0.0))
    return np.array(pts)


def _residuals(fit, pts):
    return np.linalg.norm(basis_matrix(fit.knots, DEGREE, fit.params) @ fit.ctrl - pts, axis=1)


def _random_chain(seed: int, n: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.cumsum(rng.uniform(0.5, 10.0, (n, 3)) * rng.choice([-1, 1], (n, 3)), axis=0)


@pytest.mark.parametrize("seed, n", [(0, 6), (1, 9), (2, 30)])
@pytest.mark.parametrize("end_rest", [False, True])
def test_interpolation_passes_through_every_via_point(seed, n, end_rest):
    pts = _random_chain(seed, n)
    fit = fit_curve(pts, end_rest=end_rest)
    assert len(fit.ctrl) == n + (4 if end_rest else 0)
    assert np.max(_residuals(fit, pts)) <= 1e-9 * max(1.0, np.abs(pts).max())


def test_end_rest_has_zero_first_and_second_derivative_at_both_ends():
    pts = _via(SAMPLES / "sshape.ngc")
    for method, k in (("interpolate", None), ("approximate", 7)):
        fit = fit_curve(pts, method, k, end_rest=True)
        for r in (1, 2):
            d = basis_matrix(fit.knots, DEGREE, [0.0, 1.0], r) @ fit.ctrl
            assert np.abs(d).max() <= 1e-9
        plain = fit_curve(pts, method, k)
        assert np.abs(basis_matrix(plain.knots, DEGREE, [0.0], 1) @ plain.ctrl).max() > 1.0  # not at rest without


def test_approximation_hits_the_ends_and_its_residual_falls_with_more_control_points():
    pts = _via(SAMPLES / "gemini.ngc")
    assert len(pts) == 79
    errors = []
    for k in (6, 8, 12, 20, 40, 70):
        fit = fit_curve(pts, "approximate", k)
        assert len(fit.ctrl) == k
        assert np.array_equal(fit.ctrl[0], pts[0]) and np.array_equal(fit.ctrl[-1], pts[-1])
        res = _residuals(fit, pts)
        assert res[0] <= 1e-12 and res[-1] <= 1e-12
        errors.append(float(np.sum(res**2)))
    assert all(b < a for a, b in zip(errors, errors[1:])), errors
    assert errors[-1] < 1e-3 * errors[0]


def _printed_2_18(points):
    """(2.18) as printed: u_i = u_{i+1} + sqrt|d_i - d_{i-1}| / D, from u_n = 1 backwards."""
    step = np.sqrt(np.linalg.norm(np.diff(points, axis=0), axis=1))
    u = np.zeros(len(points))
    u[-1] = 1.0
    for i in range(len(points) - 2, 0, -1):
        u[i] = u[i + 1] + step[i - 1] / step.sum()
    return u


def _is_centripetal(points, u) -> bool:
    """Rising from 0 to 1 with steps proportional to the square roots of the chords (erratum 1)."""
    step = np.sqrt(np.linalg.norm(np.diff(points, axis=0), axis=1))
    return bool(u[0] == 0.0 and u[-1] == 1.0 and np.all(np.diff(u) > 0)
                and np.allclose(np.diff(u), step / step.sum(), rtol=0, atol=1e-14))


def test_centripetal_parameters_follow_erratum_1():
    pts = _random_chain(3, 12)
    assert _is_centripetal(pts, centripetal_params(pts))
    assert not _is_centripetal(pts, _printed_2_18(pts))  # the printed recursion leaves [0, 1]
    square = np.array([[0, 0, 0], [1, 0, 0], [5, 0, 0], [5, 9, 0]], float)
    assert np.allclose(centripetal_params(square), [0, 1 / 6, 3 / 6, 1])


@pytest.mark.parametrize("pts, method, k, words", [
    (np.zeros((3, 3)) + np.arange(3)[:, None], "interpolate", None, "too few"),
    (np.array([[0, 0, 0], [1, 0, 0], [1, 0, 0], [2, 1, 0], [3, 0, 0], [4, 1, 0], [5, 0, 0]], float),
     "interpolate", None, "repeats"),
    (_random_chain(4, 10), "approximate", 10, "between 6 and 9"),
    (_random_chain(4, 10), "approximate", 5, "between 6 and 9"),
    (_via(SAMPLES / "gemini.ngc"), "approximate", 76, "singular"),
])
def test_bad_fits_raise(pts, method, k, words):
    with pytest.raises(FitError, match=words):
        fit_curve(pts, method, k)


CHAIN = "G21 G90 F3000\nG1 X10\nG1 X20 Y5\nG1 X30 Y0\nG1 X40 Y5\nG1 X50 Y0\nG1 X60 Y5\nM2\n"


@pytest.mark.parametrize("text, flags, where, words", [
    ("G21 G90 F600\nG1 X10\nG1 X10 Y10\nM2\n", [], ":3:1: error:", "3 via-points are too few"),
    (CHAIN.replace("G1 X30 Y0\n", "G1 X30 Y0\nG1 X30.00000001 Y0\n"), [], ":5:1: error:", "repeats the one before"),
    (CHAIN, ["--fit", "approximate", "--fit-points", "7"], ":7:1: error:", "between 6 and 6 control points"),
    ("G21 G90 F600\nG0 X5\n" + CHAIN[13:], [], ":2:1: error:", "drop the G0"),
    (CHAIN.replace("G1 X40 Y5", "G2 X40 Y0 R5"), [], ":5:1: error:", "chain of G1"),
    (CHAIN.replace("G1 X40 Y5", "M0\nG1 X40 Y5"), [], ":5:1: error:", "remove the M0"),
])
def test_bad_chain_is_a_clean_error(tmp_path, text, flags, where, words):
    prog = tmp_path / "chain.ngc"
    prog.write_text(text)
    res = CliRunner().invoke(main, ["pareto", str(prog), *flags, "-o", str(tmp_path / "k.csv"),
                                    "--front", str(tmp_path / "f.csv")])
    assert res.exit_code == 1, res.output
    assert where in res.output and words in res.output and "Traceback" not in res.output, res.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["chain.ngc"]


def test_shipped_samples_are_what_the_generator_writes():
    spec = importlib.util.spec_from_file_location("pareto_samples", SAMPLES.parent / "bench" / "pareto_samples.py")
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    assert (SAMPLES / "sshape.ngc").read_text() == gen.sshape_gcode()
    if not (gen.corpus_dir() / "airfoils" / "gemini.dat").is_file():
        pytest.skip("the corpus is not here (set GCODETRAJ_CORPUS)")
    assert (SAMPLES / "gemini.ngc").read_text() == gen.gemini_gcode()
