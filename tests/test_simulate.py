"""`gcodetraj simulate`: the drive model against closed forms, its stability check, and the command's errors."""

from __future__ import annotations

import json
import math
import os
import shutil

import numpy as np
import pytest
from click.testing import CliRunner

from gcodetraj.cli import main
from gcodetraj.errors import ConfigError, GcodetrajError
from gcodetraj.simulate.integrate import Reference, simulate
from gcodetraj.simulate.model import check_stable, quantisation_bound, spectral_radius
from gcodetraj.simulate.params import AxisDrive

TS = 0.0002
IDEAL = dict(viscous=0.0, coulomb=0.0, encoder_resolution=0.0, friction_compensation="none")
SQUARE = "G21 G90 G17\nG64 P0.05\nF3000\nG1 X20\nG1 Y15\nG1 X0\nG1 Y0\nM2\n"


def _run(drive: AxisDrive, t, p, v=None, a=None, substeps=4):
    """Axis x follows p(t); y and z stay at rest."""
    cols = [np.column_stack([c, np.zeros_like(c), np.zeros_like(c)])
            for c in (p, np.zeros_like(p) if v is None else v, np.zeros_like(p) if a is None else a)]
    return simulate(Reference(t, *cols), [drive] * 3, TS, "linear", substeps)


def _ramp(drive: AxisDrive, speed=50.0, duration=1.0):
    t = np.arange(round(duration / 0.001) + 1) * 0.001
    res = _run(drive, t, speed * t, np.full_like(t, speed))
    return res.error[-1, 0]


# -- constant-velocity ramp: the steady following error of the loop's transfer function ---------

def test_ramp_pd_on_error_of_a_frictionless_mass_settles_to_zero():
    assert abs(_ramp(AxisDrive(**IDEAL))) < 1e-9


def test_ramp_with_the_derivative_on_the_measurement_lags_v_kd_over_kp():
    d = AxisDrive(**IDEAL, derivative="measurement")
    assert _ramp(d) == pytest.approx(50.0 * d.kd / d.kp, rel=1e-9)


def test_ramp_with_uncompensated_viscous_friction_lags_v_c_over_kp():
    d = AxisDrive(**{**IDEAL, "viscous": 300.0, "mass": 20.0})
    assert _ramp(d) == pytest.approx(50.0 * (300.0 / 20.0) / d.kp, rel=1e-9)


def test_ramp_with_velocity_feedforward_and_friction_compensation_settles_to_zero():
    d = AxisDrive(**{**IDEAL, "viscous": 300.0, "derivative": "measurement", "velocity_feedforward": 200.0,
                     "friction_compensation": "viscous"})
    assert abs(_ramp(d)) < 1e-9
    assert abs(_ramp(d.model_copy(update={"velocity_feedforward": 0.0}))) > 0.5  # each term is needed


# -- a step: overshoot, peak time and settling of the second-order loop ---------------------------

def test_step_overshoot_peak_and_settling_match_the_second_order_formulas():
    kp, zeta = 10000.0, 0.3
    wn = math.sqrt(kp)
    d = AxisDrive(**IDEAL, kp=kp, kd=2 * zeta * wn, derivative="measurement")
    t = np.arange(2501) * TS  # rows at the controller's ticks: the step is one tick long
    t0 = 0.01
    res = _run(d, t, (t >= t0).astype(float))
    x = res.actual[:, 0]
    overshoot = x.max() - 1.0
    assert overshoot == pytest.approx(math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2)), abs=0.01)
    wd = wn * math.sqrt(1 - zeta**2)
    assert res.t[np.argmax(x)] - t0 == pytest.approx(math.pi / wd, rel=0.02)
    outside = np.flatnonzero(np.abs(x - 1.0) > 0.02)
    settle = res.t[outside[-1]] - t0
    envelope = math.log(1 / (0.02 * math.sqrt(1 - zeta**2))) / (zeta * wn)  # e^(-zeta wn t)/sqrt(1-zeta^2) = 2 %
    assert envelope - math.pi / wd <= settle <= envelope + 2 * TS


# -- Coulomb friction: stick at a reversal -----------------------------------------------------------

def _reversal(compensation: str):
    d = AxisDrive(**{**IDEAL, "coulomb": 6.0, "mass": 20.0, "derivative": "measurement",
                     "friction_compensation": compensation})
    return d, _run(d, *_out_and_back())


def _out_and_back():
    """10 mm out and back in 4 s, a slow reversal at 2 s: t, p, v."""
    t = np.arange(4001) * 0.001
    w = 2 * math.pi / 4
    return t, 10 * (1 - np.cos(w * t)), 10 * w * np.sin(w * t)


