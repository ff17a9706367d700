"""The command line: one module a command, the click group here.

Exit codes: 0 ok, 1 bad input or a failed check, 2 usage (cli/common.py).
"""

from __future__ import annotations

import click

from gcodetraj import __version__
from gcodetraj.cli.catch import catch
from gcodetraj.cli.check import check
from gcodetraj.cli.common import DEFAULTS_HELP
from gcodetraj.cli.compile import compile
from gcodetraj.cli.pareto import pareto
from gcodetraj.cli.parse import parse
from gcodetraj.cli.plot import plot
from gcodetraj.cli.simulate import simulate
from gcodetraj.cli.verify import verify


@click.group(help="Compile CNC G-code into time-optimal, jerk-limited setpoint tables.\n\n" + DEFAULTS_HELP)
@click.version_option(__version__, prog_name="gcodetraj")
def main():
    pass


for command in (check, parse, compile, verify, plot, pareto, catch, simulate):
    main.add_command(command)
