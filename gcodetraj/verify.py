"""Independent check of a setpoint table against the program and the machine limits.

It reads only the table's numbers and the programmed geometry (never the planner's
splines), so a planner bug cannot hide itself. Bounds and why they hold:

- Rounding: every number is a float64 (the CSV is lossless), so a position is exact to about
  e_p = 8 ulp of the largest coordinate the program can reach (its start, its via-points plus
  one via spacing and the widest tolerance; a row beyond that fails the contour check anyway). A k-th difference over the period h amplifies that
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
  Loops and subroutines run lines again, so a row's segments are found by walking the program:
  each run of rows on one line takes the next group of that line's segments at or after the
  previous group (``_LineWalk``); a line of several segments (a canned cycle's pecks retrace one
  path) shares its rows out among them by their lengths for the coverage check.
- Coverage: via-points of every segment, spaced about one tolerance apart (at most VIA_CAP
  a segment), each within tol + |amax| h^2 / 8 of the polyline through the rows (the chord of
  a curve with |a_k| <= amax_k deviates at most that) + 1e-9 mm; the matched rows must not run
  backwards along the polyline by more than 2 (tol + chord) + 2 via spacings + one row step at
  the velocity limit, |vmax| h (where the path is near itself for that long, e.g. at a stop,
  the nearest row is ambiguous); the rows must never go back to a block already passed (the
  line column walks the program in order).
  A via is looked for near its expected place first, then in wider stretches of the rows that
  may hold it; the first stretch that covers it gives its distance (at least the true one).
- Rest: first and last rows have |v|, |a| <= 1e-9 and sit within 1e-6 mm of the program's
  start point and its last programmed point.
- Period: t_0 = 0, t_i+1 - t_i = h (to 4 ulp of the larger of the two times), the last step in (0, h].

Streaming: ``DenseCheck`` takes the table in chunks of rows, in order, and carries what each
check needs across a boundary (the last rows for differences and consistency, the polyline
rows of the segments whose via-points are still open, running maxima), so its result does not
depend on where the chunks are cut; ``verify_table`` feeds it one table. Runs of rows that
repeat a position and line (a dwell) enter the polyline as their first and last row only, so
a long dwell costs no memory.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import partial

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
CARRY = 3  # rows kept from one chunk to the next: a third difference spans four rows
MARGIN = 3  # polyline rows kept before the earliest one an open segment may search
RETRY_WIDTHS = (64, 4096)  # polyline edges searched around a via's expected place before its whole window
BLOCK = 1 << 16  # rows checked at a time
SURE = 1 - 1e-9  # ratios below this pass whatever the slack (a check's slack is never negative)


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


def _where(row: int, t: float, line: int) -> str:
    return f"t={t:.6f} s, row {row}, line {line}"


class _Worst:
    """One check's running verdict: the worst ratio of all items, and the worst failing one.

    Items come batch by batch; ties keep the earliest item, so the verdict and its place do
    not depend on how the items were batched."""

    def __init__(self, name: str, detail: dict | None = None):
        self.name, self.detail = name, dict(detail or {})
        self.top: tuple[float, str] | None = None
        self.bad: tuple[float, str] | None = None

    def add(self, ratio, ok, rows, t, line) -> None:
        """``ratio``/``ok`` per item (x axes allowed), ``rows`` the table row of each item and
        ``t``, ``line`` the values of those rows. ``ok`` may be a function computing it, for
        checks whose items pass wherever ratio <= 1 (their slack is >= 0): it is called only
        when a ratio comes near 1."""
        ratio = np.asarray(ratio, dtype=float)
        n = len(ratio)
        if n == 0:
            return
        flat = ratio.reshape(n, -1)
        at = int(np.argmax(flat))  # the first item holding the largest ratio (a NaN counts as largest)
        i, worst = at // flat.shape[1], float(flat.flat[at])
        if math.isnan(worst):
            worst = math.inf  # 0/0 at a repeated time: as bad as it gets
        if callable(ok):  # where every ratio is clearly below 1, every item passes
            ok = None if worst < SURE else ok()
        if self.top is None or worst > self.top[0]:
            self.top = (worst, _where(int(rows[i]), float(t[i]), int(line[i])))
        if ok is not None and not np.all(ok):
            row_ok = np.asarray(ok, dtype=bool).reshape(n, -1).all(axis=1)
            bad = np.flatnonzero(~row_ok)
            worst_of = np.where(np.isnan(flat[bad]), np.inf, flat[bad]).max(axis=1)
            i = int(bad[np.argmax(worst_of)])
            if self.bad is None or worst_of.max() > self.bad[0]:
                self.bad = (float(worst_of.max()), _where(int(rows[i]), float(t[i]), int(line[i])))

    def check(self) -> Check:
        if self.top is None:
            return Check(self.name, True, 0.0, "-", self.detail)
        return Check(self.name, self.bad is None, self.top[0], (self.bad or self.top)[1], self.detail)


def verify_table(table: Table, program: Program, limits, tolerance) -> VerifyResult:
    """Check ``table`` against ``program``; ``limits`` has per-axis vmax, amax, jmax (3,),
    ``tolerance(segment)`` gives each segment's path tolerance in mm."""
    rows = (table.t, table.p, table.v, table.a, table.j, table.line)
    return verify_chunks(table.meta, [rows], program, limits, tolerance)