def _stuck_runs(x):
    """(first, last) tick of every run of at least 5 ticks where the axis does not move."""
    still = np.r_[False, np.diff(x) == 0, False]
    edges = np.flatnonzero(np.diff(still.astype(int)))
    return [(a - 1, b - 1) for a, b in zip(edges[::2], edges[1::2]) if b - a >= 5]


def test_coulomb_friction_without_compensation_sticks_at_the_reversal_until_kp_e_exceeds_fc():
    d, res = _reversal("none")
    fc = 1000 * d.coulomb / d.mass  # mm/s^2
    x, e = res.actual[:, 0], res.error[:, 0]
    runs = [(a, b) for a, b in _stuck_runs(x) if 1.9 < res.t[a] < 2.1]
    assert len(runs) == 1
    first, last = runs[0]
    assert res.t[last] - res.t[first] > 0.01  # a visible stick, not a tick
    assert d.kp * abs(e[last]) <= fc * (1 + 1e-9) < d.kp * abs(e[last + 1])  # breakaway at kp |e| = Fc/m


def test_coulomb_compensation_releases_the_stick():
    _, stuck = _reversal("none")
    _, compensated = _reversal("coulomb")
    length = lambda res: max((b - a for a, b in _stuck_runs(res.actual[:, 0]) if 1.9 < res.t[a] < 2.1), default=0)
    assert length(compensated) < length(stuck) / 2


def test_friction_substeps_converge():
    _, coarse = _reversal("none")
    d, _ = _reversal("none")
    fine = _run(d, *_out_and_back(), substeps=64)
    fc = 1000 * d.coulomb / d.mass
    assert np.abs(fine.actual - coarse.actual).max() <= 2 * fc * (TS / 4) ** 2


# -- encoder quantisation ---------------------------------------------------------------------------

def test_quantisation_adds_at_most_its_l1_bound():
    d = AxisDrive(**{**IDEAL, "viscous": 100.0, "friction_compensation": "viscous"})
    t = np.arange(2001) * 0.001
    p = 5 * (1 - np.cos(2 * math.pi * t))
    ideal = _run(d, t, p, 10 * math.pi * np.sin(2 * math.pi * t))
    q = d.model_copy(update={"encoder_resolution": 76.29e-6})
    quantised = _run(q, t, p, 10 * math.pi * np.sin(2 * math.pi * t))
    added = np.abs(quantised.actual - ideal.actual).max()
    bound = quantisation_bound(q, TS)
    assert q.encoder_resolution / 2 <= bound  # a constant reading error moves the axis by as much
    assert 0 < added <= bound
    coarse = _run(q.model_copy(update={"encoder_resolution": 10 * 76.29e-6}), t, p,
                  10 * math.pi * np.sin(2 * math.pi * t))
    assert np.abs(coarse.actual - ideal.actual).max() > bound  # ten times the step breaks the fine bound


# -- stability ---------------------------------------------------------------------------------------

def test_the_thesis_gains_are_stable():
    for kp, kd in ((10000.0, 200.0), (7225.0, 170.0)):
        check_stable(AxisDrive(kp=kp, kd=kd), TS, "x", None)


@pytest.mark.parametrize("update, why", [
    ({"kp": 1e8, "kd": 9000.0}, "too high for this sampling"),
    ({"kd": 0.0, "viscous": 0.0}, "nothing damps the loop"),
    ({"ki": 3e6}, "Routh-Hurwitz"),
    ({"kd": 1000.0, "resonance_hz": 1000.0, "resonance_damping": 0.0, "load_fraction": 0.9, "viscous": 0.0},
     "resonance at 1000 Hz"),
])
def test_unstable_gains_are_refused_with_the_reason(update, why):
    d = AxisDrive(**update)
    assert spectral_radius(d, TS)[0] >= 1.0
    with pytest.raises(ConfigError, match="unstable") as err:
        check_stable(d, TS, "y", None)
    assert why in str(err.value) and "axis y" in str(err.value)


def test_the_suggested_gains_are_stable():
    d = AxisDrive(kp=1e8, kd=9000.0)
    with pytest.raises(ConfigError) as err:
        check_stable(d, TS, "x", None)
    kp = float(str(err.value).split("stable up to about kp = ")[1].split(",")[0])
    kd = float(str(err.value).split(f"kp = {kp:.4g}, kd = ")[1].split(",")[0])
    assert spectral_radius(d.model_copy(update={"kp": 0.99 * kp, "kd": 0.99 * kd}), TS)[0] < 1.0
    assert spectral_radius(d.model_copy(update={"kp": 1.05 * kp, "kd": 1.05 * kd}), TS)[0] >= 1.0


# -- the command -------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def square(tmp_path_factory):
    folder = tmp_path_factory.mktemp("square")
    program = folder / "square.ngc"
    program.write_text(SQUARE)
    table = folder / "square.csv"
    res = CliRunner().invoke(main, ["compile", str(program), "-o", str(table), "-q"])
    assert res.exit_code == 0, res.output
    return program, table


