"""Independent check of a setpoint table against the program and the machine limits.

It reads only the table's numbers and the programmed geometry (never the planner's
splines), so a planner bug cannot hide itself. Bounds and why they hold:

- Rounding: every number is a float64 (the CSV is lossless), so a position is exact to about
  e_p = 8 ulp of the largest coordinate. A k-th difference over the period h amplifies that
  to q_k = 2^k e_p / h^k; q_k is the only slack anywhere in the limit and consistency checks.
- Limits from positions (k-th divided differences, actual row times): k! p[t_i..t_i+k] is a
  weighted mean of the k-th derivative over [t_i, t_i+k] (mean value theorem; Peano kernel
  for a piecewise-continuous jerk). |1st| <= vmax is therefore rigorous; the 2nd and 3rd are
  necessary conditions for amax and jmax. The columns v, a, j are also held to the limits,
  and the path speed to the segment's feed F (rapids have none).
- Consistency, from Taylor's theorem with |a| <= amax and |j| <= jmax, gaps h1, h2, H = h1 + h2:
  |(p_i+1 - p_i-1)/H - v_i| <= min(amax (h1^2 + h2^2) / 2H, amax |h2^2 - h1^2| / 2H + jmax (h1^3 + h2^3) / 6H)
  |(v_i+1 - v_i-1)/H - a_i| <= jmax (h1^2 + h2^2) / 2H.
  Jerk: a(t+h) - a(t) is the mean of j over the period times h. The jerk of a B-spline switches
  at every knot, and with knot spans shorter than h (short segments) it can switch several times
  in one period, so h [min j, max j] of the two rows is not a bound; what holds without
  assuming the knot spacing is |a_i+1 - a_i| <= jmax h. That is what is checked; the distance
  from the two-row interval is reported as information.
- Contour: each row is within the tolerance of the nearest of the segments near its source
  line (its own, and two before and after in program order, where a blend may sit) + 1e-9 mm.
- Coverage: via-points of every segment, spaced about one tolerance apart (at most VIA_CAP
  a segment), each within tol + |amax| h^2 / 8 of the polyline through the rows (the chord of
  a curve with |a_k| <= amax_k deviates at most that) + 1e-9 mm; the matched rows must not run
  backwards along the polyline by more than 2 (tol + chord) + 2 via spacings + one row step
  (where the path is near itself for that long, e.g. at a stop, the nearest row is ambiguous).
- Rest: first and last rows have |v|, |a| <= 1e-9 and sit within 1e-6 mm of the program's
  start point and its last programmed point.
- Period: t_0 = 0, t_i+1 - t_i = h (to 4 ulp of the largest t), the last step in (0, h].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from gcodetraj.emit.sample import Table, TableFormatError
from gcodetraj.errors import SourceSpot
from gcodetraj.geometry.base import Program

EPS = np.finfo(float).eps
POSITION_ULPS = 8
REST_LIMIT = 1e-9  # mm/s, mm/s^2
END_LIMIT = 1e-6  # mm
CONTOUR_SLACK = 1e-9  # mm
VIA_CAP = 128  # via-points per segment at most
NEIGHBOURS = 2  # segments on each side of a row's own that a blend may sit near
PAIR_CHUNK = 1 << 21  # (via, polyline edge) pairs evaluated at once


@dataclass(frozen=True)
class Check:
    name: str
    ok: bool
    worst_ratio: float  # measured / allowed; <= 1 passes (up to the stated slack)
    where: str
    detail: dict = field(default_factory=dict)


@dataclass(frozen=True)
class VerifyResult:
    checks: list[Check]

    @property
    def ok(self) -> bool:
        return all(c.ok for c in self.checks)

    def summary(self) -> str:
        failed = [c.name for c in self.checks if not c.ok]
        head = (f"verify: OK, {len(self.checks)} checks passed" if not failed
                else f"verify: FAILED {len(failed)} of {len(self.checks)} checks: {', '.join(failed)}")
        width = max(len(c.name) for c in self.checks)
        lines = [head]
        for c in self.checks:
            extra = ", ".join(f"{k}={_short(v)}" for k, v in c.detail.items())
            lines.append(f"  {'ok  ' if c.ok else 'FAIL'} {c.name:<{width}}  worst {format_ratio(c.worst_ratio)}"
                         f" at {c.where}" + (f"  ({extra})" if extra else ""))
        return "\n".join(lines)


def format_ratio(r: float) -> str:
    """Four significant digits, or as many more as it takes to show a ratio below 1 as below it."""
    for digits in range(4, 13):
        text = f"{r:.{digits}g}"
        if r >= 1.0 or float(text) < 1.0:
            return text
    return repr(r)


def _short(v) -> str:
    if isinstance(v, list):
        return "[" + ", ".join(map(_short, v)) + "]"
    return f"{v:.6g}" if isinstance(v, float) else str(v)


class _Data:
    """The table and program in the arrays every check needs."""

    def __init__(self, table: Table, program: Program, limits, tolerance):
        try:
            self.h = float(table.meta["period_s"])
        except (KeyError, TypeError, ValueError):
            raise TableFormatError("the table does not state its period (period_s)",
                                   SourceSpot(str(table.meta.get("source", "table")))) from None
        self.t, self.p, self.v, self.a, self.j, self.line = table.t, table.p, table.v, table.a, table.j, table.line
        self.n = len(table)
        self.vmax, self.amax, self.jmax = (np.asarray(getattr(limits, k), dtype=float) for k in ("vmax", "amax", "jmax"))
        self.program = program
        self.segs = program.segments
        self.seg_line = np.array([s.line for s in self.segs], dtype=np.int64)
        # loops and subroutines run lines again: rows then find their segments in order
        self.in_line_order = not np.any(np.diff(self.seg_line) < 0)
        self.seg_tol = np.array([float(tolerance(s)) for s in self.segs])
        if not np.all(np.isfinite(self.seg_tol) & (self.seg_tol > 0)):
            raise ValueError("every segment needs a finite tolerance > 0")
        self.seg_feed = np.array([float(s.feed) for s in self.segs])
        self.e_p = POSITION_ULPS * EPS * (float(np.max(np.abs(self.p))) if self.n else 0.0)

    def q(self, k: int) -> float:
        """Rounding allowance of a k-th order quantity (see the module notes)."""
        return 2**k * self.e_p / self.h**k

    def where(self, row: int) -> str:
        return f"t={self.t[row]:.6f} s, row {row}, line {self.line[row]}"

    def check(self, name: str, ratio, ok, rows=None, detail=None) -> Check:
        """Worst of per-item ratios (items x axes allowed); ``rows`` maps items to table rows."""
        ok = np.asarray(ok, dtype=bool)
        if ok.size == 0:
            return Check(name, True, 0.0, "-", detail or {})
        ratio = np.asarray(ratio, dtype=float).reshape(len(ok), -1).max(axis=1)
        ok = ok.reshape(len(ok), -1).all(axis=1)
        i = int(np.argmax(ratio)) if ok.all() else int(np.flatnonzero(~ok)[np.argmax(ratio[~ok])])
        row = i if rows is None else int(rows[i])
        where = self.where(row) if 0 <= row < self.n else "-"
        return Check(name, bool(ok.all()), float(np.max(ratio)), where, detail or {})


def verify_table(table: Table, program: Program, limits, tolerance) -> VerifyResult:
    """Check ``table`` against ``program``; ``limits`` has per-axis vmax, amax, jmax (3,),
    ``tolerance(segment)`` gives each segment's path tolerance in mm."""
    d = _Data(table, program, limits, tolerance)
    if d.n < 2:
        return VerifyResult([Check("rows", False, math.inf, "-", {"rows": d.n})])
    finite = np.all(np.isfinite(np.column_stack([d.t, d.p, d.v, d.a, d.j])), axis=1)
    if not finite.all():
        return VerifyResult([d.check("finite", (~finite).astype(float), finite)])
    with np.errstate(divide="ignore", invalid="ignore"):  # a repeated time fails "period"
        return VerifyResult([_period(d), _rest(d), *_limits(d), _feed(d), *_consistency(d), *_geometry(d)])