def verify_chunks(meta: dict, chunks, program: Program, limits, tolerance) -> VerifyResult:
    """``verify_table`` for a table given as its header and its rows in chunks, in order."""
    try:
        period = float(meta["period_s"])
    except (KeyError, TypeError, ValueError):
        raise TableFormatError("the table does not state its period (period_s)",
                               SourceSpot(str(meta.get("source", "table")))) from None
    check = DenseCheck(program, limits, tolerance, period)
    for chunk in chunks:
        check.feed(*chunk)
    return check.result()


class DenseCheck:
    """The dense check of a table fed in chunks of rows: ``feed(t, p, v, a, j, line)`` in
    order, then ``result()``. Memory holds a few rows beyond the chunk, not the table."""

    def __init__(self, program: Program, limits, tolerance, period: float):
        self.h = float(period)
        self.vmax, self.amax, self.jmax = (np.asarray(getattr(limits, k), dtype=float) for k in ("vmax", "amax", "jmax"))
        self.program = program
        self.segs = program.segments
        self.seg_line = np.array([s.line for s in self.segs], dtype=np.int64)
        self.walk = _LineWalk(self.seg_line)
        self.seg_key = self.walk.seg_key  # the segments' places in program order (see _LineWalk)
        self.seg_tol = np.array([float(tolerance(s)) for s in self.segs])
        if not np.all(np.isfinite(self.seg_tol) & (self.seg_tol > 0)):
            raise ValueError("every segment needs a finite tolerance > 0")
        self.seg_feed = np.array([float(s.feed) for s in self.segs])
        # straight segments measured in one vectorised pass: start, direction, 1 / |direction|^2
        self.straight = np.array([s.kind in ("line", "rapid") for s in self.segs], dtype=bool)
        self.line_a = np.array([s.start if k else np.zeros(3) for s, k in zip(self.segs, self.straight)]).reshape(-1, 3)
        self.line_d = np.array([s.end - s.start if k else np.zeros(3)
                                for s, k in zip(self.segs, self.straight)]).reshape(-1, 3)
        dd = np.einsum("ij,ij->i", self.line_d, self.line_d)
        self.line_inv = np.divide(1.0, dd, out=np.zeros_like(dd), where=dd > 0)
        self.start = np.asarray(program.start, dtype=float)
        self.end = np.asarray(self.segs[-1].end if self.segs else self.start, dtype=float)
        if self.segs:
            self.feed_lines, which = np.unique(self.seg_line, return_inverse=True)
            self.feed_cap = np.full(len(self.feed_lines), -np.inf)
            np.maximum.at(self.feed_cap, which, self.seg_feed)  # the fastest of a line's segments, wherever they are
            self.cover = _Coverage(self)
            reach = self.cover.extent + float(self.cover.spacing.max()) + float(self.seg_tol.max())
        else:
            self.cover, reach = None, 0.0
        self.e_p = POSITION_ULPS * EPS * max(float(np.max(np.abs(self.start))), reach)
        self.n = 0
        self.tail = None  # the last CARRY rows: (t, p, v, a, j, line)
        self.first_row = None
        self.broken: Check | None = None  # a non-finite value: the only check reported
        self.next_item = {}  # per check kind: first row of the next item not yet checked
        limited = (("velocity-from-positions", self.vmax), ("acceleration-from-positions", self.amax),
                   ("jerk-from-positions", self.jmax), ("v-column", self.vmax), ("a-column", self.amax),
                   ("j-column", self.jmax))
        self.w = {name: _Worst(name, {"limit": lim.tolist()}) for name, lim in limited}
        for name in ("period", "feed", "v-consistency", "a-consistency", "j-consistency", "contour"):
            self.w[name] = _Worst(name)
        self.w["period"].detail = {"period_s": self.h}
        self.j_outside = 0.0
        self.max_error = 0.0
        self.worst_contour = None  # (ratio, error mm, tolerance mm, line) of the row of the largest ratio
        self.pending_step = None  # the chunk's last step: the table's last unless more rows come

    def q(self, k: int) -> float:
        """Rounding allowance of a k-th order quantity (see the module notes)."""
        return 2**k * self.e_p / self.h**k

    def feed(self, t, p, v, a, j, line) -> None:
        """The next rows of the table, in order."""
        cols = [np.asarray(t, float), np.asarray(p, float), np.asarray(v, float), np.asarray(a, float),
                np.asarray(j, float), np.asarray(line, np.int64)]
        m = len(cols[0])
        if m > BLOCK:  # blocks whose arrays stay in the cache: several times faster than one big pass
            for lo in range(0, m, BLOCK):
                self.feed(*(c[lo:lo + BLOCK] for c in cols))
            return
        cols.append(self.walk.keys(cols[5]))  # where each row is in the program's order of segments
        if m == 0 or self.broken is not None:
            self.n += m
            return
        if not all(np.isfinite(c).all() for c in cols[:5]):
            finite = np.all(np.isfinite(np.column_stack(cols[:5])), axis=1)
            i = int(np.flatnonzero(~finite)[0])
            self.broken = Check("finite", False, 1.0, _where(self.n + i, float(cols[0][i]), int(cols[5][i])))
            self.n += m
            return
        if self.first_row is None:
            self.first_row = [c[0].copy() for c in cols[:6]]
        carry = 0 if self.tail is None else len(self.tail[0])
        win = cols if self.tail is None else [np.concatenate([a_, b_]) for a_, b_ in zip(self.tail, cols)]
        g0 = self.n - carry  # table row of win[...][0]
        self.n += m
        with np.errstate(divide="ignore", invalid="ignore"):  # a repeated time fails "period"
            self._period(win[0], win[5], g0)
            if self._resting(win):
                self._skip(g0, len(win[0]))
            else:
                self._rows(win, g0, carry)
                self._items(win, g0)
            if self.cover is not None:
                self.cover.feed(win, g0, carry, last=False)
        self.tail = [c[-CARRY:].copy() for c in win]

    def _span(self, kind: str, g0: int, size: int, span: int) -> tuple[int, int]:
        """Items of ``span`` rows not yet checked whose rows are all in the window: local range."""
        lo = self.next_item.get(kind, 0) - g0
        hi = max(size - span + 1, lo)
        self.next_item[kind] = g0 + hi
        return lo, hi

    def _resting(self, win) -> bool:
        """Whether the window is the inside of a dwell: one position, one line, v = a = j = 0,
        time going forward. Every item there measures exactly 0, as an item already seen did
        (the dwell's first rows, checked in full), so none changes a verdict."""
        if self.tail is None or not all(w.top is not None for w in self.w.values()):
            return False
        t, p, v, a, j, line, _ = win
        return bool(line[0] == line[-1] and np.all(line == line[0]) and not v.any() and not a.any()
                    and not j.any() and np.all(p == p[0]) and np.all(np.diff(t) > 0))

    def _skip(self, g0: int, size: int) -> None:
        for kind, span in (("velocity", 2), ("acceleration", 3), ("jerk", 4), ("va-consistency", 3),
                           ("j-consistency", 2)):
            self._span(kind, g0, size, span)

    def _rows(self, win, g0, carry) -> None:
        """Checks of one row each, on the rows new in this window."""
        t, p, v, a, j, line, key = (c[carry:] for c in win)
        rows = g0 + carry + np.arange(len(t))
        for k, (col, name, lim) in enumerate(((v, "v", self.vmax), (a, "a", self.amax), (j, "j", self.jmax)), 1):
            self.w[f"{name}-column"].add(np.abs(col) / lim, np.abs(col) <= lim + self.q(k), rows, t, line)
        if self.segs:
            k = np.clip(np.searchsorted(self.feed_lines, line), 0, len(self.feed_lines) - 1)
            feed = np.where(self.feed_lines[k] == line, self.feed_cap[k], np.inf)
            sel = np.flatnonzero(np.isfinite(feed))
            speed = np.linalg.norm(v[sel], axis=1)
            self.w["feed"].add(speed / feed[sel], speed <= feed[sel] + self.q(1), rows[sel], t[sel], line[sel])
            self._contour(p, line, key, rows, t)
        else:
            off = np.linalg.norm(p - self.start, axis=1)
            self.max_error = max(self.max_error, float(off.max()))
            self.w["contour"].add(off / END_LIMIT, off <= END_LIMIT, rows, t, line)

    def _contour(self, p, line, key, rows, t) -> None:
        """Each row must lie within the tolerance of one of its candidate segments.

        A blend at a G0 -> G1 corner may sit in the rapid's wider band while nearer the feed move,
        so every candidate is judged with its own tolerance and the best ratio counts. A row's
        best is at most its distance to its own line's segment, so only rows whose own distance
        could make the block's worst (ratio or mm) need all candidates; if those rows fall short
        of the bar that picked them, every row is measured in full.
        """
        fresh = np.ones(len(line), dtype=bool)  # a run repeating position and line (a dwell) is measured once
        fresh[1:] = np.any(p[1:] != p[:-1], axis=1) | (key[1:] != key[:-1])
        first = np.flatnonzero(fresh)
        p, line, key, rows, t = p[first], line[first], key[first], rows[first], t[first]
        own = np.minimum(np.searchsorted(self.seg_key, key), len(self.segs) - 1)
        has = self.seg_key[own] == key
        d_own = np.where(has, self._distances(p, np.arange(len(line)), own), np.inf)
        r_own = d_own / self.seg_tol[own]
        bar = min(0.5 * float(r_own[has].max(initial=0.0)), SURE)
        bar_mm = 0.5 * float(d_own[has].max(initial=0.0))
        pick = np.flatnonzero(~has | (r_own >= bar) | (d_own >= bar_mm))
        found = self._candidates(p[pick], key[pick])
        if len(pick) < len(line) and (found[0].max(initial=0.0) < bar or found[2].max(initial=0.0) < bar_mm):
            pick = np.arange(len(line))
            found = self._candidates(p, key)
        ratio, excess, nearest, judge = found
        self.max_error = max(self.max_error, float(nearest.max(initial=0.0)))
        self.w["contour"].add(ratio, excess <= CONTOUR_SLACK, rows[pick], t[pick], line[pick])
        if judge is not None and (self.worst_contour is None or judge[0] > self.worst_contour[0]):
            self.worst_contour = judge

    def _candidates(self, p, key):
        """Per row, over its candidate segments: the best ratio, the best excess over the
        tolerance (mm) and the nearest distance (mm); and for the row of the largest ratio, the
        block that judged it (which may not be its nearest, e.g. a blend in a rapid's wider
        band): (ratio, error mm, tolerance mm, line)."""
        w0, w1 = _windows(self.seg_key, key)
        counts = w1 - w0 + 1
        item = np.repeat(np.arange(len(key)), counts)
        segs = w0[item] + np.arange(len(item)) - np.repeat(np.cumsum(counts) - counts, counts)
        dist = self._distances(p, item, segs)
        starts = np.cumsum(counts) - counts
        if not len(starts):
            return np.zeros(0), np.zeros(0), np.zeros(0), None
        each = dist / self.seg_tol[segs]
        ratio = np.minimum.reduceat(each, starts)
        worst = int(np.argmax(ratio))
        k = starts[worst] + int(np.argmin(each[starts[worst]:starts[worst] + counts[worst]]))
        judge = (float(ratio[worst]), float(dist[k]), float(self.seg_tol[segs[k]]), int(self.seg_line[segs[k]]))
        return ratio, np.minimum.reduceat(dist - self.seg_tol[segs], starts), np.minimum.reduceat(dist, starts), judge

    def _distances(self, p, item, segs) -> np.ndarray:
        """Distance from row ``item[k]`` to segment ``segs[k]``, for every k."""
        dist = np.empty(len(item))
        straight = self.straight[segs]
        k = np.flatnonzero(straight)  # lines and rapids, all at once
        s, q = segs[k], p[item[k]]
        w = q - self.line_a[s]
        d = self.line_d[s]
        along = np.clip(np.einsum("ij,ij->i", w, d) * self.line_inv[s], 0.0, 1.0)
        w -= along[:, None] * d
        dist[k] = np.sqrt(np.einsum("ij,ij->i", w, w))
        k = np.flatnonzero(~straight)  # arcs and splines, segment by segment
        if len(k):
            order = k[np.argsort(segs[k], kind="stable")]
            bounds = np.searchsorted(segs[order], np.arange(len(self.segs) + 1))
            for g in np.flatnonzero(np.diff(bounds)):
                sel = order[bounds[g]:bounds[g + 1]]
                dist[sel] = self.segs[g].distance(p[item[sel]])
        return dist

    def _period(self, t, line, g0) -> None:
        """Steps (i, i+1); the window's last one waits, it may be the table's last."""
        size = len(t)
        lo, hi = self._span("period", g0, size, 2)
        if hi > lo:
            if self.pending_step is not None:
                self._step(*self.pending_step, last=False)
            hi -= 1
            self.pending_step = (t[hi:hi + 2].copy(), g0 + hi, int(line[hi]))
        if hi > lo:
            tt = t[lo:hi + 1]
            err = np.abs(np.diff(tt) - self.h)
            if g0 + lo == 0:
                err[0] = max(err[0], abs(tt[0]))
            slack = 4 * EPS * np.maximum(np.abs(tt[:-1]), np.abs(tt[1:]))
            self.w["period"].add(err / self.h, err <= slack, g0 + np.arange(lo, hi), t[lo:hi], line[lo:hi])

    def _items(self, win, g0) -> None:
        """Checks over consecutive rows (differences, consistency)."""
        t, p, v, a, j, line = win[:6]
        size = len(t)
        # limits from positions: k! p[t_i .. t_i+k] over the window, each order from the one below
        f, err = p, None
        for k, name, lim in ((1, "velocity", self.vmax), (2, "acceleration", self.amax), (3, "jerk", self.jmax)):
            if size <= k:
                break
            gap = (t[k:] - t[:-k])[:, None]
            f = k * (f[1:] - f[:-1]) / gap
            err = 2 * self.e_p / gap[:, 0] if err is None else k * (err[1:] + err[:-1]) / gap[:, 0]
            lo, hi = self._span(name, g0, size, k + 1)
            if hi > lo:
                size_k, slack = np.abs(f[lo:hi]), lim + err[lo:hi, None]
                self.w[f"{name}-from-positions"].add(size_k / lim, partial(np.less_equal, size_k, slack),
                                                     g0 + np.arange(lo, hi), t[lo:hi], line[lo:hi])
        # consistency of v and a with their neighbours (item i: rows i-1, i, i+1, reported at i)
        lo, hi = self._span("va-consistency", g0, size, 3)
        if hi > lo:
            s = slice(lo, hi + 2)
            tt, pp, vv, aa = t[s], p[s], v[s], a[s]
            h1, h2 = np.diff(tt)[:-1, None], np.diff(tt)[1:, None]
            span = h1 + h2
            rows, rt, rl = g0 + np.arange(lo + 1, hi + 1), t[lo + 1:hi + 1], line[lo + 1:hi + 1]
            v_err = np.abs((pp[2:] - pp[:-2]) / span - vv[1:-1])
            v_bound = np.minimum(self.amax * ((h1**2 + h2**2) / (2 * span)),
                                 self.amax * (np.abs(h2**2 - h1**2) / (2 * span))
                                 + self.jmax * ((h1**3 + h2**3) / (6 * span)))
            v_bound += 2 * self.e_p / span + self.q(1)
            a_err = np.abs((vv[2:] - vv[:-2]) / span - aa[1:-1])
            a_bound = self.jmax * ((h1**2 + h2**2) / (2 * span)) + (2 * self.q(1) / span + self.q(2))
            self.w["v-consistency"].add(v_err / v_bound, lambda: v_err <= v_bound, rows, rt, rl)
            self.w["a-consistency"].add(a_err / a_bound, lambda: a_err <= a_bound, rows, rt, rl)
        lo, hi = self._span("j-consistency", g0, size, 2)
        if hi > lo:
            s = slice(lo, hi + 1)
            dt = np.diff(t[s])[:, None]
            da = np.diff(a[s], axis=0)
            step = np.abs(da)
            j_bound = self.jmax * dt + 2 * self.q(2)
            jj = j[s]
            mean_j = da / dt
            outside = np.maximum(np.minimum(jj[:-1], jj[1:]) - mean_j, mean_j - np.maximum(jj[:-1], jj[1:]))
            self.j_outside = max(self.j_outside, float((outside / self.jmax).max(initial=0.0)))
            self.w["j-consistency"].add(step / j_bound, lambda: step <= j_bound, g0 + np.arange(lo, hi), t[lo:hi],
                                        line[lo:hi])

    def _step(self, tt, row, line, last: bool) -> None:
        """The period check of the step held back from the previous window."""
        dt = tt[1] - tt[0]
        err = abs(dt - self.h)
        if last:  # the last step may be short
            err = max(0.0, dt - self.h) if dt > 0 else self.h
        if row == 0:
            err = max(err, abs(tt[0]))
        ok = err <= 4 * EPS * max(abs(tt[0]), abs(tt[1]))
        self.w["period"].add([err / self.h], [ok], [row], [tt[0]], [line])

    def result(self) -> VerifyResult:
        if self.n < 2:
            return VerifyResult([Check("rows", False, math.inf, "-", {"rows": self.n})])
        if self.broken is not None:
            return VerifyResult([self.broken])
        if self.pending_step is not None:
            self._step(*self.pending_step, last=True)
            self.pending_step = None
        t, p, v, a, j, line = self.tail[:6]
        self.w["j-consistency"].detail = {"two_row_interval_excess_of_jmax": self.j_outside}
        self.w["contour"].detail = {"max_error_mm": self.max_error}
        if self.worst_contour is not None:
            _, err, tol, at = self.worst_contour
            self.w["contour"].detail.update({"worst_error_mm": err, "worst_tolerance_mm": tol, "worst_line": at})
        checks = [self.w["period"].check(), self._rest(t[-1], p[-1], v[-1], a[-1], line[-1])]
        checks += [self.w[k].check() for k in ("velocity-from-positions", "acceleration-from-positions",
                                               "jerk-from-positions", "v-column", "a-column", "j-column", "feed",
                                               "v-consistency", "a-consistency", "j-consistency", "contour")]
        if self.cover is not None:
            with np.errstate(divide="ignore", invalid="ignore"):
                self.cover.feed(self.tail, self.n - len(t), len(t), last=True)
            checks += self.cover.checks()
        return VerifyResult(checks)

    def _rest(self, t1, p1, v1, a1, line1) -> Check:
        w = _Worst("rest")
        t0, p0, v0, a0, _, line0 = self.first_row
        for row, t, p, v, a, line, target in ((0, t0, p0, v0, a0, line0, self.start),
                                              (self.n - 1, t1, p1, v1, a1, line1, self.end)):
            moving = max(np.max(np.abs(v)), np.max(np.abs(a))) / REST_LIMIT
            off = float(np.linalg.norm(p - target)) / END_LIMIT
            w.add([max(moving, off)], [moving <= 1 and off <= 1], [row], [t], [line])
        w.detail = {"start_offset_mm": float(np.linalg.norm(p0 - self.start)),
                    "end_offset_mm": float(np.linalg.norm(p1 - self.end))}
        return w.check()