def _simulate(*args):
    return CliRunner().invoke(main, ["simulate", *map(str, args)])


def test_simulate_writes_the_actual_table_and_report_byte_identically(square, tmp_path):
    program, table = square
    outs = []
    for k in range(2):
        res = _simulate(program, table, "-o", tmp_path / f"a{k}.csv", "--report", tmp_path / f"r{k}.json")
        assert res.exit_code == 0, res.output
        report = json.loads((tmp_path / f"r{k}.json").read_text())
        report.pop("wall_time_s")
        outs.append(((tmp_path / f"a{k}.csv").read_bytes(), report))
    assert outs[0] == outs[1]
    lines = outs[0][0].decode().splitlines()
    assert lines[0] == "# format: gcodetraj-actual-1" and "t,x,y,z,ex,ey,ez,contour,line" in lines
    report = outs[0][1]
    fe = report["following_error"]
    assert 0 < fe["x"]["mean_abs_mm"] <= fe["x"]["max_abs_mm"] and fe["z"]["max_abs_mm"] == 0
    assert report["contour_error"]["worst_lines"][0]["line"] in (4, 5, 6, 7)
    rows = np.loadtxt(tmp_path / "a0.csv", delimiter=",", comments="#", skiprows=8)
    assert report["contour_error"]["max_mm"] == pytest.approx(rows[:, 7].max())


def test_simulate_plots(square, tmp_path):
    program, table = square
    res = _simulate(program, table, "-o", tmp_path / "a.csv", "--plot", tmp_path / "figs")
    assert res.exit_code == 0, res.output
    assert sorted(os.listdir(tmp_path / "figs")) == ["square-following.png", "square-tracking.png"]


def test_a_table_of_another_program_is_refused(square, tmp_path):
    program, table = square
    other = tmp_path / "other.ngc"
    other.write_text(SQUARE)
    res = _simulate(other, table, "-o", tmp_path / "a.csv")
    assert res.exit_code == 1
    assert f"{table}:4:1: error: this table was made from square.ngc" in res.output
    assert not (tmp_path / "a.csv").exists()
    moved = tmp_path / "square.ngc"  # same name, other geometry
    moved.write_text(SQUARE.replace("X20", "X40"))
    res = _simulate(moved, table, "-o", tmp_path / "a.csv")
    assert res.exit_code == 1 and "does not follow square.ngc" in res.output and "mm from the programmed path" in res.output


def test_a_bad_drive_field_is_named_at_its_line(square, tmp_path):
    program, table = square
    machine = tmp_path / "m.toml"
    machine.write_text("[drive]\nkp = 7225\n\n[drive.y]\nmass = 30\nkd = -1\n")
    res = _simulate(program, table, "--machine", machine, "-o", tmp_path / "a.csv")
    assert res.exit_code == 1
    assert f"{machine}:6:6: error: drive.y.kd: kd = -1 is out of range" in res.output
    machine.write_text("[drive]\nkp = 7225\nfriction = 3\n")
    res = _simulate(program, table, "--machine", machine)
    assert res.exit_code == 1 and f"{machine}:3:1: error: drive.friction" in res.output


def test_unstable_gains_stop_the_command_before_simulating(square, tmp_path):
    program, table = square
    machine = tmp_path / "m.toml"
    machine.write_text("[drive]\nkp = 1e8\nkd = 9000\n")
    res = _simulate(program, table, "--machine", machine, "-o", tmp_path / "a.csv")
    assert res.exit_code == 1 and "the position loop of axis x is unstable" in res.output
    assert not (tmp_path / "a.csv").exists()


def test_a_sampling_that_does_not_divide_the_table_period_is_refused(square, tmp_path):
    program, table = square
    machine = tmp_path / "m.toml"
    machine.write_text("[drive]\nsample_period = 0.0003\n")
    res = _simulate(program, table, "--machine", machine, "-o", tmp_path / "a.csv")
    assert res.exit_code == 1 and "does not divide the table's period" in res.output


def test_per_axis_drive_overrides_change_only_that_axis(square, tmp_path):
    program, table = square
    machine = tmp_path / "m.toml"
    machine.write_text("[drive.y]\nkp = 2500\nkd = 100\n")
    base, slow = tmp_path / "b.json", tmp_path / "s.json"
    assert _simulate(program, table, "-o", tmp_path / "b.csv", "--report", base).exit_code == 0
    assert _simulate(program, table, "--machine", machine, "-o", tmp_path / "s.csv", "--report", slow).exit_code == 0
    b, s = (json.loads(p.read_text())["following_error"] for p in (base, slow))
    assert s["x"] == b["x"] and s["y"]["mean_abs_mm"] > 2 * b["y"]["mean_abs_mm"]


