"""The default planner: coupled time-optimal reshaping over a rolling horizon.

Each window covers the stopping distance ahead (or ends at a programmed stop) and must end at
rest, so the plan it leaves behind is always a safe continuation. A window's durations are
searched between an optimistic guess (the jerk-limited reference profile) and a known-feasible
plan (the previous window's tail plus a rest-to-rest move along the new chord); the first
feasible LP is taken, then the duration of its second piece (the one this window fixes) is
shortened while the LP stays feasible; on runs of up to STEP_MAX_PIECES pieces a sequential-LP
step on all of the window's durations takes that place instead (window.WindowLP.step). Only its
first piece is committed. If no LP succeeds, the safe plan itself is used: the compile never
fails for lack of a solution.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from functools import cache

import numpy as np

from gcodetraj.config import MachineConfig
from gcodetraj.errors import InfeasibleError, SourceSpot
from gcodetraj.geometry.base import Program
from gcodetraj.limits import Limits
from gcodetraj.numerics import CHECK_SLACK, ROUNDING
from gcodetraj.plan import compress, polish, reference
from gcodetraj.plan.base import PlanResult, PlanStats, Progress, leading_dwells
from gcodetraj.plan.pieces import ArcPiece, TubeChord, build_pieces
from gcodetraj.plan.stretches import ExactRun, exact_runs
from gcodetraj.plan.window import (
    ChordSpline,
    Geometry,
    State,
    frames,
    operators,
    region_counts,
    start_points,
    window_lp,
)
from gcodetraj.spline.bspline import clamped_knots, nonzero_basis
from gcodetraj.trajectory import Trajectory, TrajectoryPiece

# Interpolation steps from the optimistic durations (0) towards the safe ones (1).
LADDER = (0.0, 0.35, 0.7, 0.9)
STOP_MARGIN = 1.15  # window covers this multiple of the stopping distance
# A window with an arc piece also ends once it holds this many control points: arc pieces have
# many, and HiGHS took up to seconds on windows of 150 points at 0.01 mm (12 chords of 7 points,
# the most a window of chords has at tight tolerances, took tens of ms).
WINDOW_POINTS = 64
EXACT_SLACK = CHECK_SLACK  # the exact post-solve check: float rounding only
# After a feasible rung, piece 1's duration is scaled down: first guess, step, floor, LP budget.
# The reference sits 5-20 % above what the LP allows where corners or short moves slow it.
TIGHTEN_START, TIGHTEN_STEP, TIGHTEN_FLOOR, TIGHTEN_TRIES = 0.9, 0.05, 0.5, 3
# Fewest control points a piece gets. With 6, a short chord between two C2 joins has no point
# of its own (3 follow the previous piece, 3 the next), which pins its timing at tight tolerances.
MIN_CONTROL = 7
# A piece planned alone (stop to stop): bisection steps on its duration, and its most control
# points (12 spans cannot shape a long acceleration-limited move: 24 % slow on a 300 mm line).
ALONE_STEPS, ALONE_CONTROL = 10, 40
# Bisection steps on the duration of an arc piece in place 1 of a window (see _tighten_arc).
ARC_STEPS = 6
# Chord length (mm) per two control points: v a / j of the thesis machine (80 mm/s, 500 mm/s^2,
# 10000 mm/s^3), fixed so that the LP a window solves never loses freedom as a limit rises.
POINT_SPACING = 4.0
# Feed rows are most of a window LP's rows. Where even the shortest duration a window may try
# keeps a piece's mean speed below this share of F, its LP leaves them out; the exact check then
# holds the feed, and only a solution that fails it is solved again with the feed rows.
FEED_IDLE = 0.5
# The duration step (window.WindowLP.step, section 2 of docs/METHOD.md): its trust region
# |dT / T|; the most steps a window takes, the shares of a step tried, the least gain that earns
# another step; and the LPs a run may spend per second of its reference time before its windows
# take one step only (more steps: the OMG-tools pocket at 0.01 mm 7.36 -> 6.99 s, but pocket.ngc
# at 0.001 mm took 2.5 times the LPs and 2.5 times its motion time to plan). The longest run the
# step is used on: longer runs (dense CAM code) keep the plain search, where it cost four times
# the LP solves for the same motion (cam1000 at 0.01 mm: 650 -> 2625).
STEP_REACH = 0.3
STEP_TRIES = 6
STEP_FRACS = (1.0, 0.3, 0.1)
STEP_GAIN = 0.01
STEP_LPS_PER_S = 120.0
STEP_MAX_PIECES = 400
# A run is taken from exact mode without planning it coupled where exact mode needs at most this
# share of the reference's time (plain search, duration step): on the samples the plain search
# beat its reference by at most 11 %, the step by at most 25 % (star.ngc at 0.01 mm: 0.750,
# tut.ngc 0.806). (Any other run exact mode plays faster is still taken after planning it.)
EXACT_FIRST = {False: 0.85, True: 0.7}


@dataclass
class CoupledStats(PlanStats):
    """PlanStats plus the rolling horizon's windows and its HiGHS LP solves, and the IPOPT solves
    of the stretches also planned the exact way (stretches.py)."""

    windows: int = 0
    lp_solves: int = 0
    nlp_solves: int = 0
    runs: int = 0  # stretches between programmed stops, each planned alone
    compressed_runs: int = 0  # runs of tiny moves planned along a fitted curve (compress.py)

    def add(self, other: CoupledStats) -> None:
        """Count another plan's solves and fallbacks in (its pieces and runs are not)."""
        self.windows += other.windows
        self.lp_solves += other.lp_solves
        self.nlp_solves += other.nlp_solves
        self.compressed_runs += other.compressed_runs
        self.fallbacks += other.fallbacks


