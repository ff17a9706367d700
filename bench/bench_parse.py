"""Parse throughput, in blocks per second, on the largest CAM file of the corpus.

    python bench/bench_parse.py [PROGRAM]

Prints parse_program (fast path with lark fallback, as used), the fast path alone and the
lark path alone. The corpus is shared/corpus beside the repository, or $GCODETRAJ_CORPUS.
"""

from __future__ import annotations

import gc
import os
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))  # a script: import the package from this checkout

from gcodetraj.gcode.parse import _fast_reader, parse_line, parse_program  # noqa: E402

TIGER = "cam/CauldronDevelopmentLLC__CAMotics/examples/tiger/tiger.nc"
REPEATS = 5


def default_program() -> Path:
    corpus = Path(os.environ.get("GCODETRAJ_CORPUS", REPO.parent / "shared" / "corpus"))
    return corpus / TIGER


def best_rate(count: int, run, repeats: int = REPEATS) -> float:
    """count / the fastest of ``repeats`` runs."""
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - start)
    return count / best


def main(argv: list[str]) -> int:
    path = Path(argv[0]) if argv else default_program()
    if not path.is_file():
        print(f"no program at {path} (set GCODETRAJ_CORPUS)", file=sys.stderr)
        return 2
    text = path.read_bytes().decode("utf-8", errors="replace")
    start = time.perf_counter()
    parsed = parse_program(text, path.name)  # also builds the grammar once
    first = time.perf_counter() - start
    blocks = len(parsed.blocks)
    lines = [(n, t.removesuffix("\r")) for n, t in enumerate(text.split("\n"), 1) if t.strip()]
    fast = _fast_reader()
    fast_lines = sum(fast(t, n) is not None for n, t in lines)

    def fast_only():
        gc.disable()  # as parse_program does
        try:
            for n, t in lines:
                fast(t, n)
        finally:
            gc.enable()

    def lark_only():
        for n, t in lines:
            parse_line(t, n, path.name)

    print(f"{path.name}: {len(lines)} non-blank lines, {blocks} blocks, "
          f"{len(parsed.errors)} errors, {fast_lines} lines on the fast path")
    print(f"first parse_program (grammar build included): {first:.3f} s")
    print(f"parse_program: {best_rate(blocks, lambda: parse_program(text, path.name)):,.0f} blocks/s")
    print(f"fast path only: {best_rate(len(lines), fast_only):,.0f} lines/s")
    print(f"lark path only: {best_rate(len(lines), lark_only, repeats=1):,.0f} lines/s")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