def test_simulate_is_in_the_sample_folder_free_of_leftovers(square, tmp_path):
    program, table = square
    copy = tmp_path / "t.csv"
    shutil.copy(table, copy)
    assert _simulate(program, copy).exit_code == 0
    assert sorted(os.listdir(tmp_path)) == ["t-actual.csv", "t.csv"]


def test_the_library_call_takes_a_table_object(square):
    from gcodetraj.api import simulate_program
    from gcodetraj.config import load_machine
    from gcodetraj.emit.table_csv import read_csv

    program, table = square
    run = simulate_program(str(program), read_csv(table), load_machine(None), table_path="square.csv")
    assert run.report["setpoints"] == "square.csv" and run.columns.shape[1] == 9
    with pytest.raises(GcodetrajError, match="made from"):
        bad = read_csv(table)
        bad.meta["source"] = "x.ngc"
        simulate_program(str(program), bad, load_machine(None))


# -- the model's parts ---------------------------------------------------------------------------------

def test_the_two_mass_mode_is_at_resonance_hz_with_its_damping():
    from gcodetraj.simulate.model import plant

    d = AxisDrive(resonance_hz=40.0, resonance_damping=0.1, viscous=0.0)
    poles = np.linalg.eigvals(plant(d).A)
    mode = poles[np.argmax(poles.imag)]
    assert abs(mode) == pytest.approx(2 * math.pi * 40.0, rel=1e-9)
    assert -mode.real / abs(mode) == pytest.approx(0.1, rel=1e-9)


def test_a_stiff_resonance_follows_like_a_rigid_axis_and_a_soft_one_vibrates():
    t = np.arange(1001) * 0.001
    p = np.clip(t - 0.1, 0, None) * 20  # a velocity step: a jerk impulse
    v = np.where(t > 0.1, 20.0, 0.0)
    res = _run(AxisDrive(**IDEAL), t, p, v)
    rigid, lag = res.actual[:, 0], np.abs(res.error[:, 0]).max()
    stiff = _run(AxisDrive(**IDEAL, resonance_hz=3000.0, resonance_damping=0.7), t, p, v).actual[:, 0]
    soft = _run(AxisDrive(**IDEAL, resonance_hz=30.0, resonance_damping=0.01), t, p, v).actual[:, 0]
    assert np.abs(stiff - rigid).max() < 1e-3 * lag
    assert np.abs(soft - rigid).max() > 0.2 * lag


def test_hold_interpolation_holds_each_row_until_the_next():
    from gcodetraj.simulate.integrate import setpoints

    t = np.array([0.0, 0.001, 0.002])
    p = np.array([[0.0, 0, 0], [1.0, 0, 0], [3.0, 0, 0]])
    ref = Reference(t, p, np.zeros_like(p), np.zeros_like(p))
    ticks = np.arange(11) * TS
    held, _, _ = setpoints(ref, ticks, "hold")
    linear, _, _ = setpoints(ref, ticks, "linear")
    assert held[:, 0].tolist() == [0.0] * 5 + [1.0] * 5 + [3.0]
    assert linear[:, 0] == pytest.approx([0, 0.2, 0.4, 0.6, 0.8, 1, 1.4, 1.8, 2.2, 2.6, 3])


def test_simulate_without_plot_never_imports_matplotlib(square, tmp_path):
    import subprocess
    import sys

    program, table = square
    code = ("import sys\nfrom click.testing import CliRunner\nfrom gcodetraj.cli import main\n"
            f"res = CliRunner().invoke(main, ['simulate', {str(program)!r}, {str(table)!r}, '-o', "
            f"{str(tmp_path / 'a.csv')!r}])\n"
            "assert res.exit_code == 0, res.output\n"
            "assert not [m for m in sys.modules if m.startswith('matplotlib')]\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr


def test_a_pareto_table_is_measured_against_the_fitted_curve_it_follows(tmp_path):
    sshape = os.path.join(os.path.dirname(__file__), "..", "samples", "sshape.ngc")
    table = tmp_path / "lin.csv"
    res = CliRunner().invoke(main, ["pareto", sshape, "--vmax", "80", "--amax", "500", "--jmax", "20000", "--tmax", "6",
                                    "--reparam", "linear", "--path", "fit", "-o", str(table), "--front", str(tmp_path / "f.csv")])
    assert res.exit_code == 0, res.output
    res = _simulate(sshape, table, "-o", tmp_path / "a.csv", "--report", tmp_path / "r.json")
    assert res.exit_code == 0, res.output
    contour = json.loads((tmp_path / "r.json").read_text())["contour_error"]
    assert contour["setpoints_max_mm"] < 1e-6  # on the fitted curve, which is mm away from the G1 polyline
    assert 0 < contour["max_mm"] < 0.1
