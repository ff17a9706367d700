"""Runs of tiny G1 moves planned along one smooth curve fitted to them (issue 16, thesis ch. 2.2).

CAM surfacing code approximates a smooth surface by thousands of 0.05-0.3 mm G1 moves. Planned
as chords, every few moves are a piece of their own with an LP each, and the lookahead of a
window is a few millimetres. Here each run of short moves without a real corner is fitted by
one degree-5 B-spline (spline/fit.py) within FIT_SHARE of its tolerance, the fit is checked
densely against the moves both ways (check_fit), and the run is planned exactly along the fit
(plan/exact.py: one rest-to-rest solve per run, the path kept to rounding). A fit that fails
its check is not used: the run is planned by the chord windows as before. Entry calls:
fitted_runs (find and fit), with_rests (the program the chord planner sees), plan_fitted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gcodetraj.config import PlannerOptions
from gcodetraj.geometry.base import PathMode, Program, Segment, Stop
from gcodetraj.geometry.bezier import restrict_many
from gcodetraj.geometry.spline import Spline
from gcodetraj.numerics import ROUNDING
from gcodetraj.plan.exact import plan_chain
from gcodetraj.plan.exact_path import Chain, Sub
from gcodetraj.spline.bspline import derivative_control_points, nonzero_basis
from gcodetraj.spline.fit import DEGREE, Fit, FitError, fit_curve

SHORT_MOVE = 1.0  # mm: the longest move a run takes (CAM surfacing moves are 0.05-0.3 mm)
MIN_RUN = 24  # fewer moves are left to the chord windows: the rests at a run's ends cost more
# Compress a run only where the chord planner's merged chords would cover fewer moves than this.
# Between two 20 mm lines, 200 moves (heading +-0.03 rad a move): fitted 2.07 s; chords 2.35 s at
# 0.01 mm (3.5 moves a chord), 2.02 s at 0.02 mm (4.9), 1.83 s at 0.2 mm. cam5000 at 0.01: 3.0.
CHORD_MOVES = 4.0
SPLITS = 2  # a run whose fit fails is cut in two this many times at most
MAX_RUN = 1000  # moves fitted at once (the fit is a dense least-squares solve)
FIT_SHARE = 0.8  # share of the tolerance the fit may use, everywhere along the run
FINE = 4  # parts of each constraint interval the fitted curve's derivative bounds are taken on
STEP_SHARE = 0.5  # sample spacing of the check, in shares of the fit's allowance (see check_fit)
MAX_SAMPLES = 1_500_000  # curve samples of one check at most (~0.3 GB of work arrays)
WIGGLE = 4.0  # a piece of the curve whose length bound exceeds this many times its move's is refused
BLEND_SHARE = 0.5  # share of the fit's allowance a rounded vertex may take (see _corner)
MAX_TURN = math.pi / 4  # a sharper turn always ends a run
MOVES_PER_CTRL = (4, 3, 2)  # approximation tries (via-points per control point), then interpolation
ROUNDING_MM = 1e-9  # the fit's ends sit on the run's ends up to rounding
REST_CODE = "rest"  # the Stop with_rests inserts (never written; only the chord planner sees it)


class FittedCurve(Spline):
    """The fitted curve of a run (a non-rational Spline). Exact mode asks for its derivative
    bounds on every constraint interval at once; here they are taken in one vectorised pass,
    each interval cut at the Bezier spans and into FINE equal parts. The hull of a restricted
    Bezier piece shrinks onto the curve's own range as the part narrows, so finer parts give
    tighter bounds, hence a faster plan (cam5000 at 0.01 mm: 26.7 s -> 24.8 s of motion)."""

    def derivative_bounds_over(self, u0, u1) -> np.ndarray:
        u0, u1 = np.asarray(u0, float), np.asarray(u1, float)
        br, count = self._breaks, len(u0)
        cut = np.linspace(0.0, 1.0, FINE + 1)
        a = (u0[:, None] + (u1 - u0)[:, None] * cut[:-1]).ravel()
        b = (u0[:, None] + (u1 - u0)[:, None] * cut[1:]).ravel()
        owner = np.repeat(np.arange(count), FINE)
        j0 = np.clip(np.searchsorted(br, a, side="right") - 1, 0, len(br) - 2)
        j1 = np.maximum(np.clip(np.searchsorted(br, b, side="left") - 1, 0, len(br) - 2), j0)
        spans = j1 - j0 + 1  # each part on every span it touches
        part = np.repeat(np.arange(len(a)), spans)
        j = j0[part] + np.arange(len(part)) - np.repeat(np.cumsum(spans) - spans, spans)
        width = br[j + 1] - br[j]
        t0 = np.clip((a[part] - br[j]) / width, 0.0, 1.0)
        t1 = np.clip((b[part] - br[j]) / width, 0.0, 1.0)
        keep = t1 > t0
        part, j, width, t0, t1 = part[keep], j[keep], width[keep], t0[keep], t1[keep]
        out, slack = np.zeros((count, 3, 3)), np.zeros((count, 3, 3))
        for k in (1, 2, 3):  # equal weights: the hodographs' hulls, as Spline.derivative_bounds
            hod = self._hodographs[k][j][..., :3] / width[:, None, None] ** k
            np.maximum.at(out[:, k - 1], owner[part], np.abs(restrict_many(hod, t0, t1)).max(axis=1))
            scale = np.abs(hod).max(axis=(1, 2))  # rounding of the de Casteljau steps
            np.maximum.at(slack[:, k - 1], owner[part], np.repeat(1e-13 * scale[:, None], 3, axis=1))
        # at() is one-sided at a knot: an end on an interior knot is evaluated on the span to its right
        ends = np.abs(np.stack([np.stack(self._jet(u, 3)[1:], axis=1) for u in (u0, u1)]))
        return np.maximum(out, ends.max(axis=0)) * (1.0 + ROUNDING) + slack


@dataclass
class Run:
    """A run of moves with the fitted curve that stands for them."""

    first: int  # index in program.items of the first move
    last: int  # index of the last move
    moves: list[Segment]  # program.items[first:last + 1]
    curve: FittedCurve  # the fit
    params: np.ndarray  # its via-points' parameters: move i is planned along [params[i], params[i + 1]]
    worst: float  # the check's worst ratio (<= 1)
    compare: bool = False  # merged chords would be long here: the program is also planned without it


def _tangent(seg: Segment) -> np.ndarray:
    d = seg.end - seg.start
    return d / np.linalg.norm(d)


def _corner(prev: Segment, seg: Segment, tol: float) -> bool:
    """A turn the fit cannot round: a blend that uses half of the shorter move on each side
    (quadratic, through the vertex's legs) deviates min(l1, l2) sin(theta / 2) / 4 from the
    vertex; a corner where that exceeds BLEND_SHARE of the fit's allowance, or theta > MAX_TURN."""
    cos = float(np.clip(_tangent(prev) @ _tangent(seg), -1.0, 1.0))
    theta = math.acos(cos)
    if theta > MAX_TURN:
        return True
    return min(prev.length, seg.length) * math.sin(theta / 2) / 4 > BLEND_SHARE * FIT_SHARE * tol


def _joins(prev: Segment, seg: Segment, opts: PlannerOptions) -> bool:
    return (seg.feed == prev.feed and seg.control == prev.control
            and not _corner(prev, seg, opts.tolerance_for(seg)))


def _candidate(item, opts: PlannerOptions) -> bool:
    return (isinstance(item, Segment) and item.kind == "line" and 1e-9 < item.length <= SHORT_MOVE
            and item.control.mode is PathMode.BLEND)


def find_runs(program: Program, opts: PlannerOptions) -> list[tuple[int, int]]:
    """(first, last) item indices of each run: consecutive short G1 moves (G64) with one feed
    and one path control, no item between them (a dwell, stop, M-code or rapid ends a run),
    no corner (_corner), at least MIN_RUN and at most MAX_RUN moves."""
    runs: list[tuple[int, int]] = []
    first = None
    items = program.items

    def close(last: int):
        if first is not None and last - first + 1 >= MIN_RUN:
            runs.append((first, last))

    for i, item in enumerate(items):
        if not _candidate(item, opts):
            close(i - 1)
            first = None
            continue
        if first is not None and (i - first >= MAX_RUN or not _joins(items[i - 1], item, opts)):
            close(i - 1)
            first = None
        if first is None:
            first = i
    close(len(items) - 1)
    return runs


def _speed_bounds(fit: Fit) -> np.ndarray:
    """Upper bounds of |dC/du| over each via-point interval [u_i, u_i+1] of the fit: the
    largest first-derivative control point acting on the spans it touches (convex hull)."""
    p, knots, u = DEGREE, np.asarray(fit.knots, float), fit.params
    n = len(fit.ctrl)
    q = np.linalg.norm(derivative_control_points(fit.ctrl, knots, p, 1), axis=1)  # n - 1 points
    spans = np.arange(p, n)  # span k = [t_k, t_k+1) is acted on by derivative points k - p .. k - 1
    per_span = np.array([q[k - p:k].max() for k in spans])
    k0 = np.clip(np.searchsorted(knots, u[:-1], side="right") - 1, p, n - 1) - p
    k1 = np.clip(np.searchsorted(knots, u[1:], side="left") - 1, p, n - 1) - p
    k1 = np.maximum(k0, k1)
    out = per_span[k0]
    for d in range(1, int((k1 - k0).max(initial=0)) + 1):
        out = np.maximum(out, per_span[np.minimum(k0 + d, k1)])
    return out


def _to_segment(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    d = b - a
    t = np.clip(np.einsum("ij,ij->i", points - a, d) / np.einsum("ij,ij->i", d, d), 0.0, 1.0)
    return np.linalg.norm(points - a - t[:, None] * d, axis=1)


def check_fit(fit: Fit, starts: np.ndarray, ends: np.ndarray, allowance: float) -> float:
    """The fit's worst distance from the moves (starts[i] -> ends[i]) over ``allowance``; inf
    where a move is not covered. At most 1 means, for the whole curve, not only samples:

    - every point of the curve between via-points i and i + 1 (move i's piece) is within the
      allowance of move i - 1, i or i + 1;
    - every point of move i is within the allowance of the curve's pieces i - 1 .. i + 1, which
      pass it in order: a stretch of them stays within the allowance of move i's line and its
      projection on that line runs from before the move's start to past its end, so by the
      intermediate value theorem each point of the move has a curve point right beside it.

    The windows of neighbouring pieces make the matching monotone, move by move. The curve is
    sampled at most ``STEP_SHARE * allowance`` apart (the speed bound of each piece), and
    between samples it moves at most half of that from the nearer one: that half is added to
    every sampled distance, so the bounds hold between the samples too. A curve whose length
    bound beside a move exceeds WIGGLE times the move's, or that needs more than MAX_SAMPLES
    samples, is refused without sampling (refusing is always safe).
    """
    m = len(starts)
    u = np.asarray(fit.params, float)
    step = STEP_SHARE * allowance
    reach = _speed_bounds(fit) * np.diff(u)  # bounds the length of each move's piece of the curve
    if np.any(reach > WIGGLE * (np.linalg.norm(ends - starts, axis=1) + allowance)):
        return math.inf  # a curve that long beside its move swings about: refused unsampled
    count = np.ceil(reach / step).astype(np.int64) + 1
    if count.sum() > MAX_SAMPLES:  # memory: a long run at a tiny tolerance is left to the chord windows
        return math.inf
    piece = np.repeat(np.arange(m), count)
    first = np.cumsum(count) - count
    frac = (np.arange(len(piece)) - first[piece]) / (count[piece] - 1)
    first_basis, basis = nonzero_basis(fit.knots, DEGREE, u[piece] + frac * (u[piece + 1] - u[piece]))
    pts = np.einsum("ij,ijk->ik", basis, fit.ctrl[first_basis[:, None] + np.arange(DEGREE + 1)])
    margin = step / 2
    near = np.full(len(pts), np.inf)
    for shift in (-1, 0, 1):
        j = np.clip(piece + shift, 0, m - 1)
        near = np.minimum(near, _to_segment(pts, starts[j], ends[j]))
    worst = (float(near.max()) + margin) / allowance
    # moves -> curve, in order: samples of pieces i - 1 .. i + 1 form one window per move
    lo = first[np.maximum(np.arange(m) - 1, 0)]
    hi = (first + count)[np.minimum(np.arange(m) + 1, m - 1)]
    size = hi - lo
    move = np.repeat(np.arange(m), size)
    idx = lo[move] + np.arange(len(move)) - np.repeat(np.cumsum(size) - size, size)
    d = ends - starts
    length = np.linalg.norm(d, axis=1)
    d = d / length[:, None]
    rel = pts[idx] - starts[move]
    along = np.einsum("ij,ij->i", rel, d[move])
    lateral = np.linalg.norm(rel - along[:, None] * d[move], axis=1)
    good = lateral + margin <= allowance
    opens = np.r_[True, move[1:] != move[:-1]] | ~good | np.r_[True, ~good[:-1]]
    stretch = np.cumsum(opens) - 1
    k = np.arange(len(move))
    before = np.full(stretch[-1] + 1, len(move))
    past = np.full(stretch[-1] + 1, -1)
    ahead = good & (along <= ROUNDING_MM)  # the fit starts and ends on the via-points, to rounding
    np.minimum.at(before, stretch[ahead], k[ahead])
    beyond = good & (along >= length[move] - ROUNDING_MM)
    np.maximum.at(past, stretch[beyond], k[beyond])
    covered = np.zeros(m, bool)
    np.logical_or.at(covered, move[opens], (before <= past))
    return worst if covered.all() else math.inf


def fit_run(moves: list[Segment], tol: float) -> tuple[FittedCurve, np.ndarray, float] | None:
    """The fitted curve of a run, its via-points' parameters and the check's ratio, or None if
    no fit passes: least squares with one control point per MOVES_PER_CTRL via-points (chord
    parameters: the residuals are then across the path), then interpolation."""
    via = np.vstack([moves[0].start] + [s.end for s in moves])
    starts, ends = via[:-1], via[1:]
    allowance = FIT_SHARE * tol
    tries = [("approximate", len(via) // k) for k in MOVES_PER_CTRL] + [("interpolate", None)]
    for method, n_ctrl in tries:
        if n_ctrl is not None and not DEGREE + 1 <= n_ctrl <= len(via) - 1:
            continue
        try:
            fit = fit_curve(via, method, n_ctrl, params="chord")
        except FitError:
            continue
        worst = check_fit(fit, starts, ends, allowance)
        if worst <= 1.0:
            first = moves[0]
            return FittedCurve(fit.ctrl, DEGREE, first.line, first.feed, first.control, fit.knots), fit.params, worst
    return None


def _sharpest(moves: list[Segment]) -> int:
    """Index of the move after the vertex that is hardest to round (see _corner)."""
    d = np.array([_tangent(m) for m in moves])
    lengths = np.array([m.length for m in moves])
    half = np.sqrt(np.clip((1.0 - np.einsum("ij,ij->i", d[1:], d[:-1])) / 2.0, 0.0, 1.0))  # sin(theta / 2)
    return int(np.argmax(np.minimum(lengths[1:], lengths[:-1]) * half)) + 1


def chord_moves(moves: list[Segment], tol: float) -> float:
    """About how many of the moves one merged chord of the chord planner covers (pieces.py:
    vertices within tol / 2 of the chord): a chord of length c on a curve of mean curvature
    k = turning / length has the sagitta c^2 k / 8, so c = sqrt(4 tol / k)."""
    d = np.array([_tangent(m) for m in moves])
    turning = float(np.arccos(np.clip(np.einsum("ij,ij->i", d[1:], d[:-1]), -1.0, 1.0)).sum())
    length = sum(m.length for m in moves)
    if turning <= 0.0:
        return math.inf
    return math.sqrt(4.0 * tol * length / turning) / (length / len(moves))


def fitted_runs(program: Program, opts: PlannerOptions) -> list[Run]:
    """Every run find_runs finds whose fit passes check_fit, in program order. Where the chord
    planner's merged chords would cover fewer than CHORD_MOVES moves each (chord_moves), its
    windows see a few millimetres and every chord costs an LP: the fit is planned. Where they are
    longer they run near the feed, and the rests at a run's ends may cost more than the fit gains:
    such a run is marked ``compare`` (plan_coupled plans the program with and without those runs
    and keeps the faster). A run whose fit fails is cut at its sharpest vertex and each part of at
    least MIN_RUN moves tried again, SPLITS times at most; what still fails is left to the chord
    windows."""
    out = []
    todo = [(first, last, 0) for first, last in reversed(find_runs(program, opts))]
    while todo:
        first, last, depth = todo.pop()
        moves = program.items[first:last + 1]
        tol = opts.tolerance_for(moves[0])
        compare = chord_moves(moves, tol) >= CHORD_MOVES
        found = fit_run(moves, tol)
        if found is not None:
            out.append(Run(first, last, moves, *found, compare=compare))
        elif depth < SPLITS:
            cut = first + _sharpest(moves)
            todo += [(a, b, depth + 1) for a, b in ((cut, last), (first, cut - 1)) if b - a + 1 >= MIN_RUN]
    return out


def with_rests(program: Program, runs: list[Run]) -> Program:
    """The program with a rest before and after each run: the chord planner then plans the
    stretches between runs, and each run is a stretch of its own (plan_fitted)."""
    if not runs:
        return program
    items = list(program.items)
    for run in reversed(runs):
        items.insert(run.last + 1, Stop(items[run.last].line, REST_CODE))
        if run.first > 0:
            items.insert(run.first, Stop(items[run.first - 1].line, REST_CODE))
    return Program(program.file, program.start, items, program.notes, program.messages)


def plan_fitted(run: Run, limits, spans, stats, file: str, solved: dict) -> list:
    """The run from rest to rest along its fit: exact mode's plan of the fitted curve, each
    row labelled with the move whose stretch of the curve, [params[i], params[i + 1]], it is on."""
    plan = plan_chain(Chain([Sub(run.curve, 0.0, 1.0)], stop_line=run.moves[-1].line), limits, "hull", spans,
                      stats, file, solved)
    plan[0].line_marks = plan[0].marks_at(run.params[:-1], [m.line for m in run.moves])
    return plan
