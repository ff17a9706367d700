"""Program -> pieces: straight chords, each with a convex tube that lies inside the tolerance.

Every piece is planned as one cubic B-spline whose control points stay inside the piece's tube,
so by the convex hull property the whole planned curve stays inside it. A tube of radius
``tol - dev`` around a chord that deviates at most ``dev`` from the programmed curve lies within
``tol`` of the curve (see CertifiedChord in geometry/base.py). Arcs and splines are split into
chords; runs of short, nearly collinear moves are merged into one chord. A planar circular arc
is instead one piece or a few (ArcPiece): one B-spline with many control points whose knot
spans each have their own convex region inside the arc's tolerance band (arc_regions.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

from gcodetraj.config import PlannerOptions
from gcodetraj.geometry.base import Dwell, Event, PathMode, Program, Segment, Stop
from gcodetraj.numerics import ZERO_LENGTH_MM
from gcodetraj.plan.arc_regions import ArcBand

# Share of the tolerance a chord may use for its own deviation; the rest is the tube.
CHORD_SHARE = 0.25
# A planar circular arc's chords may deviate more: the arc's side of the chord has extra room.
ARC_CHORD_SHARE = 0.5
MERGE_SHARE = 0.5
MAX_MERGED = 64
# Merged programmed lines whose vertices lie within this share of the tolerance of their chord
# are one straight line (split like one: sshape.ngc's two collinear lines at 0.01 mm, 3.49 -> 3.41 s).
COLLINEAR = 1e-3
# Tangent change (rad) above which G61 treats a junction as a corner and stops there.
CORNER_ANGLE = 1e-3
# A turn this sharp (rad) is a reversal: every plan comes to rest there, so it ends a run (each
# run is then planned, and compared with exact mode, on its own).
REVERSAL_ANGLE = math.pi - 1e-6
# An arc piece turns at most this much and has at most this many control points; longer arcs
# are split into equal arc pieces. Arcs that one chord already covers stay chords.
ARC_MAX_SWEEP = 0.25 * math.pi
ARC_MAX_POINTS = 16
# A programmed line at least this long (mm) is planned as LINE_PARTS equal chords. Each has its
# own duration, so the blends at the line's ends get a finer time grid than one B-spline of
# uniform spans gives them (line-arc-line at 0.01 mm: 1.86 -> 1.63 s); more parts shorten
# what a window of at most max_window pieces sees ahead (the pocket at 0.2 mm: 6.01 s with 3,
# 6.58 s with 4).
LINE_SPLIT_MM = 12.0
LINE_PARTS = 3


@dataclass
class TubeChord:
    """A straight chord of the program with the convex tube around it that lies inside the
    tolerance: what the coupled planner plans as one cubic B-spline (a ChordSpline)."""

    a: np.ndarray  # chord start (mm)
    b: np.ndarray  # chord end (mm)
    radius: float  # tube radius around the chord (mm)
    feed: float  # path speed cap (mm/s); inf for rapids
    rapid: bool
    marks: list[tuple[float, int]]  # (distance along the chord where a source line starts, line)
    stop_after: bool = False  # the machine must be at rest at b
    dwell_after: float = 0.0  # seconds held at b
    stop_line: int = 0  # source line of the stop or dwell at b
    # a programmed line (or collinear lines); after _split_lines only a long line's middle part,
    # which keeps to the line
    straight: bool = False
    flat: tuple[bool, bool, bool] = (False, False, False)  # axes this piece and its neighbours keep still
    # A chord of a planar circular arc: the band beyond the chord on the arc's side is wider.
    bulge: np.ndarray | None = None  # unit, in the arc's plane, from the chord towards the arc
    bulge_room: float = 0.0  # how far the tube reaches on that side (mm)

    # Cached: the planner asks for them tens of times per piece; a and b are never changed.
    @cached_property
    def length(self) -> float:
        return float(np.linalg.norm(self.b - self.a))

    @cached_property
    def direction(self) -> np.ndarray:
        d = (self.b - self.a) / self.length
        d.setflags(write=False)  # shared by every caller
        return d

    @property
    def start_dir(self) -> np.ndarray:
        """Unit direction of travel where the piece starts."""
        return self.direction

    @property
    def end_dir(self) -> np.ndarray:
        return self.direction

    @property
    def moving(self) -> np.ndarray:
        """Per axis, whether the piece moves along it."""
        return np.abs(self.b - self.a) > ZERO_LENGTH_MM


@dataclass
class ArcPiece(TubeChord):
    """A stretch of a planar circular arc planned as one B-spline whose knot spans each keep
    their control points in a convex region of the arc's band (``arc``); ``radius`` is the
    band's radial half-width. ``length`` is the arc's length, ``direction`` its chord's."""

    arc: ArcBand | None = None

    @cached_property
    def length(self) -> float:
        return self.arc.radius * self.arc.sweep

    @cached_property
    def direction(self) -> np.ndarray:
        d = (self.b - self.a) / float(np.linalg.norm(self.b - self.a))
        d.setflags(write=False)
        return d

    @property
    def start_dir(self) -> np.ndarray:
        return self.arc.tangent(0.0)

    @property
    def end_dir(self) -> np.ndarray:
        return self.arc.tangent(self.arc.sweep)

    @property
    def moving(self) -> np.ndarray:
        return np.abs(self.arc.normal) < 1.0 - 1e-12  # both in-plane axes, however the arc ends