class _LineWalk:
    """Rows' source lines as places in the program's order of segments, walking it as the rows do.

    Consecutive segments of one line form a group; group g has the key 2 g + 1, and a row gets
    the key of the next group of its line at or after the group the rows reached (a loop or a
    subroutine runs a line again: its next group), or, on a line without segments (a dwell, an
    M-code), the even key 2 g + 2 between that group and the next. A row on a line whose groups
    all lie behind gets the key of its last group, so the keys decrease there: the order check
    fails it. Keys of rows in order never decrease, whatever the source lines do. The walk goes
    on across ``keys`` calls (the chunks of one table).
    """

    def __init__(self, seg_line: np.ndarray):
        starts = np.flatnonzero(np.r_[True, np.diff(seg_line) != 0]) if len(seg_line) else np.zeros(0, np.int64)
        group_line = seg_line[starts]
        self.seg_key = 2 * np.repeat(np.arange(len(starts)), np.diff(np.r_[starts, len(seg_line)])) + 1
        self.by_line = np.argsort(group_line, kind="stable")  # groups sorted by line, in order within one
        self.sorted_line = group_line[self.by_line]
        self.group = -1  # the group the rows reached

    def keys(self, line: np.ndarray) -> np.ndarray:
        if not len(line):
            return np.zeros(0, np.int64)
        starts = np.flatnonzero(np.r_[True, line[1:] != line[:-1]])
        out = np.empty(len(starts), np.int64)
        for k, at in enumerate(line[starts]):
            lo = np.searchsorted(self.sorted_line, at, side="left")
            hi = np.searchsorted(self.sorted_line, at, side="right")
            if lo == hi:  # no segment on this line
                out[k] = 2 * self.group + 2
                continue
            groups = self.by_line[lo:hi]
            i = np.searchsorted(groups, max(self.group, 0))
            if i == len(groups):  # behind: the order check fails it
                out[k] = 2 * groups[-1] + 1
                continue
            self.group = int(groups[i])
            out[k] = 2 * self.group + 1
        return np.repeat(out, np.diff(np.r_[starts, len(line)]))