def _period(d: _Data) -> Check:
    dt = np.diff(d.t)
    slack = 4 * EPS * float(np.max(np.abs(d.t)))
    err = np.abs(dt - d.h)
    err[-1] = max(0.0, dt[-1] - d.h) if dt[-1] > 0 else d.h  # the last step may be short
    err[0] = max(err[0], abs(d.t[0]))
    return d.check("period", err / d.h, err <= slack, detail={"period_s": d.h})


def _rest(d: _Data) -> Check:
    start = np.asarray(d.program.start, dtype=float)
    end = d.segs[-1].end if d.segs else start
    ratios, oks = [], []
    for row, target in ((0, start), (d.n - 1, np.asarray(end, dtype=float))):
        moving = max(np.max(np.abs(d.v[row])), np.max(np.abs(d.a[row]))) / REST_LIMIT
        off = float(np.linalg.norm(d.p[row] - target)) / END_LIMIT
        ratios.append(max(moving, off))
        oks.append(moving <= 1 and off <= 1)
    return d.check("rest", ratios, oks, rows=[0, d.n - 1],
                   detail={"start_offset_mm": float(np.linalg.norm(d.p[0] - start)),
                           "end_offset_mm": float(np.linalg.norm(d.p[-1] - end))})


def _divided(t: np.ndarray, f: np.ndarray, err: np.ndarray, k: int):
    """k! f[t_i .. t_i+k] for every i, and a bound on its rounding error given err on f."""
    for m in range(1, k + 1):
        gap = (t[m:] - t[:-m])[:, None]
        f = m * (f[1:] - f[:-1]) / gap
        err = m * (err[1:] + err[:-1]) / gap
    return f, err[:, 0]