def _arc_bulge(seg: Segment, a, b, dev: float, tol: float):
    """For a chord of a circular arc in its plane: the side the arc bulges to, and the room there.

    Points beyond the chord on that side, up to eta, stay inside the annulus R +- tol and the
    chord's wedge: eta = sqrt((R + tol)^2 - R^2 + (R - dev)^2) - (R - dev).
    """
    radius = float(seg.radius)
    mid = 0.5 * (a + b)
    out = mid - seg.center
    out = out - (out @ seg.normal) * seg.normal
    norm = np.linalg.norm(out)
    if norm <= ZERO_LENGTH_MM or dev <= 0:
        return None, 0.0
    inner = radius - dev
    eta = math.sqrt((radius + tol) ** 2 - radius ** 2 + inner ** 2) - inner
    return out / norm, eta


def _planar_circle(seg: Segment) -> bool:
    return seg.kind == "arc" and getattr(seg, "dr", 1.0) == 0.0 and getattr(seg, "h", 1.0) == 0.0


def _arc_pieces(seg: Segment, tol: float) -> list[ArcPiece]:
    """A planar circular arc in G17, G18 or G19 as equal arc pieces; [] where chords are kept
    (a turned plane, or an arc that one chord already covers)."""
    if not _planar_circle(seg) or np.max(np.abs(seg.normal)) < 1.0 - 1e-12 \
            or len(seg.chord_pieces(ARC_CHORD_SHARE * tol)) < 2:
        return []
    sweep = abs(float(seg.sweep))

    def band(u: float, part: float) -> ArcBand:  # unpinned until the neighbours are known
        start = seg.at(np.array([u]))[0]
        e1 = (start - seg.center) / np.linalg.norm(start - seg.center)
        e2 = seg.at(np.array([u]), 1)[0]
        e2 = e2 - (e2 @ e1) * e1
        return ArcBand(seg.center, float(seg.radius), e1, e2 / np.linalg.norm(e2), part, tol, False)

    inner = band(0.0, sweep).points_needed() - 5  # inner gaps of the whole arc's polygon
    count = max(math.ceil(sweep / ARC_MAX_SWEEP), math.ceil(inner / (ARC_MAX_POINTS - 5)))
    out = []
    for i in range(count):
        a, b = seg.at(np.array([i / count, (i + 1) / count]))
        arc = band(i / count, sweep / count)
        out.append(ArcPiece(a, b, arc.band, seg.feed, False, [(0.0, seg.line)], arc=arc))
    return out


def _chords(seg: Segment, tol: float) -> list[TubeChord]:
    out = []
    share = ARC_CHORD_SHARE if _planar_circle(seg) else CHORD_SHARE
    for cp in seg.chord_pieces(share * tol):
        a, b = seg.at(np.array([cp.u0, cp.u1]))
        if np.linalg.norm(b - a) <= 1e-9:
            continue
        bulge, room = _arc_bulge(seg, a, b, cp.deviation, tol) if _planar_circle(seg) else (None, 0.0)
        out.append(TubeChord(a, b, tol - cp.deviation, seg.feed, seg.kind == "rapid", [(0.0, seg.line)],
                         straight=seg.kind in ("line", "rapid"), bulge=bulge, bulge_room=room))
    return out


def _mergeable(p: TubeChord, q: TubeChord, tol_p: float, tol_q: float) -> bool:
    if isinstance(p, ArcPiece) or isinstance(q, ArcPiece):
        return False
    return p.rapid == q.rapid and p.feed == q.feed and tol_p == tol_q and not p.stop_after


def _merge_runs(pieces: list[TubeChord], tols: list[float]) -> list[TubeChord]:
    """Greedily merge runs whose vertices all lie close to the run's chord."""
    out: list[TubeChord] = []
    i = 0
    while i < len(pieces):
        first = pieces[i]
        tol = tols[i]
        dev_budget = MERGE_SHARE * tol
        best = i
        j = i + 1
        while j < len(pieces) and j - i < MAX_MERGED and _mergeable(pieces[j - 1], pieces[j], tols[j - 1], tols[j]):
            a, b = first.a, pieces[j].b
            chord = b - a
            length = float(np.linalg.norm(chord))
            if length <= 1e-9:
                break
            d = chord / length
            verts = np.array([pieces[k].b for k in range(i, j)])
            rel = verts - a
            along = rel @ d
            perp = np.linalg.norm(rel - np.outer(along, d), axis=1)
            own_dev = max(tol - pieces[k].radius for k in range(i, j + 1))
            # vertices in order along the chord: each stretch of the chord then belongs to one move
            if np.any(np.diff(along) <= 0) or along.min() <= 0 or along.max() >= length \
                    or perp.max() + own_dev > dev_budget:
                break
            best = j
            j += 1
        if best == i:
            out.append(first)
        else:
            a, b = first.a, pieces[best].b
            d = (b - a) / np.linalg.norm(b - a)
            own_dev = max(tol - pieces[k].radius for k in range(i, best + 1))
            rel = np.array([pieces[k].b for k in range(i, best)]) - a
            along = rel @ d
            perp = np.linalg.norm(rel - np.outer(along, d), axis=1)
            marks = [first.marks[0]]
            for k in range(i + 1, best + 1):
                line = pieces[k].marks[0][1]
                if line != marks[-1][1]:
                    marks.append((float(along[k - i - 1]), line))
            last = pieces[best]
            out.append(
                TubeChord(a, b, tol - own_dev - float(perp.max()), first.feed, first.rapid, marks,
                      last.stop_after, last.dwell_after, last.stop_line,
                      straight=all(pieces[k].straight for k in range(i, best + 1))
                      and float(perp.max()) <= COLLINEAR * tol)
            )
        i = best + 1
    return out


