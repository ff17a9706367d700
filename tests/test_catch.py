"""`gcodetraj catch` on the thesis sample (ch. 5.5): catch, rest, limits, optimality, clean errors."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from gcodetraj.catch import kinematics
from gcodetraj.catch.plan import plan_catch, workspace_time
from gcodetraj.catch.spec import parse_catch_spec
from gcodetraj.cli import main
from gcodetraj.errors import ConfigError, InfeasibleError

SAMPLE = Path(__file__).resolve().parents[1] / "samples" / "catch.toml"


def _data() -> dict:
    if not SAMPLE.is_file():
        pytest.skip(f"{SAMPLE} not present (tests run outside the source tree)")
    return tomllib.loads(SAMPLE.read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def spec():
    return parse_catch_spec(_data())


@pytest.fixture(scope="module")
def result(spec):
    return plan_catch(spec)


def _cli(*args):
    return CliRunner().invoke(main, ["catch", *map(str, args)], catch_exceptions=False)


def _read_table(path):
    lines = Path(path).read_text(encoding="utf-8").splitlines()
    meta = dict(line[2:].split(": ", 1) for line in lines if line.startswith("# "))
    body = [line for line in lines if not line.startswith("#")]
    cols = body[0].split(",")
    data = np.array([[float(v) for v in row.split(",")] for row in body[1:]])
    return meta, cols, data


def test_sample_is_the_thesis_case(spec):
    assert spec.catch.time == 0.3 and spec.catch.position == (0.1, 0.3)
    assert spec.arm.vmax == (18.8, 62.8, 10.5) and spec.arm.amax == (1600, 2142, 666)
    assert spec.workspace.x == (-0.4, 0.4) and spec.workspace.y == (-0.4, 0.4)


def test_catch_position_and_velocity_at_t_c(spec, result):
    q, dq, _ = result.at([spec.catch.time])  # the spline itself, exactly at t_c
    links = spec.arm.links
    assert np.max(np.abs(kinematics.fk(links, q)[0] - spec.catch.position)) <= 1e-6
    assert np.max(np.abs(kinematics.fk_velocity(links, q, dq)[0] - spec.catch.velocity)) <= 1e-6
    # the orientation is held: no gripper rotation at the catch
    assert abs(np.sum(dq[0])) <= 1e-9


def test_starts_in_initial_state_ends_at_rest_in_workspace(spec, result):
    q, dq, ddq = result.at([0.0, result.duration])
    np.testing.assert_allclose(q[0], spec.initial.q, atol=1e-12)
    np.testing.assert_allclose(dq[0], spec.initial.dq, atol=1e-9)
    np.testing.assert_allclose(ddq[0], spec.initial.ddq, atol=1e-9)
    np.testing.assert_allclose(dq[1], 0.0, atol=1e-9)
    np.testing.assert_allclose(ddq[1], 0.0, atol=1e-9)
    end = kinematics.fk(spec.arm.links, q[1])
    expected = np.array(spec.catch.position) + 0.5 * np.array(spec.catch.velocity) * result.t_d  # (5.20)
    np.testing.assert_allclose(end, expected, atol=1e-9)
    assert spec.workspace.x[0] <= end[0] <= spec.workspace.x[1]
    assert spec.workspace.y[0] <= end[1] <= spec.workspace.y[1]


@pytest.mark.parametrize("vmax", [None, (6.0, 62.8, 10.5)], ids=["sample", "joint1-tight"])
def test_limits_hold_densely_by_finite_differences(spec, result, vmax):
    if vmax is not None:  # a variant whose real joint-1 peak comes within 10 % of its limit
        data = _data()
        data["arm"]["vmax"] = list(vmax)
        spec = parse_catch_spec(data)
        result = plan_catch(spec)
    h = 1e-4
    t, cols = result.sample(h)
    q = cols[:, 0:3]
    vmax, amax = np.array(spec.arm.vmax), np.array(spec.arm.amax)
    # a difference quotient is a mean of q' (q'') over the interval, so it can never beat the limit
    dt = np.diff(t)[:, None]
    v_fd = np.diff(q, axis=0) / dt
    assert np.all(np.abs(v_fd) <= vmax * (1 + 1e-9)), np.max(np.abs(v_fd) / vmax, axis=0)
    a_fd = (q[2:-1] - 2 * q[1:-2] + q[:-3]) / h**2  # the uniform rows (the last interval may be shorter)
    assert np.all(np.abs(a_fd) <= amax * (1 + 1e-6)), np.max(np.abs(a_fd) / amax, axis=0)
    # the table's own columns agree with its differences, so the check above tests the real motion
    np.testing.assert_allclose(v_fd, 0.5 * (cols[1:, 3:6] + cols[:-1, 3:6]), atol=1e-3 * vmax.max())
    assert np.all(np.abs(cols[:, 3:6]) <= vmax * (1 + 1e-12))
    assert np.all(np.abs(cols[:, 6:9]) <= amax * (1 + 1e-12))
    # the hull bounds are bounds, and the active one is tight
    vb, ab = result.hull_bounds()
    assert np.all(np.abs(cols[:, 3:6]).max(axis=0) <= vb * (1 + 1e-12))
    assert np.all(np.abs(cols[:, 6:9]).max(axis=0) <= ab * (1 + 1e-12))
    if result.active.startswith("joint"):
        assert result.worst_ratio()[0] == pytest.approx(1.0, abs=1e-6)
    assert np.max(np.abs(cols[:, 3:6]) / vmax) > 0.5  # a limit nearly binds: the check is not slack


def test_decel_time_is_the_largest_allowed(spec, result):
    t_d = result.t_d
    assert plan_catch(spec, decel_time=t_d).t_d == t_d  # the optimum itself is feasible
    t_ws, _ = workspace_time(spec)
    for longer in [t_d * (1 + 1e-6), t_d * 1.01, *np.linspace(t_d * 1.05, 2 * t_ws, 40)]:
        with pytest.raises(InfeasibleError):
            plan_catch(spec, decel_time=float(longer))
    f = np.linalg.norm(result.force)
    assert f == pytest.approx(spec.object.mass * np.hypot(*spec.catch.velocity) / t_d, rel=1e-12)


def test_cli_writes_table_and_report(tmp_path, result):
    out, rep = tmp_path / "c.csv", tmp_path / "c.json"
    r = _cli(SAMPLE, "-o", out, "--report", rep)
    assert r.exit_code == 0, r.output + r.stderr
    assert "t_d =" in r.stderr and "worst limit ratio" in r.stderr
    meta, cols, data = _read_table(out)
    assert meta["format"] == "gcodetraj-joints-1" and meta["units"] == "rad, m"
    assert float(meta["period_s"]) == 0.001 and float(meta["catch_time_s"]) == 0.3
    assert float(meta["decel_time_s"]) == result.t_d
    assert cols == "t,q1,q2,q3,dq1,dq2,dq3,ddq1,ddq2,ddq3,x,y,vx,vy".split(",")
    assert data[0, 0] == 0 and data[-1, 0] == pytest.approx(result.duration, abs=1e-15)
    links = (0.20, 0.15, 0.10)
    np.testing.assert_allclose(data[:, 10:12], kinematics.fk(links, data[:, 1:4]), atol=1e-12)
    k = int(np.argmin(np.abs(data[:, 0] - 0.3)))
    assert np.max(np.abs(data[k, 10:12] - (0.1, 0.3))) <= 1e-6  # row t_c is on the 1 ms grid
    report = json.loads(rep.read_text())
    assert report["decel_time_s"] == result.t_d
    assert 0 < max(j["vel_ratio"] for j in report["joints"].values()) <= 1
    before = out.read_bytes()
    assert _cli(SAMPLE, "-o", out).exit_code == 0
    assert out.read_bytes() == before  # deterministic


def _write(tmp_path, data) -> Path:
    def val(v):
        return "[" + ", ".join(map(repr, v)) + "]" if isinstance(v, (list, tuple)) else repr(v)

    text = "".join(f"[{sec}]\n" + "".join(f"{k} = {val(v)}\n" for k, v in body.items())
                   for sec, body in data.items())
    path = tmp_path / "spec.toml"
    path.write_text(text.replace("'", '"'), encoding="utf-8")
    return path


@pytest.mark.parametrize("section, key, value, words", [
    ("catch", "position", [0.39, 0.39], ["out of reach", "0.5515"]),
    ("catch", "time", 0.03, ["no deceleration time", "joint"]),
    ("arm", "vmax", [18.8, 62.8, 1.0], ["no deceleration time", "joint 3 velocity"]),
])
def test_infeasible_catch_is_a_clean_error(tmp_path, section, key, value, words):
    data = _data()
    data[section][key] = value
    out = tmp_path / "never.csv"
    r = _cli(_write(tmp_path, data), "-o", out)
    assert r.exit_code == 1
    assert "Traceback" not in r.output + r.stderr and "internal error" not in r.stderr
    for w in words:
        assert w in r.stderr, r.stderr
    assert not out.exists()


@pytest.mark.parametrize("section, key, value, words", [
    ("arm", "vmax", [18.8, -62.8, 10.5], ["arm.vmax[2] = -62.8", "expected 0 < arm.vmax <="]),
    ("arm", "links", [0.2, 0.15], ["arm.links needs 3 numbers"]),
    ("catch", "position", [0.1, 0.5], ["catch.position[y] = 0.5", "outside the workspace"]),
    ("object", "mass", 0, ["object.mass = 0", "expected 0 < object.mass"]),
    ("catch", "velocity", [0, 0], ["catch.velocity", "moving object"]),
])
def test_bad_spec_is_a_config_error(tmp_path, section, key, value, words):
    data = _data()
    data[section][key] = value
    r = _cli(_write(tmp_path, data))
    assert r.exit_code == 1 and "Traceback" not in r.stderr
    for w in words:
        assert w in r.stderr, r.stderr
    with pytest.raises(ConfigError):
        parse_catch_spec(data)


def test_given_orientation_is_used(spec):
    data = _data()
    data["catch"]["orientation"] = 0.9
    r = plan_catch(parse_catch_spec(data))
    assert r.pose.phi == 0.9 and abs(np.sum(r.pose.q) - 0.9) < 1e-12


def test_a_misspelt_spec_key_gets_the_nearest_name():
    data = _data()
    data["arm"]["link"] = data["arm"].pop("links")
    with pytest.raises(ConfigError, match=r"arm.link: unknown key: did you mean 'links'\?"):
        parse_catch_spec(data)
