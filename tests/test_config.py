"""Machine files: every field is read as what it is, and a mistake is named with a fix."""

from __future__ import annotations

import pytest

from gcodetraj.config import load_machine
from gcodetraj.errors import ConfigError

BAD = [
    # a quoted number was read digit by digit: "555" became [5, 5, 5]
    ('[limits]\namax = "555"\n', 'm.toml:2:8: error: limits.amax: amax = \'555\' is not a number'),
    ('[limits]\nvmax = "80"\n', "expected a number (vmax = 80) or three numbers for x, y, z"),
    ('[limits]\nvmax = [80, "80", 80]\n', "vmax[y] = '80' is not a number"),
    ('[limits]\njmax = true\n', "jmax = True is not a number"),
    ('[limits]\njmx = 3\n', "m.toml:2:1: error: limits.jmx: unknown key: did you mean 'jmax'?"),
    ('[limtis]\nvmax = 3\n', "limtis: unknown key: did you mean 'limits'?"),
    ('[planner]\ntolerence = 0.1\n', "planner.tolerence: unknown key: did you mean 'tolerance'?"),
    ('[planner]\nzzz = 0.1\n', "planner.zzz: unknown key: expected one of period, tolerance"),
    ('[planner]\nperiod = "0.001"\n', "planner.period = '0.001': expected a number (without quotes)"),
    ('[planner]\ntolerance = "0.2"\n', "planner.tolerance = '0.2': expected a number"),
    ('[planner]\ncontrol_points = true\n', "planner.control_points = True: expected a whole number"),
    ('[planner]\nmax_window = 12.0\n', "planner.max_window = 12.0: expected a whole number"),
]


@pytest.mark.parametrize("text, message", BAD, ids=[m[:40] for _, m in BAD])
def test_bad_machine_field_is_named_with_a_fix(tmp_path, text, message):
    path = tmp_path / "m.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_machine(str(path))
    assert message in str(info.value).replace(str(tmp_path) + "/", "")


def test_numbers_and_lists_are_read_as_written(tmp_path):
    path = tmp_path / "m.toml"
    path.write_text("[limits]\namax = 555\nvmax = [80, 80.5, 40]\n[planner]\ntolerance = 0.05\nperiod = 0.002\n")
    config = load_machine(str(path))
    assert config.limits.amax == (555.0, 555.0, 555.0)
    assert config.limits.vmax == (80.0, 80.5, 40.0)
    assert (config.planner.tolerance, config.planner.period) == (0.05, 0.002)


def test_flags_still_override_the_file(tmp_path):
    path = tmp_path / "m.toml"
    path.write_text("[limits]\namax = 555\n")
    config = load_machine(str(path), {"limits": {"amax": [100.0, 100.0, 100.0]}, "planner": {"tolerance": 0.3}})
    assert config.limits.amax == (100.0, 100.0, 100.0) and config.planner.tolerance == 0.3