def _tangent_jump(prev: Segment, seg: Segment) -> float:
    t0 = prev.at(np.array([1.0]), 1)[0]
    t1 = seg.at(np.array([0.0]), 1)[0]
    n0, n1 = np.linalg.norm(t0), np.linalg.norm(t1)
    if n0 == 0 or n1 == 0:
        return math.pi
    return math.acos(max(-1.0, min(1.0, float(t0 @ t1) / (n0 * n1))))


def build_pieces(program: Program, opts: PlannerOptions) -> list[TubeChord]:
    """The program's motion as tube pieces, in order; the last one ends at rest."""
    pieces: list[TubeChord] = []
    tols: list[float] = []
    prev: Segment | None = None
    for item in program.items:
        if isinstance(item, Segment):
            if item.length <= 1e-9:
                continue
            tol = opts.tolerance_for(item)
            if pieces and prev is not None and not pieces[-1].stop_after:
                turn = _tangent_jump(prev, item)
                exact = PathMode.EXACT_PATH in (prev.control.mode, item.control.mode)
                if (turn > CORNER_ANGLE and exact) or turn >= REVERSAL_ANGLE:
                    pieces[-1].stop_after = True
                    pieces[-1].stop_line = prev.line
            new = _arc_pieces(item, tol) or _chords(item, tol)
            if not new:
                continue
            if item.control.mode is PathMode.EXACT_STOP:
                new[-1].stop_after = True
                new[-1].stop_line = item.line
            pieces.extend(new)
            tols.extend([tol] * len(new))
            prev = item
        elif (isinstance(item, (Dwell, Stop)) or (isinstance(item, Event) and item.code == "M6")) and pieces:
            pieces[-1].stop_after = True  # a tool change stops the machine too
            pieces[-1].stop_line = item.line
            if isinstance(item, Dwell):
                pieces[-1].dwell_after += item.seconds
    if pieces:
        pieces[-1].stop_after = True
    return _mark_flat_axes(_split_lines(_merge_runs(pieces, tols)))


def _split_lines(pieces: list[TubeChord]) -> list[TubeChord]:
    """Every programmed line of at least LINE_SPLIT_MM as LINE_PARTS equal chords with its tube:
    the end parts may use all of it for the blends, the middle keeps to the line. A shorter line
    is all blends: it may use all of its tube (held to the line, the middle point of a 1 mm line
    between two corners pinned the path there: gemini.ngc at 0.01 mm 3.31 -> 3.05 s)."""
    out: list[TubeChord] = []
    for p in pieces:
        if not p.straight or p.length < LINE_SPLIT_MM:
            out.append(replace(p, straight=False) if p.straight else p)
            continue
        cuts = [p.a + (p.b - p.a) * (i / LINE_PARTS) for i in range(LINE_PARTS)] + [p.b]
        part = p.length / LINE_PARTS
        for i in range(LINE_PARTS):
            last = i == LINE_PARTS - 1
            s0, s1 = i * part, (i + 1) * part  # the part's marks: the move it starts in, then the rest
            marks = [(0.0, [m for m in p.marks if m[0] <= s0][-1][1])] + [(d - s0, line) for d, line in p.marks
                                                                          if s0 < d < s1]
            out.append(TubeChord(cuts[i], cuts[i + 1], p.radius, p.feed, p.rapid, marks,
                                 p.stop_after and last, p.dwell_after if last else 0.0,
                                 p.stop_line if last else 0, straight=0 < i < LINE_PARTS - 1))
    return out


def _mark_flat_axes(pieces: list[TubeChord]) -> list[TubeChord]:
    """A planar stretch stays in its plane: no excursion along an axis nobody nearby moves."""
    still = [~p.moving for p in pieces]
    for k, p in enumerate(pieces):
        near = still[max(k - 1, 0): k + 2]
        p.flat = tuple(bool(all(s[ax] for s in near)) for ax in range(3))
        if isinstance(p, ArcPiece):  # a pinned plane axis gives the whole tolerance to the band
            arc = p.arc
            p.arc = ArcBand(arc.center, arc.radius, arc.e1, arc.e2, arc.sweep, arc.tol,
                            bool(np.any(np.abs(arc.normal)[list(p.flat)] > 0.5)))
            p.radius = p.arc.band
    return pieces
