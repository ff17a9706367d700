"""A progress bar on standard error, shown only when standard error is a terminal.

    with progress_bar("pocket.ngc", "pieces") as tick:   # tick is None when no bar is shown
        compile_program(path, config, progress=tick)

The bar shows items done / total, items per second and the time left; it disappears when
done (the caller prints its own summary line). rich is imported only when a bar is shown.
"""

from __future__ import annotations

import contextlib
import sys


def wanted(quiet: bool, stream=None) -> bool:
    """A bar only on a terminal, and never with --quiet."""
    stream = sys.stderr if stream is None else stream
    try:
        return not quiet and stream.isatty()
    except (AttributeError, ValueError):
        return False


@contextlib.contextmanager
def progress_bar(label: str, unit: str, enabled: bool = True, total: int | None = None):
    """Yield ``tick(done, total)`` that advances a bar, or None if ``enabled`` is false."""
    if not enabled:
        yield None
        return
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, ProgressColumn, TextColumn, TimeRemainingColumn
    from rich.text import Text

    class Rate(ProgressColumn):
        def render(self, task):
            return Text(f"{task.speed or 0.0:,.0f} {unit}/s")

    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TextColumn(unit),
               Rate(), TextColumn("left"), TimeRemainingColumn())
    with Progress(*columns, console=Console(stderr=True), transient=True) as bar:
        task = bar.add_task(label, total=total)

        def tick(done: int, of: int) -> None:
            bar.update(task, completed=done, total=of)

        yield tick
