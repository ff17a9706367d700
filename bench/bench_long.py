"""Long programs: peak memory and wall time of whole compiles, and --jobs on one program.

    python bench/bench_long.py               # all cases below
    python bench/bench_long.py day jobs      # some of them: tiger, arrays, day, jobs, check

- tiger: the corpus's tiger.nc (17,900 s of motion) end to end with -o tiger.npz;
- arrays: tiger.nc planned once, its streamed npz compared with the in-memory table (needs ~3 GB);
- day: a generated 20-hour program (cuts with hour-long dwells between them) to npz;
- jobs: the sample parts joined by M6 tool changes, --jobs 1 against --jobs 2 (ratio, and the
  two tables compared byte for byte);
- check: the dense check alone (DenseCheck.feed) on the day program's table, rows/s;
- hour: a 1-hour program (cuts and dwells, 3.6 M rows) to npz with this tree and, if the
  environment names one in GCODETRAJ_BEFORE (a checkout of an older commit), with that tree
  too, in the same run: peak memory and wall time before and after; then `gcodetraj verify`
  of that table (and of a CSV of it) with both trees.

Each compile runs as its own child process; its peak resident memory is the child's
ru_maxrss (os.wait4), its wall time the parent's clock.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CORPUS = Path(os.environ.get("GCODETRAJ_CORPUS", REPO.parent / "shared" / "corpus"))
TIGER = CORPUS / "cam" / "CauldronDevelopmentLLC__CAMotics" / "examples" / "tiger" / "tiger.nc"
CAM_LINES = 3000  # tiger's first lines for the check rate on moving rows
PARTS = [REPO / "samples" / "pocket.ngc", REPO / "samples" / "tut.ngc", REPO / "samples" / "star.ngc"]


def compile_child(*args, tree: Path = REPO, command: str = "compile") -> tuple[float, float, int]:
    """(wall s, peak RSS MB, exit code) of ``gcodetraj compile ARGS -q`` (or another command) in a
    child process."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    t0 = time.perf_counter()
    quiet = ["-q"] if command == "compile" else []
    # run from the tree: python -m puts the working folder first on the path, before PYTHONPATH
    proc = subprocess.Popen([sys.executable, "-m", "gcodetraj", command, *map(str, args), *quiet], env=env, cwd=tree,
                            stdout=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    return time.perf_counter() - t0, usage.ru_maxrss / 1024, proc.returncode


def day_program(folder: Path, hours: float = 20.0) -> Path:
    """Pocket-like cuts with dwells between them, ``hours`` of motion in all."""
    cut = (REPO / "samples" / "pocket.ngc").read_text().splitlines()
    body = [line for line in cut if line.strip() and not line.strip().upper().startswith(("M2", "M30", "%"))]
    lines, cuts = [], 20
    dwell = hours * 3600 / cuts
    for _ in range(cuts):
        lines += body + [f"G4 P{dwell:.0f}"]
    path = folder / "day.ngc"
    path.write_text("\n".join(lines + ["M2"]) + "\n")
    return path


def changes_program(folder: Path, repeats: int = 3) -> Path:
    """The sample parts one after the other, a tool change (M6) between them."""
    lines = []
    for k in range(repeats):
        for n, part in enumerate(PARTS):
            if not part.exists():
                continue
            body = [line for line in part.read_text().splitlines()
                    if line.strip() and not line.strip().upper().startswith(("M2", "M30", "%"))]
            lines += body + [f"T{n + 1} M6", "G0 X0 Y0 Z5"]
    path = folder / "changes.ngc"
    path.write_text("\n".join(lines + ["M2"]) + "\n")
    return path


def case_tiger(folder: Path) -> None:
    if not TIGER.exists():
        print(f"tiger: {TIGER} not found (set GCODETRAJ_CORPUS)")
        return
    out = folder / "tiger.npz"
    wall, rss, rc = compile_child(TIGER, "-o", out)
    size = out.stat().st_size / 1e9 if out.exists() else 0
    print(f"tiger.nc -> npz: wall {wall:.0f} s, peak RSS {rss:.0f} MB (limit 1536), rc {rc}, {size:.2f} GB")


def case_arrays(folder: Path) -> None:
    """tiger.nc planned once; the streamed NPZ's arrays against the in-memory table of that plan."""
    sys.path.insert(0, str(REPO))
    import numpy as np

    from gcodetraj.api import _plan, table_meta
    from gcodetraj.config import load_machine
    from gcodetraj.emit.sample import sample
    from gcodetraj.emit.stream import stream_table, table_writer

    if not TIGER.exists():
        print(f"arrays: {TIGER} not found (set GCODETRAJ_CORPUS)")
        return
    config = load_machine(None)
    _, plan = _plan(str(TIGER), config, (0.0, 0.0, 0.0), None, "coupled")
    out = folder / "stream.npz"
    with table_writer(out, "npz", table_meta(str(TIGER), config, plan.trajectory.duration, "coupled", (0, 0, 0),
                                              None)) as write:
        stream_table(plan.trajectory, config.planner.period, None, write)
    table = sample(plan.trajectory, config.planner.period)
    whole = {"t": table.t, "line": table.line}
    for k, axis in enumerate("xyz"):
        for prefix, col in (("", table.p), ("v", table.v), ("a", table.a), ("j", table.j)):
            whole[prefix + axis] = col[:, k]
    with np.load(out) as z:
        same = all(np.array_equal(z[name], col) for name, col in whole.items())
    print(f"tiger.nc streamed npz vs in-memory table: {len(table):,} rows, identical arrays {same}")


def case_day(folder: Path) -> None:
    prog = day_program(folder)
    out = folder / "day.npz"
    wall, rss, rc = compile_child(prog, "-o", out)
    size = out.stat().st_size / 1e9 if out.exists() else 0
    print(f"20-hour program -> npz: wall {wall:.0f} s, peak RSS {rss:.0f} MB (limit 1536), rc {rc}, {size:.2f} GB")


def case_hour(folder: Path) -> None:
    prog = day_program(folder, 1.0)
    trees = [("after", REPO)] + ([("before", Path(os.environ["GCODETRAJ_BEFORE"]))]
                                 if os.environ.get("GCODETRAJ_BEFORE") else [])
    for name, tree in trees:
        out = folder / f"hour_{name}.npz"
        wall, rss, rc = compile_child(prog, "-o", out, tree=tree)
        print(f"1-hour program -> npz, {name} ({tree.name}): wall {wall:.0f} s, peak RSS {rss:.0f} MB, rc {rc}")
    csv = folder / "hour.csv"
    compile_child(prog, "-o", csv)
    for table in (folder / "hour_after.npz", csv):
        for name, tree in trees:
            wall, rss, rc = compile_child(prog, table, tree=tree, command="verify")
            print(f"verify {table.suffix} of the 1-hour table, {name}: wall {wall:.0f} s, peak RSS {rss:.0f} MB, rc {rc}")


def case_jobs(folder: Path) -> None:
    prog = changes_program(folder, 8)  # 24 tool changes: the worker start-up (~1 s) is not the figure
    one, two = folder / "one.npz", folder / "two.npz"
    w1, r1, c1 = compile_child(prog, "-o", one, "--jobs", "1")
    w2, r2, c2 = compile_child(prog, "-o", two, "--jobs", "2")
    same = one.exists() and two.exists() and one.read_bytes() == two.read_bytes()
    print(f"tool changes ({prog.stat().st_size // 1000} kB of G-code): --jobs 1 {w1:.1f} s, --jobs 2 {w2:.1f} s, "
          f"ratio {w1 / w2:.2f}x (target 1.7x), byte-identical {same}, rc {c1} {c2}, peak RSS {r1:.0f}/{r2:.0f} MB")


def case_check(folder: Path) -> None:
    """The dense check alone: a 2-hour program of cuts and dwells, and CAM moves (tiger's first lines)."""
    head = folder / "tiger_head.nc"
    if TIGER.exists():
        head.write_text("\n".join(TIGER.read_text().splitlines()[:CAM_LINES] + ["M2"]) + "\n")
    for prog in (day_program(folder, 2.0), head):
        if prog.exists():
            check_rate(prog)


def check_rate(prog: Path) -> None:
    sys.path.insert(0, str(REPO))
    from gcodetraj.api import _plan
    from gcodetraj.config import load_machine
    from gcodetraj.emit.sample import sample_chunks
    from gcodetraj.verify import DenseCheck

    config = load_machine(None)
    program, plan = _plan(str(prog), config, (0.0, 0.0, 0.0), None, "coupled")
    check = DenseCheck(program, config.limits.to_limits(), config.planner.tolerance_for, config.planner.period)
    rows, spent, cpu = 0, 0.0, 0.0
    for chunk in sample_chunks(plan.trajectory, config.planner.period):
        t0, c0 = time.perf_counter(), time.process_time()
        check.feed(*chunk)
        spent, cpu = spent + time.perf_counter() - t0, cpu + time.process_time() - c0
        rows += len(chunk[0])
    t0, c0 = time.perf_counter(), time.process_time()
    ok = check.result().ok
    spent, cpu = spent + time.perf_counter() - t0, cpu + time.process_time() - c0
    print(f"dense check of {prog.name}: {rows:,} rows in {spent:.1f} s wall ({rows / spent / 1e6:.2f} M rows/s, target 1), "
          f"{cpu:.1f} s CPU ({rows / cpu / 1e6:.2f} M rows/s), ok {ok}")


CASES = {"tiger": case_tiger, "arrays": case_arrays, "day": case_day, "jobs": case_jobs, "check": case_check,
         "hour": case_hour}

if __name__ == "__main__":
    chosen = sys.argv[1:] or list(CASES)
    with tempfile.TemporaryDirectory() as tmp:
        for name in chosen:
            CASES[name](Path(tmp))
    print("command: python bench/bench_long.py " + " ".join(chosen))