def feed_can_bind(p: TubeChord, lim: Limits) -> bool:
    """Whether F can bind: below the largest speed the per-axis limits allow."""
    return p.feed < float(np.linalg.norm(lim.vmax))


def path_caps(p: TubeChord, lim: Limits) -> tuple[float, float, float]:
    """The path speed, acceleration and jerk the axis limits (and F) allow along the chord."""
    if isinstance(p, ArcPiece):
        return _arc_caps(p, lim)
    d = p.direction
    v = reference.axis_caps(d, lim.vmax)
    return (min(v, p.feed), reference.axis_caps(d, lim.amax), reference.axis_caps(d, lim.jmax))


def _arc_caps(p: ArcPiece, lim: Limits) -> tuple[float, float, float]:
    """path_caps on an arc piece: the worst of its tangents, and the speed at which going round
    at the band's outer radius needs the axes' acceleration and jerk in their best direction
    (the reference's guess, optimistic like the rest of it)."""
    arc = p.arc
    t = np.linspace(0.0, arc.sweep, 9)
    tangents, normals = arc.tangent(t), arc.unit(t)

    def cap(dirs, limit, pick=min):
        return pick(reference.axis_caps(d, limit) for d in dirs)

    # Going round, the axes' best direction (45 deg to them on a circle in a coordinate plane):
    # the plans blend through where the normal is along an axis, so the worst one made the guess
    # pessimistic (OMG-tools pocket at 0.2 mm: 40 mm/s guessed, 48-57 planned; 6.014 -> 6.000 s).
    r = arc.r_out
    v = min(p.feed, cap(tangents, lim.vmax), math.sqrt(r * cap(normals, lim.amax, max)),
            (r * r * cap(tangents, lim.jmax, max)) ** (1.0 / 3.0))
    return v, cap(tangents, lim.amax), cap(tangents, lim.jmax)


def rest_to_rest(p: TubeChord, n: int, lim: Limits) -> ChordSpline:
    """A move along the chord (an arc piece: along its arc) from rest to rest; its duration
    meets every limit exactly."""
    if isinstance(p, ArcPiece):
        ctrl = p.arc.rest_polygon(n)
    else:
        lam = np.concatenate([[0.0, 0.0], np.linspace(0.0, 1.0, n - 4), [1.0, 1.0]])
        ctrl = p.a + np.outer(lam, p.b - p.a)
    d1, d2, d3 = operators(n)
    need = [np.max(np.abs(d1 @ ctrl) / lim.vmax), math.sqrt(np.max(np.abs(d2 @ ctrl) / lim.amax)),
            np.max(np.abs(d3 @ ctrl) / lim.jmax) ** (1 / 3)]
    if math.isfinite(p.feed):
        need.append(np.max(np.linalg.norm(d1 @ ctrl, axis=1)) / p.feed)
    return ChordSpline(ctrl, float(max(need)) * (1.0 + CHECK_SLACK))