def _limits(d: _Data) -> list[Check]:
    out = []
    base = np.full((d.n, 1), d.e_p)
    for k, (name, lim) in enumerate((("velocity", d.vmax), ("acceleration", d.amax), ("jerk", d.jmax)), 1):
        diff, err = _divided(d.t, d.p, base, k)
        out.append(d.check(f"{name}-from-positions", np.abs(diff) / lim,
                           np.abs(diff) <= lim + err[:, None], detail={"limit": lim.tolist()}))
    for k, (col, name, lim) in enumerate(((d.v, "v", d.vmax), (d.a, "a", d.amax), (d.j, "j", d.jmax)), 1):
        out.append(d.check(f"{name}-column", np.abs(col) / lim, np.abs(col) <= lim + d.q(k),
                           detail={"limit": lim.tolist()}))
    return out


def _row_segments(d: _Data) -> tuple[np.ndarray, np.ndarray]:
    """(row, segment) pairs: each row with the segments of its line and NEIGHBOURS either side."""
    if d.in_line_order:
        lo = np.searchsorted(d.seg_line, d.line, side="left")  # first segment at or after the line
        hi = np.searchsorted(d.seg_line, d.line, side="right") - 1  # last segment at or before it
    else:
        lo, hi = _walk_lines(d.seg_line, d.line)
    last = len(d.segs) - 1
    w0 = np.clip(np.minimum(lo, hi) - NEIGHBOURS, 0, last)
    w1 = np.clip(np.maximum(lo, hi) + NEIGHBOURS, 0, last)
    counts = w1 - w0 + 1
    rows = np.repeat(np.arange(d.n), counts)
    offsets = np.arange(len(rows)) - np.repeat(np.cumsum(counts) - counts, counts)
    return rows, w0[rows] + offsets


