"""Cutter radius compensation G41/G42 (D: tool table radius) and G41.1/G42.1 (D: diameter), in
G17 and G18, as rs274ngc computes it (convert_straight_comp1/2, convert_arc_comp1/2 and the
canon queue of interp_queue.cc).

Everything here is in program units and the plane's coordinates (a, b), with c the axis
normal to it (G17: X Y Z, G18: Z X Y). The last move waits in a queue until the next one
shows the corner: a convex corner gets an arc around it, a concave one moves the queued
move's end to where the tool touches both (or is an error when the tool cannot get in
without gouging). Queued moves become segments when they leave the queue.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from gcodetraj.gcode.modal import BlockError
from gcodetraj.geometry.arc import Arc
from gcodetraj.geometry.line import Line

SMALL = 0.05  # TOLERANCE_CONCAVE_CORNER, radians
TAU = 2.0 * math.pi
HALF_PI = 0.5 * math.pi
LEFT, RIGHT = 1, -1
COMP_AXES = {"G17": (0, 1, 2), "G18": (2, 0, 1)}  # program axes of a, b, c
GOUGE_SLACK = {True: 0.001, False: 0.0254}  # inch / mm, find_turn growth allowed in a corner


def find_turn(x1, y1, cx, cy, turn: int, x2, y2) -> float:
    """Signed angle an arc of ``turn`` sweeps from (x1, y1) to (x2, y2) about (cx, cy)."""
    if turn == 0:
        return 0.0
    alpha = math.atan2(y1 - cy, x1 - cx)
    beta = math.atan2(y2 - cy, x2 - cx)
    if turn > 0:
        if beta <= alpha:
            beta += TAU
        return beta - alpha + (turn - 1) * TAU
    if alpha <= beta:
        alpha += TAU
    return beta - alpha + (turn + 1) * TAU


def _inside(side: int, turn: int) -> bool:
    """TOOL_INSIDE_ARC: the tool runs on the inside of this arc."""
    return (side == LEFT and turn > 0) or (side == RIGHT and turn < 0)


@dataclass
class Queued:
    kind: str  # "rapid", "line" or "arc"
    line: int
    end: list  # [a, b], moved by the next move's corner
    c: float  # end along the normal axis
    direction: tuple = (0.0, 0.0)  # lines: the programmed direction (gouge check)
    center: tuple = (0.0, 0.0)  # arcs
    turn: int = 0
    sweep: float = 0.0  # arcs: find_turn when queued (0: never checked)
    feed: float = math.inf  # mm/s
    control: object = None
    at: int = 0  # index in the program's items where it belongs


class CutterComp:
    """One interpreter's compensation state; ``interp`` gives units, offsets and items."""

    def __init__(self, interp):
        self.interp = interp
        self.side: int | None = None
        self.radius = 0.0
        self.first = True
        self.program = [0.0, 0.0, 0.0]  # the programmed point, a b c
        self.current = [0.0, 0.0, 0.0]  # the tool's point, a b c
        self.queue: list[Queued] = []
        self.endpoint: tuple | None = None  # where the queued moves start
        self.plane = "G17"
        self.orientation = 0  # a lathe tool's (tool table Q): where its origin is from the nose
        self.active = False
        self.out = (0.0, 0.0, 0.0)  # machine point where the last segment given out ends

    def _set(self, side: int | None, radius: float = 0.0) -> None:
        self.side, self.radius, self.first = side, radius, True
        self.active = side is not None and radius > 0.0  # moves go through here

    # ---- switching ---------------------------------------------------------------------

    def on(self, side: int, radius: float, plane: str, col: int, orientation: int = 0) -> None:
        if plane not in COMP_AXES:
            raise BlockError("Cutter radius compensation allowed only in XY, XZ planes", col)
        if self.side is not None:
            raise BlockError("Cannot turn cutter radius comp on when already on", col)
        if radius < 0.0:  # a negative radius means the other side
            radius, side = -radius, -side
        self.plane, self.orientation = plane, orientation
        self._set(side, radius)

    def off(self) -> bool:
        """G40: flush at the tool's point; True if the next move is the exit move."""
        exits = self.active and not self.first
        if exits:
            self.flush_at(self.current[0], self.current[1])
        self._set(None)
        return exits

    def reset(self) -> None:
        """M2, M30, M60: compensation off without an exit move."""
        self._set(None)

    def start(self, program_xyz) -> None:
        """The first move after G41/G42 starts where the tool is: there, programmed = actual."""
        a, b, c = COMP_AXES[self.plane]
        self.program = [program_xyz[a], program_xyz[b], program_xyz[c]]
        self.current = list(self.program)

    # ---- moves -------------------------------------------------------------------------

    def straight(self, kind: str, end_xyz, line: int, feed: float, control, col: int) -> None:
        ia, ib, ic = COMP_AXES[self.plane]
        px, py, pz = end_xyz[ia], end_xyz[ib], end_xyz[ic]
        if self.first:
            self._straight_entry(kind, px, py, pz, line, feed, control, col)
        else:
            self._straight_next(kind, px, py, pz, line, feed, control, col)
        self.program = [px, py, pz]

    def _straight_entry(self, kind, px, py, pz, line, feed, control, col):
        cx, cy, _ = self.current
        r = self.radius
        if math.hypot(px - cx, py - cy) <= r:
            raise BlockError("Length of cutter compensation entry move is not greater than the "
                             "tool radius", col)
        alpha = math.atan2(py - cy, px - cx) + (HALF_PI if self.side == LEFT else -HALF_PI)
        end = [px + r * math.cos(alpha), py + r * math.sin(alpha)]
        self.endpoint = (cx, cy)
        self._enqueue(Queued(kind, line, end, pz, (math.cos(alpha), math.sin(alpha)), feed=feed,
                             control=control))
        self.first = False
        self.current = [end[0], end[1], pz]

    def _straight_next(self, kind, px, py, pz, line, feed, control, col):
        cx, cy, cz = self.current
        opx, opy, _ = self.program
        if px == opx and py == opy:  # no motion in the plane
            self._enqueue(Queued(kind, line, [cx, cy], pz, (0.0, 0.0), feed=feed, control=control))
            self.current = [cx, cy, pz]
            return
        side, r = self.side, self.radius
        theta = math.atan2(cy - opy, cx - opx)
        alpha = math.atan2(py - opy, px - opx)
        if side == LEFT:
            if theta < alpha:
                theta += TAU
            beta, gamma = theta - alpha - HALF_PI, HALF_PI
        else:
            if alpha < theta:
                alpha += TAU
            beta, gamma = alpha - theta - HALF_PI, -HALF_PI
        end_x, end_y = px + r * math.cos(alpha + gamma), py + r * math.sin(alpha + gamma)
        mid_x, mid_y = opx + r * math.cos(alpha + gamma), opy + r * math.sin(alpha + gamma)
        front = self.queue[0] if self.queue else None
        concave = beta < -SMALL or beta > math.pi + SMALL or (
            beta > math.pi - SMALL and front is not None and front.kind == "arc"
            and ((side == RIGHT and front.turn > 0) or (side == LEFT and front.turn < 0)))
        if not concave and beta > SMALL:  # convex: round the corner
            self.flush_at(cx, cy)
            if kind == "line":
                self._enqueue(Queued("arc", line, [mid_x, mid_y], cz, center=(opx, opy),
                                     turn=-1 if side == LEFT else 1, feed=feed, control=control))
            else:
                self._enqueue(Queued(kind, line, [mid_x, mid_y], cz, feed=feed, control=control))
            self.dequeue()
            self.endpoint = (mid_x, mid_y)
        elif concave:
            if front is None or front.kind != "arc":
                half = (beta + math.pi) / 2.0
                if half == 0.0:
                    raise BlockError("Zero degree inside corner is invalid for cutter "
                                     "compensation", col)
                retreat = r / math.tan(half)
                self.flush_at(cx + retreat * math.cos(theta + gamma),
                              cy + retreat * math.sin(theta + gamma), col)
            else:
                self.flush_at(*self._line_after_arc(front, px, py, opx, opy, col), col)
        else:
            self.dequeue()
            self.endpoint = (cx, cy)
        self._enqueue(Queued(kind, line, [end_x, end_y], pz, (px - opx, py - opy), feed=feed,
                             control=control))
        self.current = [end_x, end_y, pz]

    def _line_after_arc(self, prev: Queued, px, py, opx, opy, col):
        """Where the tool leaves a queued arc into a concave corner with a line."""
        side, r = self.side, self.radius
        old = math.hypot(prev.center[1] - prev.end[1], prev.center[0] - prev.end[0])
        base = math.atan2(py - opy, px - opx)
        theta = base + HALF_PI if prev.turn > 0 else base - HALF_PI
        phi = math.atan2(prev.center[1] - opy, prev.center[0] - opx)
        inside = _inside(side, prev.turn)
        uncomp = old + r if inside else old - r
        d = uncomp * math.cos(theta - phi)
        ratio = (d - r if inside else d + r) / old
        if not -1.0 <= ratio <= 1.0:
            raise BlockError("Arc to straight motion makes a corner the compensated tool can't "
                             "fit in without gouging", col)
        sign = -1.0 if (prev.turn > 0) == inside else 1.0
        angle = sign * math.acos(ratio) + theta + math.pi
        return prev.center[0] + old * math.cos(angle), prev.center[1] + old * math.sin(angle)

    def arc(self, clockwise: bool, end_xyz, center_ab, turn: int, line: int, feed: float,
            control, col: int) -> None:
        """An arc programmed from the programmed point with this centre (program units)."""
        ia, ib, ic = COMP_AXES[self.plane]
        ex, ey, ez = end_xyz[ia], end_xyz[ib], end_xyz[ic]
        if self.first:
            self._arc_entry(clockwise, ex, ey, ez, center_ab, turn, line, feed, control, col)
        else:
            self._arc_next(clockwise, ex, ey, ez, center_ab, turn, line, feed, control, col)
        self.program = [ex, ey, ez]

    def _arc_entry(self, clockwise, ex, ey, ez, center, turn, line, feed, control, col):
        cx, cy, _ = self.current
        side, r = self.side, self.radius
        if math.hypot(ex - cx, ey - cy) <= r:
            raise BlockError("Radius of cutter compensation entry arc is not greater than the "
                             "tool radius", col)
        arc_radius = math.hypot(center[0] - cx, center[1] - cy)
        if arc_radius <= r and _inside(side, turn):
            raise BlockError("Tool radius not less than arc radius with comp", col)
        if _inside(side, turn):
            gamma = math.atan2(center[1] - ey, center[0] - ex)
        else:
            gamma = math.atan2(ey - center[1], ex - center[0])
        self.first = False
        end = [ex + r * math.cos(gamma), ey + r * math.sin(gamma)]
        # the new centre: on the line from the end through the old centre, equally far from
        # the start and the end
        b_len = math.hypot(cy - end[1], cx - end[0]) / 2.0
        ab = math.atan2(center[1] - end[1], center[0] - end[0])
        a_ang = math.atan2(cy - end[1], cx - end[0]) - ab
        if abs(math.cos(a_ang)) < 1e-4:
            raise BlockError("Tool radius not less than arc radius with comp", col)
        c_len = b_len / math.cos(a_ang)
        new_center = (end[0] + c_len * math.cos(ab), end[1] + c_len * math.sin(ab))
        if self.orientation not in (0, 9):  # a lathe tool first moves its origin to the start
            self._enqueue(Queued("line", line, [cx, cy], self.current[2], feed=feed,
                                 control=control))
            self.endpoint = (cx, cy)
        self._enqueue(Queued("arc", line, end, ez, center=new_center, turn=turn,
                             sweep=find_turn(cx, cy, *new_center, turn, *end), feed=feed,
                             control=control))
        self.current = [end[0], end[1], ez]

    def _arc_next(self, clockwise, ex, ey, ez, center, turn, line, feed, control, col):
        opx, opy, _ = self.program
        cx, cy, cz = self.current
        side, r = self.side, self.radius
        arc_radius = math.hypot(center[0] - ex, center[1] - ey)
        theta = math.atan2(cy - opy, cx - opx)
        theta = theta - HALF_PI if side == LEFT else theta + HALF_PI
        delta = math.atan2(center[1] - opy, center[0] - opx)
        alpha = delta + HALF_PI if clockwise else delta - HALF_PI
        beta = theta - alpha if side == LEFT else alpha - theta
        if beta > 1.5 * math.pi:
            beta -= TAU
        elif beta < -HALF_PI:
            beta += TAU
        if (side == LEFT) != clockwise:  # the tool inside the arc
            gamma = math.atan2(center[1] - ey, center[0] - ex)
            if arc_radius <= r:
                raise BlockError("Tool radius not less than arc radius with comp", col)
        else:
            gamma = math.atan2(ey - center[1], ex - center[0])
            delta += math.pi
        new_end = [ex + r * math.cos(gamma), ey + r * math.sin(gamma)]
        sweep = find_turn(opx, opy, center[0], center[1], turn, ex, ey)
        main = Queued("arc", line, new_end, ez, center=tuple(center), turn=turn, sweep=sweep,
                      feed=feed, control=control)
        front = self.queue[0] if self.queue else None
        if beta < -SMALL or beta > math.pi + SMALL or (
                abs(beta - math.pi) < SMALL and not _inside(side, turn)):  # concave
            if front is None or front.kind != "arc":
                self.flush_at(*self._arc_after_line(theta, beta, center, arc_radius, turn, col),
                              col)
            else:
                self.flush_at(*self._arc_after_arc(front, center, arc_radius, turn, col), col)
            self._enqueue(main)
        elif beta > SMALL:  # convex: an arc around the corner, then the arc
            mid = (opx + r * math.cos(delta), opy + r * math.sin(delta))
            self.dequeue()
            self._enqueue(Queued("arc", line, list(mid), cz, center=(opx, opy),
                                 turn=-1 if side == LEFT else 1, feed=feed, control=control))
            self.dequeue()
            self.endpoint = mid
            self._enqueue(main)
        else:
            self.dequeue()
            self.endpoint = (cx, cy)
            self._enqueue(main)
        self.current = [new_end[0], new_end[1], ez]

    def _arc_after_line(self, theta, beta, center, arc_radius, turn, col):
        r = self.radius
        across = arc_radius * math.sin(beta - HALF_PI)
        if _inside(self.side, turn):
            reach = arc_radius - r
            ratio = (across + r) / reach
            angle = None if not -1 <= ratio <= 1 else (
                theta + math.asin(ratio) if turn > 0 else theta - math.asin(ratio))
        else:
            reach = arc_radius + r
            ratio = (across - r) / reach
            angle = None if not -1 <= ratio <= 1 else (
                theta + math.pi - math.asin(ratio) if turn > 0 else theta + math.pi + math.asin(ratio))
        if angle is None:
            raise BlockError("Arc move in concave corner cannot be reached by the tool without "
                             "gouging", col)
        return center[0] + reach * math.cos(angle), center[1] + reach * math.sin(angle)

    def _arc_after_arc(self, prev: Queued, center, arc_radius, turn, col):
        r = self.radius
        old = math.hypot(prev.center[1] - prev.end[1], prev.center[0] - prev.end[0])
        new = arc_radius - r if _inside(self.side, turn) else arc_radius + r
        apart = math.hypot(prev.center[1] - center[1], prev.center[0] - center[0])
        if old == 0 or apart == 0:
            raise BlockError("Arc to arc motion is invalid because the arcs have the same "
                             "center", col)
        a = (old * old + apart * apart - new * new) / (2 * old * apart)
        if not -1.0 <= a <= 1.0:
            raise BlockError("Arc to arc motion makes a corner the compensated tool can't fit "
                             "in without gouging", col)
        pull = math.acos(a)
        toward = math.atan2(center[1] - prev.center[1], center[0] - prev.center[0])
        plus = (turn > 0) == _inside(self.side, prev.turn)
        direction = toward + pull if plus else toward - pull
        return prev.center[0] + old * math.cos(direction), prev.center[1] + old * math.sin(direction)

    # ---- the queue ---------------------------------------------------------------------

    def _enqueue(self, q: Queued) -> None:
        q.at = len(self.interp.items)
        self.queue.append(q)

    def flush_at(self, x: float, y: float, col: int = 0) -> None:
        """move_endpoint_and_flush: the queued moves end at (x, y), then leave the queue."""
        inch = self.interp.inch
        for q in self.queue:
            if q.kind == "arc":
                r1 = math.hypot(q.end[0] - q.center[0], q.end[1] - q.center[1])
                r2 = math.hypot(x - q.center[0], y - q.center[1])
                grown = find_turn(*self.endpoint, *q.center, q.turn, x, y) \
                    if self.endpoint is not None else 0.0
                if abs(r1 - r2) > 0.01:
                    raise BlockError("cutter compensation made an arc whose radii differ "
                                     f"(r1 {r1:.4f}, r2 {r2:.4f})", col)
                if q.sweep != 0.0 and self.endpoint is not None and \
                        abs(grown) > abs(q.sweep) + GOUGE_SLACK[inch]:
                    raise BlockError("Arc move in concave corner cannot be reached by the tool "
                                     "without gouging", col)
            elif self.endpoint is not None:
                dot = q.direction[0] * (x - self.endpoint[0]) + q.direction[1] * (y - self.endpoint[1])
                if dot < 0:
                    what = "Straight traverse" if q.kind == "rapid" else "Straight feed"
                    raise BlockError(f"{what} in concave corner cannot be reached by the tool "
                                     "without gouging", col)
            q.end = [x, y]
        self.dequeue()
        self.endpoint = (x, y)

    def dequeue(self) -> None:
        """The queued moves become segments, each in its place among the program's items."""
        self.endpoint = None
        interp = self.interp
        shift = 0
        for q in self.queue:
            seg = self._segment(q)
            if seg is not None:
                interp.items.insert(q.at + shift, seg)
                shift += 1
        self.queue.clear()

    def _lathe_origin(self, a: float, b: float) -> tuple[float, float]:
        """latheorigin_z/_x: a lathe tool's origin is off its nose centre by the radius."""
        o, r = self.orientation, self.radius
        if self.plane != "G18" or o in (0, 9):
            return a, b
        a += -r if o in (2, 7, 3) else r if o in (1, 5, 4) else 0.0  # Z
        b += -r if o in (2, 6, 1) else r if o in (3, 8, 4) else 0.0  # X
        return a, b

    def _segment(self, q: Queued):
        interp = self.interp
        ia, ib, ic = COMP_AXES[self.plane]
        s = interp.scale
        p = [0.0, 0.0, 0.0]
        ea, eb = self._lathe_origin(*q.end)
        p[ia], p[ib], p[ic] = ea * s, eb * s, q.c * s
        start, end = self.out, interp.offsets.to_machine(p)
        self.out = end
        if q.kind != "arc":
            return Line(start, end, q.line, q.feed, q.control, q.kind) if end != start else None
        # an arc that ends where it starts is a full turn, as in LinuxCNC's ARC_FEED
        c = [0.0, 0.0, 0.0]
        ca, cb = self._lathe_origin(*q.center)
        c[ia], c[ib], c[ic] = ca * s, cb * s, 0.0  # the arc takes the start's normal coordinate
        center = interp.offsets.to_machine(c)
        return Arc.from_rotation(start, end, center, self.plane, q.turn, q.line, q.feed, q.control,
                                 interp.offsets.plane_turn(self.plane))