def _exact_ok(pp: ChordSpline, p: TubeChord, lim: Limits) -> bool:
    """The hull guarantee checked with the true limits, the tube and the feed cap."""
    d1, d2, d3 = operators(len(pp.ctrl))
    T = pp.duration
    c = pp.ctrl
    tight = 1.0 + EXACT_SLACK
    if np.any(np.abs(d1 @ c) > lim.vmax * T * tight) or np.any(np.abs(d2 @ c) > lim.amax * T * T * tight):
        return False
    if np.any(np.abs(d3 @ c) > lim.jmax * T ** 3 * tight):
        return False
    if math.isfinite(p.feed) and np.any(np.linalg.norm(d1 @ c, axis=1) > p.feed * T * tight):
        return False
    if isinstance(p, ArcPiece):  # every span's control points in its region of the arc's band
        return p.arc.contains(c, CHECK_SLACK * max(1.0, p.length))
    rel = c - p.a
    along = rel @ p.direction
    across = rel - np.outer(along, p.direction)
    lateral = np.linalg.norm(across, axis=1)
    slack = CHECK_SLACK * max(1.0, p.length)
    # The tube's capsule: within the radius of the chord, its ends included. A cylinder cut at
    # the ends rejected junction points HiGHS put 1e-8 mm behind a chord's start (its tolerance,
    # not a defect): sshape.ngc at 0.2 mm lost a third of its window solves to that.
    beyond = np.maximum(0.0, np.maximum(-along, along - p.length))
    inside = np.hypot(lateral, beyond) <= p.radius + slack
    if p.bulge is not None:  # the arc's side of the chord reaches further, within its plane and ends
        toward = across @ p.bulge
        in_plane = np.linalg.norm(across - np.outer(toward, p.bulge), axis=1) <= slack
        inside |= in_plane & (toward >= 0) & (toward <= p.bulge_room + slack) & (beyond <= slack)
    return bool(np.all(inside))


def _end_state(pp: ChordSpline) -> State:
    d1, d2, _ = operators(len(pp.ctrl))
    T = pp.duration
    return State(pp.ctrl[-1].copy(), d1[-1] @ pp.ctrl / T, d2[-1] @ pp.ctrl / (T * T))


@cache
def _span_polynomials(n: int) -> np.ndarray:
    """(spans, 4, 4): power coefficients in the span's local t in [0, 1] of the 4 basis
    functions active there, for a clamped cubic with n control points (uniform spans)."""
    spans = n - 3
    t = np.array([0.125, 0.375, 0.625, 0.875])  # inside the span: no knot ambiguity
    _, values = nonzero_basis(clamped_knots(3, n), 3, ((np.arange(spans)[:, None] + t) / spans).reshape(-1))
    vander = np.vander(t, 4, increasing=True)
    return np.linalg.solve(vander, values.reshape(spans, 4, 4))  # [span, power, basis]


def _line_marks(pp: ChordSpline, p: TubeChord) -> tuple[tuple[float, int], ...]:
    """When the planned curve passes each merged move's start (projected on the chord).

    The first crossing is bracketed on a grid, then bisected to 1e-12 in tau, so a row is
    labelled with the move it is next to: within the tolerance of that move. The along-chord
    coordinate is evaluated span by span in power form (a basis evaluation per step cost
    10-15 % of the planning time on CAM programs).
    """
    if len(p.marks) == 1:
        return ((0.0, p.marks[0][1]),)
    n = len(pp.ctrl)
    spans = n - 3
    c = (pp.ctrl - p.a) @ p.direction
    window = np.lib.stride_tricks.sliding_window_view(c, 4)  # (spans, 4): each span's points
    coef = np.einsum("skb,sb->sk", _span_polynomials(n), window)

    def along(tau):
        s = np.minimum((tau * spans).astype(int), spans - 1)
        t = tau * spans - s
        k = coef[s]
        return ((k[:, 3] * t + k[:, 2]) * t + k[:, 1]) * t + k[:, 0]

    grid = np.linspace(0.0, 1.0, 257)
    on_grid = along(grid)
    dist = np.array([m[0] for m in p.marks[1:]])
    first = np.argmax(on_grid[None, :] >= dist[:, None], axis=1)  # first grid point past each start
    hi = np.where(on_grid[first] >= dist, grid[first], 1.0)
    lo = grid[np.maximum(first - 1, 0)]
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        past = along(mid) >= dist
        hi, lo = np.where(past, mid, hi), np.where(past, lo, mid)
    taus = np.maximum.accumulate(hi)
    return ((0.0, p.marks[0][1]),) + tuple((float(t), m[1]) for t, m in zip(taus, p.marks[1:]))