def _walk_lines(seg_line: np.ndarray, row_line: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For lines that repeat (loops, subroutines): the rows run through the segments in
    program order, so each run of rows on one line takes the next group of consecutive
    segments of that line at or after the previous group (a line without segments, such as
    a dwell, takes the gap after it). Returns lo, hi per row as in line order."""
    starts = np.flatnonzero(np.r_[True, np.diff(row_line) != 0])
    lo_run, hi_run = np.empty(len(starts), np.int64), np.empty(len(starts), np.int64)
    pos, n = 0, len(seg_line)
    for k, line in enumerate(row_line[starts]):
        ahead = np.flatnonzero(seg_line[pos:] == line)
        if len(ahead) == 0:  # no segment of this line ahead: between the last group and the next
            lo_run[k], hi_run[k] = min(pos + 1, n - 1), pos
            continue
        j = pos + int(ahead[0])
        end = j
        while end + 1 < n and seg_line[end + 1] == line:
            end += 1
        lo_run[k], hi_run[k] = j, end
        pos = end
    counts = np.diff(np.r_[starts, len(row_line)])
    return np.repeat(lo_run, counts), np.repeat(hi_run, counts)


def _feed(d: _Data) -> Check:
    if not d.segs:
        return d.check("feed", np.zeros(0), np.zeros(0, bool))
    lines, which = np.unique(d.seg_line, return_inverse=True)
    cap = np.full(len(lines), -np.inf)
    np.maximum.at(cap, which, d.seg_feed)  # the fastest of a line's segments, wherever they are
    k = np.clip(np.searchsorted(lines, d.line), 0, len(lines) - 1)
    feed = np.where(lines[k] == d.line, cap[k], np.inf)
    rows = np.flatnonzero(np.isfinite(feed))
    speed = np.linalg.norm(d.v[rows], axis=1)
    return d.check("feed", speed / feed[rows], speed <= feed[rows] + d.q(1), rows=rows)


def _consistency(d: _Data) -> list[Check]:
    h1, h2 = np.diff(d.t)[:-1, None], np.diff(d.t)[1:, None]
    span = h1 + h2
    rows = np.arange(1, d.n - 1)
    v_err = np.abs((d.p[2:] - d.p[:-2]) / span - d.v[1:-1])
    v_bound = np.minimum(d.amax * (h1**2 + h2**2) / (2 * span),
                         d.amax * np.abs(h2**2 - h1**2) / (2 * span) + d.jmax * (h1**3 + h2**3) / (6 * span))
    v_bound = v_bound + 2 * d.e_p / span + d.q(1)
    a_err = np.abs((d.v[2:] - d.v[:-2]) / span - d.a[1:-1])
    a_bound = d.jmax * (h1**2 + h2**2) / (2 * span) + 2 * d.q(1) / span + d.q(2)
    dt = np.diff(d.t)[:, None]
    step = np.abs(np.diff(d.a, axis=0))
    j_bound = d.jmax * dt + 2 * d.q(2)
    lo, hi = np.minimum(d.j[:-1], d.j[1:]), np.maximum(d.j[:-1], d.j[1:])
    mean_j = np.diff(d.a, axis=0) / dt
    outside = np.maximum(lo - mean_j, mean_j - hi).clip(min=0) / d.jmax
    return [
        d.check("v-consistency", v_err / v_bound, v_err <= v_bound, rows=rows),
        d.check("a-consistency", a_err / a_bound, a_err <= a_bound, rows=rows),
        d.check("j-consistency", step / j_bound, step <= j_bound,
                detail={"two_row_interval_excess_of_jmax": float(outside.max(initial=0.0))}),
    ]


def _geometry(d: _Data) -> list[Check]:
    if not d.segs:
        off = np.linalg.norm(d.p - np.asarray(d.program.start, dtype=float), axis=1)
        return [d.check("contour", off / END_LIMIT, off <= END_LIMIT, detail={"max_error_mm": float(off.max())})]
    rows, segs = _row_segments(d)
    order = np.argsort(segs, kind="stable")
    bounds = np.searchsorted(segs[order], np.arange(len(d.segs) + 1))
    dist = np.empty(len(rows))
    for s in np.flatnonzero(np.diff(bounds)):
        sel = order[bounds[s]:bounds[s + 1]]
        dist[sel] = d.segs[s].distance(d.p[rows[sel]])
    return [_contour(d, rows, segs, dist), *_coverage(d, rows[order], bounds)]


def _contour(d: _Data, rows, segs, dist) -> Check:
    """Each row must lie within the tolerance of one of its candidate segments.

    A blend at a G0 -> G1 corner may sit in the rapid's wider band while nearer the feed move,
    so every candidate is judged with its own tolerance and the best ratio counts.
    """
    starts = np.flatnonzero(np.r_[True, rows[1:] != rows[:-1]])
    each = dist / d.seg_tol[segs]
    ratio = np.minimum.reduceat(each, starts)
    excess = np.minimum.reduceat(dist - d.seg_tol[segs], starts)
    # The worst row's own figures: its error against the block that judged it (which may not be
    # the block of the largest error in mm, e.g. a blend in a rapid's wider band).
    worst = int(np.argmax(ratio))
    group = slice(starts[worst], starts[worst + 1] if worst + 1 < len(starts) else len(each))
    judge = group.start + int(np.argmin(each[group]))
    return d.check("contour", ratio, excess <= CONTOUR_SLACK,
                   detail={"max_error_mm": float(np.minimum.reduceat(dist, starts).max()),
                           "worst_error_mm": float(dist[judge]), "worst_tolerance_mm": float(d.seg_tol[segs[judge]]),
                           "worst_line": int(d.seg_line[segs[judge]])})


def _via_points(d: _Data):
    """About one tolerance apart, at most VIA_CAP a segment: points, segment, share of the segment, spacing."""
    lengths = np.array([s.length for s in d.segs])
    n_via = np.clip(np.ceil(lengths / d.seg_tol).astype(np.int64) + 1, 2, VIA_CAP)
    vias = np.concatenate([s.via_points(int(k)) for s, k in zip(d.segs, n_via)])
    seg_of = np.repeat(np.arange(len(d.segs)), n_via)
    frac = (np.arange(len(vias)) - np.repeat(np.cumsum(n_via) - n_via, n_via)) / (n_via - 1)[seg_of]
    return vias, seg_of, frac, lengths / (n_via - 1)


def _coverage(d: _Data, rows_by_seg, bounds) -> list[Check]:
    chord = float(np.linalg.norm(d.amax)) * d.h**2 / 8
    rho = d.seg_tol + chord + CONTOUR_SLACK
    vias, seg_of, frac, spacing = _via_points(d)
    edges = _Edges(d)
    at = edges.along
    # Every row whose window holds the segment: always enough, maybe many.
    has = bounds[1:] > bounds[:-1]
    win0 = np.where(has, rows_by_seg[np.minimum(bounds[:-1], len(rows_by_seg) - 1)], 0)
    win1 = np.where(has, rows_by_seg[np.maximum(bounds[1:] - 1, 0)], -1)
    # Segments shorter than a servo step may own no row at all: search between the rows of
    # the nearest segments before and after them that do.
    idx = np.arange(len(has))
    before = np.maximum.accumulate(np.where(has, idx, -1))
    after = np.minimum.accumulate(np.where(has, idx, len(has))[::-1])[::-1]
    win0 = np.where(has, win0, np.where(before >= 0, win0[np.maximum(before, 0)], 0))
    win1 = np.where(has, win1, np.where(after < len(has), win1[np.minimum(after, len(has) - 1)], d.n - 1))
    # A via's share of its segment, mapped onto the polyline of the segment's own rows, says
    # where to look first; vias not covered there are looked for in the whole window.
    first = np.searchsorted(d.line, d.seg_line, side="left")
    last = np.searchsorted(d.line, d.seg_line, side="right") - 1
    own = (first <= last) & bool(np.all(np.diff(d.line) >= 0))
    r0, r1 = np.where(own, first, win0), np.where(own, last, win1)
    lam0 = (at[np.clip(r0 - 1, 0, d.n - 1)] + at[np.clip(r0, 0, d.n - 1)]) / 2
    lam1 = (at[np.clip(r1, 0, d.n - 1)] + at[np.clip(r1 + 1, 0, d.n - 1)]) / 2
    lam0, lam1 = _share_of_line(d, own, lam0, lam1)
    lam = lam0[seg_of] + frac * (lam1 - lam0)[seg_of]
    scale = (np.abs(lam1 - lam0) + 2 * rho + spacing)[seg_of]
    rho_v, line_v = rho[seg_of], d.seg_line[seg_of]
    holder = np.searchsorted(at, lam, side="right") - 2  # the edge before the one holding lam
    dist, match = edges.nearest(vias, holder, np.full(len(vias), 3), lam, scale, rho_v, line_v)
    retry = np.flatnonzero(dist > rho_v)
    if len(retry):
        s = seg_of[retry]
        again, where = edges.nearest(vias[retry], win0[s] - 1, win1[s] - win0[s] + 2, lam[retry], scale[retry],
                                     rho_v[retry], line_v[retry])
        better = again < dist[retry]
        dist[retry[better]], match[retry[better]] = again[better], where[better]
    ratio = dist / rho_v
    covered = ratio <= 1
    cover = d.check("coverage", ratio, covered, rows=np.maximum(match, 0),
                    detail={"via_points": len(vias), "chord_allowance_mm": chord,
                            "uncovered": int((~covered).sum())})
    m = match[covered]
    ahead = np.maximum.accumulate(m) if len(m) else m
    back = at[ahead] - at[m]
    # A via-point of a wide band (a rapid's) may match far ahead; the backtrack it leaves is
    # judged with the wider of the two bands involved.
    reach = (2 * rho + 2 * spacing)[seg_of[covered]]
    idx = np.arange(len(m))
    leader = np.maximum.accumulate(np.where(m == ahead, idx, 0)) if len(m) else idx
    allow = np.maximum(reach, reach[leader]) + edges.longest
    order = d.check("order", back / allow, back <= allow, rows=m,
                    detail={"max_backtrack_mm": float(back.max(initial=0.0))})
    return [cover, order]


def _share_of_line(d: _Data, own, lam0, lam1):
    """Where the line's rows lie along the table's path, split among the line's segments by
    their lengths: a line of several segments (a canned cycle's pecks retrace one path)
    gives each segment its own stretch, in program order."""
    lengths = np.array([s.length for s in d.segs])
    group = np.r_[0, np.cumsum(d.seg_line[1:] != d.seg_line[:-1])]  # runs of one line
    total = np.bincount(group, weights=lengths)
    count = np.bincount(group)
    before = np.cumsum(lengths) - lengths
    first = np.r_[0, np.flatnonzero(np.diff(group)) + 1]
    before -= before[first][group]
    rank = np.arange(len(lengths)) - first[group]
    flat = total[group] <= 0.0
    c0 = np.where(flat, rank / count[group], before / np.where(flat, 1.0, total[group]))
    c1 = np.where(flat, (rank + 1) / count[group],
                  (before + lengths) / np.where(flat, 1.0, total[group]))
    split = own & (count[group] > 1)
    span = lam1 - lam0
    return np.where(split, lam0 + c0 * span, lam0), np.where(split, lam0 + c1 * span, lam1)


class _Edges:
    """The polyline through the table's positions: edge e joins rows e and e + 1."""

    def __init__(self, d: _Data):
        self.start = d.p[:-1]
        self.delta = np.diff(d.p, axis=0)
        self.den = np.einsum("ij,ij->i", self.delta, self.delta)
        step = np.sqrt(self.den)
        self.along = np.concatenate([[0.0], np.cumsum(step)])  # polyline length at each row
        self.middle = (self.along[:-1] + self.along[1:]) / 2
        self.longest = float(step.max())
        self.line0, self.line1 = d.line[:-1], d.line[1:]

    def nearest(self, vias, lo, count, lam, scale, rho, line) -> tuple[np.ndarray, np.ndarray]:
        """Distance from each via to edges lo .. lo + count - 1 (clipped), and the edge it matches.

        The match is an edge within rho if there is one, on the via's own line if possible,
        and then the one nearest the via's expected place ``lam`` along the polyline.
        """
        last = len(self.den) - 1
        hi = np.minimum(lo + count - 1, last)
        lo = np.maximum(lo, 0)
        count = np.maximum(hi - lo + 1, 0)
        dist = np.full(len(vias), np.inf)
        match = np.full(len(vias), -1)
        todo = np.flatnonzero(count)
        todo = todo[np.argsort(count[todo], kind="stable")]  # similar widths share a padded block
        begin = 0
        while begin < len(todo):
            # counts grow along todo: size the block by the widest via it could reach
            widest = int(count[todo[min(begin + PAIR_CHUNK // int(count[todo[begin]]), len(todo)) - 1]])
            ids = todo[begin:begin + max(PAIR_CHUNK // widest, 1)]
            width = int(count[ids[-1]])
            e = lo[ids, None] + np.arange(width)
            valid = e <= hi[ids, None]
            e = np.minimum(e, last)
            w = vias[ids, None, :] - self.start[e]
            de, den = self.delta[e], self.den[e]
            par = np.einsum("mkj,mkj->mk", w, de)
            par = np.clip(np.divide(par, den, out=np.zeros(e.shape), where=den > 0), 0, 1)
            w -= par[..., None] * de
            dd = np.sqrt(np.einsum("mkj,mkj->mk", w, w))
            dd[~valid] = np.inf
            mine = line[ids, None]
            key = (4.0 * (dd > rho[ids, None]) + 2.0 * ((self.line0[e] != mine) & (self.line1[e] != mine))
                   + np.minimum(np.abs(self.middle[e] - lam[ids, None]) / scale[ids, None], 1.0))
            key[~valid] = np.inf
            dist[ids] = dd.min(axis=1)
            match[ids] = e[np.arange(len(ids)), np.argmin(key, axis=1)]
            begin += len(ids)
        return dist, match
