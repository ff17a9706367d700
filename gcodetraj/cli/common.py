"""What the commands share: the error wrapper, the limit options and the machine configuration.

Exit codes: 0 ok, 1 bad input or a failed check, 2 usage. Heavy modules (casadi, the planner)
are imported inside the commands that need them, so that check and parse start fast.
"""

from __future__ import annotations

import functools
import os
import signal
import sys
import warnings

import click

from gcodetraj.errors import GcodetrajError, GcodetrajWarning

DEFAULTS_HELP = (
    "Defaults: vmax 80, amax 500, jmax 10000 per axis (mm/s, mm/s^2, mm/s^3), tolerance 0.2 mm, "
    "rapid tolerance 0.5 mm, servo period 0.001 s. A machine file (TOML) sets them; flags override it."
)


# CasADi's solvers catch a KeyboardInterrupt raised inside them and carry on, so after SIGINT or
# SIGTERM the interrupt is raised again every RERAISE_S seconds until it leaves the solver and
# unwinds the command (atomic writes then remove their temporary files).
RERAISE_S = 0.1
EXIT_ON_SIGNAL = {signal.SIGINT: 130, signal.SIGTERM: 143}
_received: list[int] = []


def _interrupt(signum, frame):
    _received.append(signum)
    signal.setitimer(signal.ITIMER_REAL, RERAISE_S, RERAISE_S)
    raise KeyboardInterrupt


def _reraise(signum, frame):
    raise KeyboardInterrupt


def _install_signal_handlers() -> dict:
    """Only where Python's defaults are in force: a signal a shell ignores (a background job's
    SIGINT) stays ignored, and a host application or test runner keeps its own handlers.
    Returns the handlers replaced, to be put back."""
    if os.name != "posix":
        return {}
    defaults = {signal.SIGINT: signal.default_int_handler, signal.SIGTERM: signal.SIG_DFL}
    ours = [s for s, default in defaults.items() if signal.getsignal(s) is default]
    replaced = {s: signal.signal(s, _interrupt) for s in ours}
    if ours:
        replaced[signal.SIGALRM] = signal.signal(signal.SIGALRM, _reraise)
    _received.clear()
    return replaced


_python_showwarning = warnings.showwarning


def _show_warning(message, category, *where, **kw):
    """Our warnings as compilers print them (file:line:col: warning: ...); others as Python does."""
    if issubclass(category, GcodetrajWarning):
        click.echo(str(message), err=True)
    else:
        _python_showwarning(message, category, *where, **kw)


def reported(fn):
    """Run a command; a GcodetrajError becomes its message on stderr and exit code 1; SIGINT and
    SIGTERM stop it, leaving no output, with exit code 130 and 143."""

    @functools.wraps(fn)
    def run(*args, **kwargs):
        replaced = _install_signal_handlers()
        warnings.showwarning = _show_warning
        try:
            return fn(*args, **kwargs)
        except click.ClickException:  # usage errors: click prints them, exit code 2
            raise
        except BaseException as e:
            signal.setitimer(signal.ITIMER_REAL, 0)
            if _received or isinstance(e, KeyboardInterrupt):  # whatever the interrupt turned into
                click.echo("interrupted", err=True)
                sys.exit(EXIT_ON_SIGNAL[_received[-1]] if _received else 130)
            if isinstance(e, GcodetrajError):
                click.echo(str(e), err=True)
                sys.exit(e.exit_code)
            if isinstance(e, BrokenPipeError):  # the reader went away (| head): nothing left to say
                sys.stderr.close()
                os._exit(0)
            if isinstance(e, Exception) and not os.environ.get("GCODETRAJ_DEBUG"):  # a bug of ours
                click.echo(f"internal error: {type(e).__name__}: {e} (set GCODETRAJ_DEBUG=1 for a traceback)",
                           err=True)
                sys.exit(1)
            raise
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
            for signum, handler in replaced.items():
                signal.signal(signum, handler)

    return run


def triple(ctx, param, value):
    """A click callback: "V" or "VX,VY,VZ" as three floats."""
    if value is None:
        return None
    try:
        parts = [float(v) for v in value.split(",")]
    except ValueError:
        raise click.BadParameter(f"expected a number or X,Y,Z numbers, got {value!r}") from None
    if len(parts) not in (1, 3):
        raise click.BadParameter(f"expected 1 or 3 comma-separated numbers, got {len(parts)}")
    return parts if len(parts) == 3 else parts * 3


def start_point(ctx, param, value):
    """A click callback: the machine position at program start, "X,Y,Z"."""
    if value is None:
        return (0.0, 0.0, 0.0)
    parts = triple(ctx, param, value)
    if len(value.split(",")) != 3:
        raise click.BadParameter("expected X,Y,Z")
    return tuple(parts)


start_option = click.option("--start", callback=start_point,
                            help="Machine position at program start, X,Y,Z in mm (default 0,0,0).")

limit_options = [
    click.option("--machine", "machine", type=click.Path(dir_okay=False), help="Machine file (TOML)."),
    click.option("--vmax", callback=triple, help="Velocity limit, mm/s: V or VX,VY,VZ."),
    click.option("--amax", callback=triple, help="Acceleration limit, mm/s^2: A or AX,AY,AZ."),
    click.option("--jmax", callback=triple, help="Jerk limit, mm/s^3: J or JX,JY,JZ."),
    click.option("--tol", type=float, help="Default blending tolerance, mm (G64 P overrides it per block)."),
    start_option,
]


def with_limits(fn):
    for opt in reversed(limit_options):
        fn = opt(fn)
    return fn


# How programs are read (LinuxCNC's INI and tool table); [gcode] in the machine file.
gcode_options = [
    click.option("--block-delete", is_flag=True, default=None,
                 help="Skip lines starting with '/' (LinuxCNC's block delete switch; off by default)."),
    click.option("--tool-table", type=click.Path(dir_okay=False),
                 help="LinuxCNC tool table (T1 P1 Z1.5 D0.25 ;comment, mm) for T, M6, G43 H, G10 L1."),
    click.option("--subroutine-path", multiple=True, type=click.Path(file_okay=False),
                 help="Folder where o<name> call finds name.ngc (repeatable; the program's own "
                      "folder is searched last)."),
]


def with_gcode_options(fn):
    for opt in reversed(gcode_options):
        fn = opt(fn)
    return fn


def with_program_options(fn):
    """check / parse: the machine file (for its [gcode] table) and the G-code reading flags."""
    fn = click.option("--machine", type=click.Path(dir_okay=False),
                      help="Machine file (TOML); its [gcode] table is read.")(fn)
    return with_gcode_options(fn)


def _gcode_overrides(block_delete, tool_table, subroutine_path) -> dict:
    return {"block_delete": block_delete,
            "tool_table": os.path.abspath(tool_table) if tool_table else None,
            "subroutine_path": tuple(os.path.abspath(p) for p in subroutine_path) or None}


def machine_config(machine, vmax=None, amax=None, jmax=None, tol=None, period=None, spans=None,
                   block_delete=None, tool_table=None, subroutine_path=()):
    """The machine file (or the defaults) with the flags that were given laid over it."""
    from gcodetraj.config import load_machine

    return load_machine(machine, {"limits": {"vmax": vmax, "amax": amax, "jmax": jmax},
                                  "planner": {"tolerance": tol, "period": period, "exact_spans": spans},
                                  "gcode": _gcode_overrides(block_delete, tool_table, subroutine_path)})


def echo_notes(program) -> None:
    """What the interpreter read and ignored, or assumed (a G43 H without a tool table ...)."""
    for note in program.notes:
        click.echo(note, err=True)