class _Horizon:
    def __init__(self, pieces: list[TubeChord], config: MachineConfig):
        self.pieces = pieces
        self.max_window = config.planner.max_window
        self.lim = config.limits.to_limits()
        self.caps = [path_caps(p, self.lim) for p in pieces]
        self.ns = [self.points(p, config.planner.control_points) for p in pieces]
        self.arcs = np.concatenate([[0], np.cumsum([isinstance(p, ArcPiece) for p in pieces])])  # arc pieces before k
        self.stepped = len(pieces) <= STEP_MAX_PIECES  # windows take the duration step
        self.frames = frames(pieces)

    def points(self, p: TubeChord, most: int) -> int:
        """Control points grow with the chord's length, one per POINT_SPACING / 2 mm, and never
        with the limits: a count taken from v a / j (the distance of one jerk ramp) fell as a
        limit rose, and fewer points ran slower (a 10 mm square at F600: 4.42 s at v 80, a 500,
        j 10000, 5.86 s at ten times those; a 1.1 mm line at F300: +38 % with 10x the a).
        An arc piece has the count its regions need (pieces.py caps it)."""
        if isinstance(p, ArcPiece):
            return max(MIN_CONTROL, p.arc.points_needed())
        return int(np.clip(MIN_CONTROL + round(2 * p.length / POINT_SPACING), MIN_CONTROL, most))

    def window_end(self, k: int, at_least: int, beyond: bool = False) -> int:
        """Index after the window's last piece: covers the stopping distance, ends at a stop.

        ``beyond`` (with the duration step): a piece that alone covers the stopping distance
        does not end the window, one more piece follows it. Else a long line that has to come to
        rest at the window's end leaves the stepped chords before it timed for that stop, and the
        next windows cannot speed the line up (the OMG-tools pocket at 0.2 mm: 6.80 s, 6.20 s)."""
        v, a, j = self.caps[k]
        need = STOP_MARGIN * reference.speed_change_distance(v, 0.0, a, j)
        end, covered = k, 0.0
        while end < len(self.pieces):
            room = self.pieces[end].length if end > k + 1 else 0.0  # room to stop after the next piece
            covered += room
            end += 1
            if self.pieces[end - 1].stop_after:
                break
            enough = covered >= need and not (beyond and room >= need)
            if end - k >= max(at_least, 2) and (enough or self.full(k, end)):
                break
        return end

    def capped(self, k: int, end: int) -> bool:
        """Whether the window was cut full (see ``full``) short of the stopping distance."""
        return self.full(k, end) and not self.pieces[end - 1].stop_after and end < len(self.pieces)

    def full(self, k: int, end: int) -> bool:
        """Whether pieces k .. end-1 fill a window: max_window pieces, or with an arc piece
        among them WINDOW_POINTS control points."""
        if end - k >= self.max_window:
            return True
        return self.arcs[end] > self.arcs[k] and sum(self.ns[k:end]) >= WINDOW_POINTS

    def reference_durations(self, win: list[TubeChord], ks: range, v_start: float) -> np.ndarray:
        caps = [self.caps[k] for k in ks]
        junction = []
        for i in range(len(win) - 1):
            p, q = win[i], win[i + 1]
            vj = reference.corner_speed(p.end_dir, q.start_dir, min(p.radius, q.radius), p.length,
                                        q.length, min(caps[i][1], caps[i + 1][1]),
                                        min(caps[i][2], caps[i + 1][2]))
            junction.append(min(vj, caps[i][0], caps[i + 1][0]))
        junction.append(0.0)
        return reference.durations([p.length for p in win], [c[0] for c in caps],
                                   [c[1] for c in caps], [c[2] for c in caps], junction, v_start)


class _Tightener:
    """Shorten piece 1, the one this window fixes for good, as far as the LP allows.

    Neighbouring windows reach similar scales, so the search starts from the last one reached:
    a feasible guess is pushed one step further, an infeasible one backs off halfway to 1.
    After a window where nothing was feasible one probe only is spent: such stretches (CAM runs
    of tiny moves) rarely tighten, and full probes added a third more LP solves there.
    """

    def __init__(self):
        self.guess = TIGHTEN_START
        self.failed = False

    def __call__(self, sol: list[ChordSpline], attempt) -> list[ChordSpline]:
        durations = np.array([s.duration for s in sol])

        def scaled(s):
            t = durations.copy()
            t[1] *= s
            return attempt(t)

        s = self.guess
        found = scaled(s)
        tries = 1
        budget = 1 if self.failed else TIGHTEN_TRIES  # after a failed window, one probe only
        while found is None and tries < budget:
            s = 0.5 * (1.0 + s)
            found = scaled(s)
            tries += 1
        self.failed = found is None
        if found is None:
            self.guess = min(0.5 * (1.0 + s), TIGHTEN_START)
            return sol
        while tries < TIGHTEN_TRIES and s - TIGHTEN_STEP >= TIGHTEN_FLOOR:
            more = scaled(s - TIGHTEN_STEP)
            tries += 1
            if more is None:
                break
            found, s = more, s - TIGHTEN_STEP
        self.guess = max(s - TIGHTEN_STEP, TIGHTEN_FLOOR)
        return found


def _tighten_arc(sol: list[ChordSpline], attempt) -> list[ChordSpline]:
    """The tightener for an arc piece in place 1: one duration sets the whole arc's timing, so
    it is bisected between TIGHTEN_FLOOR and 1 of the rung's (ARC_STEPS LPs)."""
    durations = np.array([s.duration for s in sol])
    lo, hi, best = TIGHTEN_FLOOR, 1.0, sol
    for _ in range(ARC_STEPS):
        mid = 0.5 * (lo + hi)
        t = durations.copy()
        t[1] *= mid
        found = attempt(t)
        if found is None:
            lo = mid
        else:
            hi, best = mid, found
    return best