def _windows(seg_key: np.ndarray, key: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """First and last candidate segment of each row: its group's, and NEIGHBOURS either side."""
    lo = np.searchsorted(seg_key, key, side="left")  # first segment at or after the row's place
    hi = np.searchsorted(seg_key, key, side="right") - 1  # last segment at or before it
    last = len(seg_key) - 1
    return (np.clip(np.minimum(lo, hi) - NEIGHBOURS, 0, last), np.clip(np.maximum(lo, hi) + NEIGHBOURS, 0, last))


class _Coverage:
    """Via-points of every segment against the polyline through the rows, and their order.

    Segments are settled in program order once no later row can be a candidate for them (the
    rows' keys only grow, see _LineWalk) and the polyline holds the rows either side of their
    window; the polyline keeps rows from the earliest one an open segment may search."""

    def __init__(self, d: DenseCheck):
        self.d = d
        self.seg_key = d.seg_key
        lengths = np.array([s.length for s in d.segs])
        self.share = _line_shares(d.seg_key, lengths)
        self.chord = float(np.linalg.norm(d.amax)) * d.h**2 / 8
        self.rho = d.seg_tol + self.chord + CONTOUR_SLACK
        n_via = np.clip(np.ceil(lengths / d.seg_tol).astype(np.int64) + 1, 2, VIA_CAP)
        self.n_via = n_via  # the via-points themselves are made when their segments are settled
        # the largest coordinate a via-point has: a line's at its ends
        self.extent = max(float(np.max(np.abs([s.start, s.end]))) if s.kind in ("line", "rapid")
                          else float(np.max(np.abs(s.via_points(int(k))))) for s, k in zip(d.segs, n_via))
        self.spacing = lengths / (n_via - 1)
        self.via_start = np.concatenate([[0], np.cumsum(n_via)])
        self.reach = 2 * self.rho + 2 * self.spacing  # how far back a match may go (see the notes)
        self.step = float(np.linalg.norm(d.vmax)) * d.h  # the longest row step the limits allow
        count = len(d.segs)
        self.win0, self.win1, self.r0, self.r1 = (np.full(count, -1, dtype=np.int64) for _ in range(4))
        self.done = 0  # segments settled
        self.before = (-1, 0)  # (index, window start) of the last settled segment that has rows
        # the polyline: kept rows from compressed index self.base on
        self.base = self.kept = 0
        self.p = np.empty((0, 3))
        self.line = np.empty(0, dtype=np.int64)
        self.key = np.empty(0, dtype=np.int64)
        self.row = np.empty(0, dtype=np.int64)
        self.t = np.empty(0)
        self.at = np.empty(0)
        self.taken = 0  # table rows looked at so far
        self.front = (0, 0, np.iinfo(np.int64).min)  # running max of window start, end and key
        self.ahead, self.at_ahead, self.reach_lead = -1, 0.0, 0.0  # the order check's running match
        self.cover = _Worst("coverage")
        self.order = _Worst("order")
        self.uncovered = 0
        self.back = 0.0
        self.decreases = 0

    def feed(self, win, g0: int, carry: int, last: bool) -> None:
        """Take the window's rows not yet taken (all but its last, which needs its successor to
        know whether it repeats, unless ``last``), then settle what can be settled."""
        t, p, line, key = win[0], win[1], win[5], win[6]
        lo = self.taken - g0
        hi = len(t) if last else len(t) - 1
        if hi > lo:
            self._take(t, p, line, key, g0, lo, hi, last)
        self._settle(last)

    def _take(self, t, p, line, key, g0, lo, hi, last) -> None:
        idx = np.arange(lo, hi)
        same = np.zeros(len(t) + 1, dtype=bool)  # same[i]: row i repeats row i - 1
        same[1:len(t)] = np.all(p[1:] == p[:-1], axis=1) & (key[1:] == key[:-1])
        keep = ~(same[idx] & same[idx + 1]) if len(idx) else idx.astype(bool)
        if g0 + lo == 0:
            keep[0] = True
        if last:
            keep[-1] = True
        drops = np.flatnonzero(key[max(lo, 1):hi] < key[max(lo, 1) - 1:hi - 1]) + max(lo, 1)
        if len(drops):
            self.decreases += len(drops)
            self.order.add(np.full(len(drops), np.inf), np.zeros(len(drops), bool), g0 + drops, t[drops], line[drops])
        self.taken = g0 + hi
        sel = idx[keep]
        if not len(sel):
            return
        kp, kl, kk = p[sel], line[sel], key[sel]
        prev = self.p[-1] if len(self.p) else kp[0]
        prev_at = self.at[-1] if len(self.at) else 0.0
        delta = np.diff(np.vstack([prev[None], kp]), axis=0)
        step = np.sqrt(np.einsum("ij,ij->i", delta, delta))
        at = np.cumsum(np.concatenate([[prev_at], step]))[1:]
        w0, w1 = _windows(self.seg_key, kk)
        f0, f1, fl = self.front
        w0 = np.maximum.accumulate(np.maximum(w0, f0))
        w1 = np.maximum.accumulate(np.maximum(w1, f1))
        rl = np.maximum.accumulate(np.maximum(kk, fl))
        self.front = (int(w0[-1]), int(w1[-1]), int(rl[-1]))
        c = self.kept + np.arange(len(sel))  # compressed indices of these rows
        s = np.arange(w0[0], w1[-1] + 1)
        f = np.searchsorted(w1, s, side="left")  # first row whose window reaches s
        hit = f < len(sel)
        hit[hit] &= w0[f[hit]] <= s[hit]
        first = s[hit & (self.win0[s] < 0)]
        self.win0[first] = c[f[hit & (self.win0[s] < 0)]]
        g = np.searchsorted(w0, s, side="right") - 1  # last row whose window starts at or before s
        hit = g >= 0
        hit[hit] &= w1[g[hit]] >= s[hit]
        self.win1[s[hit]] = c[g[hit]]
        f = np.searchsorted(rl, self.seg_key[s], side="left")
        g = np.searchsorted(rl, self.seg_key[s], side="right") - 1
        own = g >= f
        new = own & (self.r0[s] < 0)
        self.r0[s[new]] = c[f[new]]
        self.r1[s[own]] = c[g[own]]
        self.p = np.concatenate([self.p, kp])
        self.line = np.concatenate([self.line, kl])
        self.key = np.concatenate([self.key, kk])
        self.row = np.concatenate([self.row, g0 + sel])
        self.t = np.concatenate([self.t, t[sel]])
        self.at = np.concatenate([self.at, at])
        self.kept += len(sel)

    def _settle(self, last: bool) -> None:
        count = len(self.seg_key)
        if last:
            upto = count
        else:  # segments no later row can reach, whose window has two rows after it
            s = np.arange(self.done, min(self.front[0], count))
            has = self.win1[s] >= 0
            full = np.maximum(self.win1[s], self.r1[s]) + 2 < self.kept
            cut = np.flatnonzero(has & ~full)
            ready = np.flatnonzero(has & full)
            if len(cut):
                ready = ready[ready < cut[0]]
            upto = self.done if not len(ready) else int(s[ready[-1]]) + 1
        if upto > self.done:
            self._segments(self.done, upto, last)
            self.done = upto
        # keep the rows the next open segment may search: its window, or if it has no rows
        # (shorter than a servo step) the window of the last settled segment that has
        keep_from = self.before[1] if self.before[0] >= 0 else 0
        if self.done < count and self.win1[self.done] >= 0:
            keep_from = int(self.win0[self.done])
        cut_at = max(keep_from - MARGIN - self.base, 0)
        if cut_at:
            self.p, self.line, self.key, self.row, self.t, self.at = (
                x[cut_at:] for x in (self.p, self.line, self.key, self.row, self.t, self.at))
            self.base += cut_at

    def _segments(self, s0: int, s1: int, last: bool) -> None:
        """Coverage and order of the via-points of segments s0 .. s1 - 1."""
        s = np.arange(s0, s1)
        has = self.win1[s] >= 0
        local = np.arange(len(s))
        before = np.maximum.accumulate(np.where(has, local, -1))
        after = np.minimum.accumulate(np.where(has, local, len(s))[::-1])[::-1]
        win0 = np.where(has, self.win0[s], np.where(before >= 0, self.win0[s][np.maximum(before, 0)], self.before[1]))
        win1 = np.where(has, self.win1[s], np.where(after < len(s), self.win1[s][np.minimum(after, len(s) - 1)],
                                                    self.kept - 1))
        if has.any():
            i = int(np.flatnonzero(has)[-1])
            self.before = (int(s[i]), int(self.win0[s[i]]))
        own = self.r0[s] >= 0
        r0, r1 = np.where(own, self.r0[s], win0), np.where(own, self.r1[s], win1)
        base, at = self.base, self.at

        def at_row(c):
            return at[np.clip(c, 0, self.kept - 1) - base]

        lam0 = (at_row(r0 - 1) + at_row(r0)) / 2
        lam1 = (at_row(r1) + at_row(r1 + 1)) / 2
        split, c0, c1 = (x[s] for x in self.share)  # a line of several segments: each its share of the rows
        split &= own
        lam0, lam1 = np.where(split, lam0 + c0 * (lam1 - lam0), lam0), np.where(split, lam0 + c1 * (lam1 - lam0), lam1)
        v0, v1 = self.via_start[s0], self.via_start[s1]
        counts = self.n_via[s0:s1]
        seg_of = np.repeat(np.arange(s1 - s0), counts)
        vias = np.concatenate([self.d.segs[k].via_points(int(n)) for k, n in zip(range(s0, s1), counts)])
        frac = (np.arange(v1 - v0) - np.repeat(np.cumsum(counts) - counts, counts)) / (counts - 1)[seg_of]
        seg = seg_of + s0
        lam = lam0[seg_of] + frac * (lam1 - lam0)[seg_of]
        scale = (np.abs(lam1 - lam0) + 2 * self.rho[s] + self.spacing[s])[seg_of]
        rho_v, line_v = self.rho[seg], self.seg_key[seg]
        edges = _Edges(self.p, self.key, at)
        holder = np.searchsorted(at, lam, side="right") - 2  # the edge before the one holding lam
        dist, match = edges.nearest(vias, holder, np.full(len(vias), 3), lam, scale, rho_v, line_v)
        # not covered there: look around that place, wider and wider, then in the whole window
        retry = np.flatnonzero(dist > rho_v)
        for width in (*RETRY_WIDTHS, None):
            if not len(retry):
                break
            k = seg_of[retry]
            lo, count = win0[k] - 1 - base, win1[k] - win0[k] + 2
            if width is not None:
                near = np.clip(holder[retry] - width // 2, lo, lo + count - 1)
                count = np.minimum(lo + count, near + width) - near
                lo = near
            again, where = edges.nearest(vias[retry], lo, count, lam[retry], scale[retry], rho_v[retry], line_v[retry])
            better = again < dist[retry]
            dist[retry[better]], match[retry[better]] = again[better], where[better]
            retry = retry[dist[retry] > rho_v[retry]]
        ratio = dist / rho_v
        covered = ratio <= 1
        self.uncovered += int((~covered).sum())
        at_match = np.maximum(match, 0)
        self.cover.add(ratio, covered, self.row[at_match], self.t[at_match], self.line[at_match])
        m = match[covered]
        if not len(m):
            return
        mg = m + base
        ahead = np.maximum.accumulate(np.concatenate([[self.ahead], mg]))[1:]
        carried = ahead == self.ahead
        at_ahead = np.where(carried, self.at_ahead, at[np.clip(ahead - base, 0, len(at) - 1)])
        back = at_ahead - at[m]
        reach = self.reach[seg[covered]]
        idx = np.arange(len(m))
        leader = np.maximum.accumulate(np.where(mg == ahead, idx, -1))
        lead = np.where(leader >= 0, reach[np.maximum(leader, 0)], self.reach_lead)
        allow = np.maximum(reach, lead) + self.step
        self.back = max(self.back, float(back.max()))
        self.order.add(back / allow, back <= allow, self.row[m], self.t[m], self.line[m])
        self.ahead, self.at_ahead, self.reach_lead = int(ahead[-1]), float(at_ahead[-1]), float(lead[-1])

    def checks(self) -> list[Check]:
        self.cover.detail = {"via_points": int(self.via_start[-1]), "chord_allowance_mm": self.chord,
                             "uncovered": self.uncovered}
        self.order.detail = {"max_backtrack_mm": self.back, "line_decreases": self.decreases}
        return [self.cover.check(), self.order.check()]


def _line_shares(seg_key: np.ndarray, lengths: np.ndarray):
    """Per segment: whether its group (consecutive segments of one line, see _LineWalk) has
    several segments, and the share (c0, c1) of that group's stretch of rows that is its own, by
    the segments' lengths (equal shares where they have none): a canned cycle's pecks retrace
    one path, in program order."""
    if not len(seg_key):
        return np.zeros(0, bool), np.zeros(0), np.zeros(0)
    group = seg_key // 2
    total, count = np.bincount(group, weights=lengths), np.bincount(group)
    first = np.r_[0, np.flatnonzero(np.diff(group)) + 1]
    before = np.cumsum(lengths) - lengths
    before -= before[first][group]
    rank = np.arange(len(lengths)) - first[group]
    flat = total[group] <= 0.0
    whole = np.where(flat, 1.0, total[group])
    c0 = np.where(flat, rank / count[group], before / whole)
    c1 = np.where(flat, (rank + 1) / count[group], (before + lengths) / whole)
    return count[group] > 1, c0, c1


class _Edges:
    """The polyline through the given rows: edge e joins rows e and e + 1."""

    def __init__(self, p, line, along):
        self.start = p[:-1]
        self.delta = np.diff(p, axis=0)
        self.den = np.einsum("ij,ij->i", self.delta, self.delta)
        self.middle = (along[:-1] + along[1:]) / 2
        self.line0, self.line1 = line[:-1], line[1:]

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