def _duration_step(sol: list[ChordSpline], step, attempt, tries: int) -> list[ChordSpline]:
    """Sequential-LP steps on the window's durations (``step``: WindowLP.step), at most
    ``tries``. Each step is confirmed by the fixed-duration LP and the exact check (``attempt``)
    at the first of STEP_FRACS of its change they accept (the joins are linearised, so a full
    step can miss by more than a piece at its limits can absorb); the steps stop at one no share
    of which is accepted, or that gains less than STEP_GAIN. Never a plan that failed the check,
    never a slower one."""
    best = sol
    for _ in range(tries):
        before = np.array([s.duration for s in best])
        after = step(best)
        found = None
        for frac in STEP_FRACS if after is not None else ():
            found = attempt(before + frac * (after - before))
            if found is not None:
                break
        total = math.inf if found is None else sum(s.duration for s in found)
        if total >= before.sum():
            break
        best = found
        if total > before.sum() * (1.0 - STEP_GAIN):
            break
    return best


def _shortest_alone(sol: list[ChordSpline], t_low: float, attempt) -> list[ChordSpline]:
    """Bisect the duration of a window's only piece between the reference (the jerk-limited
    optimum along the chord, a lower bound) and the feasible one: one tiny LP a step."""
    lo, best = t_low, sol
    for _ in range(ALONE_STEPS):
        mid = 0.5 * (lo + best[0].duration)
        found = attempt(np.array([mid]))
        if found is None:
            lo = mid
        else:
            best = found
    return best


def plan_coupled(program: Program, config: MachineConfig, progress: Progress | None = None,
                 map_runs=None) -> PlanResult:
    """Plan the whole program; every committed piece has passed the exact hull check.

    The machine is at rest after every programmed stop, so each run of pieces between stops
    (``stop_runs``) is planned alone by ``plan_run``, from rest to rest, and the runs are put
    one after the other. ``map_runs(runs, config)``, if given, plans them elsewhere (a process
    pool, a Dask cluster: plan/split.py) and returns their results in order; the trajectory is
    the same bytes either way. ``progress(done_pieces, total_pieces)`` is called once per
    window (once per run with ``map_runs``). Runs of tiny G1 moves whose smooth fit passes its
    check are planned along the fit, each from rest to rest (compress.py); where some of them
    are marked ``compare`` (merged chords would be long there), the stretches they are in are
    also planned without them, and the faster plan of each stretch is kept."""
    t0 = time.perf_counter()
    fits = compress.fitted_runs(program, config.planner)
    runs, lead = _runs(program, config, fits)
    plans = _plan_runs(runs, config, progress, map_runs)
    if any(f.compare for f in fits):
        runs, plans = _faster_per_region(runs, plans, _runs(program, config, [f for f in fits if not f.compare])[0],
                                         config, map_runs)
    stats = CoupledStats(pieces=sum(len(r.pieces) for r in runs), runs=len(runs))
    out: list[TrajectoryPiece] = lead
    for planned, run_stats in plans:
        out += planned
        stats.add(run_stats)
    stats.wall_s = time.perf_counter() - t0
    return PlanResult(Trajectory(out), stats)


def _runs(program: Program, config: MachineConfig, fits: list) -> tuple[list, list]:
    """The runs between rests of the program with the given runs of tiny moves planned along
    their fits (each a run of its own), and the program's leading dwells."""
    fits = list(fits)
    program = compress.with_rests(program, fits)
    pieces = build_pieces(program, config.planner)
    start = np.asarray(pieces[0].a if pieces else program.start, dtype=float)
    spans = stop_runs(pieces)
    exact = exact_runs(program, config, [(pieces[b - 1].marks[-1][1], pieces[b - 1].b) for _, b in spans])
    runs = []
    for (a, b), ex in zip(spans, exact):
        fit = None
        if fits and fits[0].curve.line == pieces[a].marks[0][1] \
                and np.linalg.norm(fits[0].curve.start - pieces[a].a) <= 1e-9:
            fit = fits.pop(0)
        runs.append(Run(pieces[a:b], pieces[a - 1].b if a else start, a, len(pieces), program.file, ex, fit))
    return runs, leading_dwells(program, start.copy())


def _plan_runs(runs: list, config: MachineConfig, progress: Progress | None, map_runs) -> list:
    return map_runs(runs, config) if map_runs is not None else [plan_run(run, config, progress) for run in runs]


def _ends(run) -> tuple:
    """Where a run comes to rest: its last source line and point."""
    last = run.pieces[-1]
    return last.marks[-1][1], last.b.tobytes()


def _key(run) -> tuple:
    """A run's stretch and how it is planned: equal keys, equal plans."""
    return run.start.tobytes(), _ends(run), run.fitted is None


def _faster_per_region(runs: list, plans: list, others: list, config: MachineConfig, map_runs):
    """Each stretch of ``others`` (the program with fewer fitted runs, so fewer rests) covers
    whole runs of ``runs``, from and to the same rests: it is planned (unless it is one of
    ``runs`` already) and the faster of its two plans is kept, stretch by stretch."""
    done = {_key(r): p for r, p in zip(runs, plans)}
    keys = [_key(r) for r in others]
    todo = [r for r, k in zip(others, keys) if k not in done]
    done.update(zip([k for k in keys if k not in done], _plan_runs(todo, config, None, map_runs)))
    ends = [_ends(r) for r in runs]
    cuts = [0]
    for key in keys:
        if key[1] not in ends[cuts[-1]:]:  # not the rests of runs (never seen): keep runs' plan
            return runs, plans
        cuts.append(ends.index(key[1], cuts[-1]) + 1)
    kept_runs, kept_plans = [], []
    for other, key, first, i in zip(others, keys, cuts, cuts[1:]):
        mine = plans[first:i]
        if sum(p.duration for p in done[key][0]) < sum(p.duration for planned, _ in mine for p in planned):
            kept_runs.append(other)
            kept_plans.append(done[key])
        else:
            kept_runs += runs[first:i]
            kept_plans += mine
    return kept_runs, kept_plans


def stop_runs(pieces: list[TubeChord]) -> list[tuple[int, int]]:
    """Index ranges [a, b) of the pieces between programmed stops (each ends at rest)."""
    ends = [k + 1 for k, p in enumerate(pieces) if p.stop_after]
    if pieces and (not ends or ends[-1] != len(pieces)):
        ends.append(len(pieces))
    return list(zip([0] + ends[:-1], ends))


@dataclass(frozen=True)
class Run:
    """Pieces from rest at ``start`` to rest; ``first`` is the index of its first piece in the
    program's ``total`` (for progress), ``file`` the program (for messages), ``exact`` exact
    mode's plan of the same stretch (stretches.py), ``fitted`` the run of tiny moves these
    pieces are, where it is planned along its fit (compress.py)."""

    pieces: list
    start: np.ndarray
    first: int
    total: int
    file: str
    exact: ExactRun
    fitted: compress.Run | None = None


def plan_run(run: Run, config: MachineConfig, progress: Progress | None = None):
    """Plan one run of pieces between stops -> (trajectory pieces, CoupledStats). A fitted run
    is planned along its fit; elsewhere, where exact mode plays the run faster, its plan is
    taken: without planning coupled where it needs at most EXACT_FIRST of the reference's time;
    where it beats the reference, the coupled plan is given up as soon as its time so far plus
    EXACT_FIRST of the reference's for the rest reaches exact mode's; else after planning (both
    keep every guarantee)."""
    hz = _Horizon(run.pieces, config)
    exact = run.exact
    plan, stats = None, CoupledStats(pieces=len(run.pieces))
    if run.fitted is not None:
        plan = compress.plan_fitted(run.fitted, hz.lim, config.planner.exact_spans, exact.stats, run.file,
                                    exact.solved)
        stats.compressed_runs = 1
    else:
        ref = hz.reference_durations(run.pieces, range(len(run.pieces)), 0.0)
        share = EXACT_FIRST[hz.stepped]
        plan = exact.faster_than(share * float(ref.sum()))
    if plan is None:  # (a fitted run always has its plan)
        rival = exact.faster_than(float(ref.sum()))  # solved anyway below, where it could win
        beat = math.inf if rival is None else sum(p.duration for p in rival)
        rest = np.concatenate([np.cumsum(ref[::-1])[::-1], [0.0]])  # the reference from piece k on
        refine = polish.refine_factor(hz.ns, float(ref.sum())) if len(run.pieces) > 1 else 0
        coupled = None
        if refine:  # the polish times the run: the rolling horizon only finds a feasible start
            try:
                start, stats = _rolling_horizon(run, hz, progress, search=False)
                coupled = _polish(run, hz, start, stats, refine)
            except InfeasibleError:  # the unsearched windows cornered themselves: the search may not
                refine = 0
        if coupled is None:  # not polished, or the polish failed: the rolling horizon's own search
            coupled, searched = _rolling_horizon(run, hz, progress, lambda k, spent: spent + share * rest[k] >= beat,
                                                 STEP_LPS_PER_S * (rest[0] - rest))
            if refine:
                searched.add(stats)
            stats = searched
        plan = rival if coupled is None else exact.faster_than(sum(p.duration for p in coupled))
        if plan is None:  # the coupled plan, with the rolling horizon's fallbacks
            stats.nlp_solves += exact.stats.nlp_solves
            return coupled, stats
        if coupled is None and progress is not None:
            progress(run.first + len(run.pieces), run.total)
    elif progress is not None:
        progress(run.first + len(run.pieces), run.total)
    stats.fallbacks = list(exact.stats.fallbacks)
    stats.nlp_solves += exact.stats.nlp_solves
    return plan, stats


def _rolling_horizon(run: Run, hz: _Horizon, progress: Progress | None, give_up=None, budget=None,
                     search: bool = True):
    """The coupled plan of one run -> (trajectory pieces, CoupledStats); (None, CoupledStats)
    once ``give_up(pieces committed, their time)`` says so. Without ``search`` each window takes
    its first feasible rung as it is (a start for the polish, which finds the same optimum from
    it: the OMG-tools pocket at 0.2 mm 5.97595 against 5.97591 s from the searched plan, in a
    quarter of the LPs)."""
    pieces = run.pieces
    spent = 0.0
    stats = CoupledStats(pieces=len(pieces))
    state = State(np.array(run.start, dtype=float), np.zeros(3), np.zeros(3))
    out: list[TrajectoryPiece] = []
    tail: list[ChordSpline] = []
    tighten = _Tightener()
    k = 0
    while k < len(pieces):
        end = hz.window_end(k, len(tail), beyond=hz.stepped)
        ks = range(k, end)
        win = pieces[k:end]
        ns = tuple(hz.ns[k:end])
        if end - k == 1 and not tail:  # a move from stop to stop: room for a full S-curve profile
            ns = (max(ALONE_CONTROL, ns[0]),)
        safe = tail + [rest_to_rest(p, m, hz.lim) for p, m in zip(win[len(tail):], ns[len(tail):])]
        t_safe = np.array([s.duration for s in safe])
        t_ref = np.minimum(hz.reference_durations(win, ks, float(np.linalg.norm(state.v))), t_safe)
        if tail:  # the committed state fixes the first points; only the tail's duration fits them
            t_ref[0] = t_safe[0]
        stops = [False] * len(win)
        chosen = None
        feeds = tuple(feed_can_bind(p, hz.lim) for p in win)
        regions = region_counts(win, ns)
        lp = window_lp(ns, feeds, regions)
        fastest = t_ref.copy()
        fastest[1:2] *= TIGHTEN_FLOOR  # the tightener shortens piece 1 down to this
        busy = tuple(f and p.length > FEED_IDLE * p.feed * t for f, p, t in zip(feeds, win, fastest))
        relaxed = window_lp(ns, busy, regions) if busy != feeds else None
        geo = Geometry(hz.frames[k:end])
        stats.windows += 1

        def attempt(durations):
            args = (win, durations, state, tuple(hz.lim), stops, geo)
            stats.lp_solves += 1
            if relaxed is not None:
                sol = relaxed.solve(*args)
                # A relaxation: infeasible means infeasible with the rows too; where HiGHS gave up
                # instead, the full LP never succeeded either (590 tries on cam5000).
                if sol is None:
                    return None
                if all(_exact_ok(s, p, hz.lim) for s, p in zip(sol, win)):
                    return sol
                stats.lp_solves += 1
            sol = lp.solve(*args)
            return sol if sol is not None and all(_exact_ok(s, p, hz.lim) for s, p in zip(sol, win)) else None

        timed = hz.stepped and len(win) > 1  # the duration step takes the tightener's place
        # more steps while the run's LPs stay within budget for the reference time up to the window's end
        tries = STEP_TRIES if budget is None or stats.lp_solves < budget[end] else 1
        free = not tail and not np.any(state.v) and not np.any(state.a)

        def step(sol):
            stats.lp_solves += 1
            return window_lp(ns, feeds, regions, True).step(win, sol, state, tuple(hz.lim), geo, free, STEP_REACH)

        rungs = [(1 - lam) * t_ref + lam * t_safe for lam in LADDER]
        if timed and len(tail) > 1:  # warm start in place of the reference: the last window's stepped
            warm = t_ref.copy()      # durations for the tail but its last piece (it came to rest there)
            warm[:len(tail) - 1] = t_safe[:len(tail) - 1]
            rungs[0] = warm  # (where it fails, the reference, faster still on the tail, failed too)
        if len(win) == 1 and tail:  # the committed tail alone: its duration is fixed, nothing to solve
            chosen = safe
        for rung in rungs if chosen is None else ():
            chosen = attempt(rung)
            if chosen is None:
                continue
            if len(win) == 1:  # a move between stops: its own duration is all there is
                chosen = _shortest_alone(chosen, float(t_ref[0]), attempt)
            elif search and timed:
                chosen = _duration_step(chosen, step, attempt, tries)
            elif search and isinstance(win[1], ArcPiece):
                chosen = _tighten_arc(chosen, attempt)
            # a capped window's speed is bound by its own stopping distance: nothing to gain
            elif search and not hz.capped(k, end):
                chosen = tighten(chosen, attempt)
            break
        if chosen is None and timed:  # step from the safe durations, feasible by construction
            found = attempt(t_safe)
            better = _duration_step(found or safe, step, attempt, tries) if search else found
            if found is not None or better is not safe:
                chosen = better
        if chosen is None:
            chosen = safe
            if len(tail) < len(win):  # a window of the committed tail alone keeps its checked plan
                stats.fallbacks.append({"line": win[0].marks[0][1],
                                        "reason": "no window solve met the limits; continued the safe plan"})
        head = _committed(chosen[0], state, win[0], hz.lim, run.file)
        _emit(out, head, win[0])
        state = _end_state(head)
        if win[0].stop_after:
            state = State(win[0].b.copy(), np.zeros(3), np.zeros(3))
        tail = list(chosen[1:])
        k += 1
        spent += head.duration + win[0].dwell_after * win[0].stop_after
        if give_up is not None and k < len(pieces) and give_up(k, spent):
            return None, stats
        if progress is not None:
            progress(run.first + k, run.total)
    return out, stats


def _committed(planned: ChordSpline, state: State, piece: TubeChord, lim: Limits, file: str) -> ChordSpline:
    """A window's first piece with its first three points exactly on the committed state. The
    window's own (checked) points differ from these by float rounding only (the LP fixes them
    relative to the state); where that rounding alone breaks the exact check, its own are kept:
    a piece of 0.17 ms has T^3 = 5e-12 s^3, and one ulp of its points moved its jerk by 1e-6 of
    the limit (systems.ngc at 0.2 mm, line 452)."""
    ctrl = planned.ctrl.copy()
    ctrl[:3] = start_points(state, planned.duration, len(ctrl))
    head = ChordSpline(ctrl, planned.duration)
    if _exact_ok(head, piece, lim):
        return head
    if np.allclose(planned.ctrl[:3], ctrl[:3], rtol=0.0, atol=ROUNDING * max(1.0, float(np.abs(ctrl).max()))) \
            and _exact_ok(planned, piece, lim):
        return planned
    line = piece.marks[0][1]
    raise InfeasibleError(f"no trajectory meets the limits and the tolerance at line {line}", SourceSpot(file, line))


def _emit(out: list[TrajectoryPiece], spline: ChordSpline, piece: TubeChord) -> None:
    """Append a checked piece to the trajectory, and the dwell programmed after it."""
    out.append(TrajectoryPiece(spline.ctrl, spline.duration, 3, _line_marks(spline, piece)))
    if piece.stop_after and piece.dwell_after > 0:
        out.append(TrajectoryPiece.dwell(piece.b.copy(), piece.dwell_after, piece.stop_line))


def _polish(run: Run, hz: _Horizon, planned: list[TrajectoryPiece], stats: CoupledStats,
            refine: int) -> list[TrajectoryPiece] | None:
    """The run's plan polished by one NLP (polish.py) where every piece of its proposal,
    stitched to the previous one's end state and brought to rest at the end, passes the exact
    check and the whole is faster; else None."""
    pieces = run.pieces
    plans = []
    for tp, p in zip(planned, pieces):
        plan = ChordSpline(tp.ctrl, tp.duration)
        fine = polish.refined(plan, refine)  # the same curve; an arc piece's regions are per span, so checked
        plans.append(fine if _exact_ok(fine, p, hz.lim) else plan)
    stats.nlp_solves += 1
    proposal = polish.polished(pieces, plans, run.start, hz.lim, hz.frames,
                               tuple(feed_can_bind(p, hz.lim) for p in pieces))
    if proposal is None:
        return None
    state = State(np.array(run.start, dtype=float), np.zeros(3), np.zeros(3))
    out: list[TrajectoryPiece] = []
    for k, (s, p) in enumerate(zip(proposal, pieces)):
        ctrl = s.ctrl.copy()
        ctrl[:3] = start_points(state, s.duration, len(ctrl))
        if k == len(pieces) - 1:  # at rest on the end point (IPOPT holds it to its tolerances only)
            ctrl[-3:] = p.b
        spline = ChordSpline(ctrl, s.duration)
        if not _exact_ok(spline, p, hz.lim):
            return None
        _emit(out, spline, p)
        state = _end_state(spline)
    return out if sum(tp.duration for tp in out) < sum(tp.duration for tp in planned) else None
