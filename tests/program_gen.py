"""Random LinuxCNC programs for fuzzing and for the rs274 oracle: canned cycles in every
plane and mode, and nests of O-word blocks (if/else, while, do-while, repeat, break,
continue, subroutine calls with arguments). Every program ends with M2."""

from __future__ import annotations

import math
import random

DRILL_CYCLES = ("G81", "G82", "G83", "G73", "G85", "G89", "G86")


def cycle_program(rng: random.Random) -> str:
    """Drilling in a random plane, distance mode and retract mode, with repeats."""
    plane = rng.choice(("G17", "G18", "G19"))
    axes = {"G17": "XYZ", "G18": "ZXY", "G19": "YZX"}[plane]  # in-plane a, b; drilling axis
    lines = [f"G21 {plane} G90 F{rng.randint(50, 500)}", "S1000 M3",
             f"G0 X{rng.randint(-5, 5)} Y{rng.randint(-5, 5)} Z{rng.randint(-5, 5)}"]
    for _ in range(rng.randint(1, 6)):
        code = rng.choice(DRILL_CYCLES + ("G84",) if plane == "G17" else DRILL_CYCLES)
        retract = rng.choice(("G98", "G99"))
        incremental = rng.random() < 0.4
        a, b = rng.randint(-20, 20) / 2, rng.randint(-20, 20) / 2
        words = [f"{axes[0]}{a}", f"{axes[1]}{b}"]
        if incremental:
            r = rng.randint(-4, 6) / 2
            depth = -rng.randint(1, 12) / 2
            repeat = f" L{rng.randint(1, 3)}"
            head = "G91"
        else:
            depth = rng.randint(-10, 4) / 2
            r = depth + rng.randint(0, 12) / 2
            repeat = ""
            head = "G90"
        words += [f"{axes[2]}{depth}", f"R{r}"]
        if code in ("G82", "G86", "G89"):
            words.append(f"P{rng.choice((0, 0.5))}")
        if code in ("G83", "G73"):
            words.append(f"Q{rng.choice((0.7, 1.5, 3))}")
        lines.append(f"{head} {retract} {code} {' '.join(words)}{repeat}")
        for _ in range(rng.randint(0, 2)):  # modal repeats at other places
            lines.append(f"{axes[0]}{rng.randint(-20, 20) / 2}")
        lines.append("G80")
        if rng.random() < 0.5:
            lines.append(f"G90 G0 {axes[2]}{rng.randint(0, 8)}")
    lines += ["M5", "M2"]
    return "\n".join(lines) + "\n"


class _Nest:
    def __init__(self, rng: random.Random):
        self.rng = rng
        self.label = 100
        self.subs: list[str] = []
        self.jumps = ("break", "continue")

    def next_label(self) -> int:
        self.label += 1
        return self.label

    def body(self, depth: int, loops: list[int]) -> list[str]:
        rng = self.rng
        out = []
        for _ in range(rng.randint(1, 4)):
            kind = rng.choice(("move", "move", "set", "if", "while", "repeat", "do", "call",
                               "break"))
            if depth <= 0 and kind not in ("move", "set", "break"):
                kind = "move"
            n = self.next_label()
            if kind == "move":
                out.append(f"G1 X[#<_x> + {rng.randint(-3, 3)}] Y[#<_y> + {rng.randint(-3, 3)}]")
            elif kind == "set":
                out.append(f"#<_k> = [#<_k> + {rng.randint(1, 3)}]")
            elif kind == "break" and loops and self.jumps:
                loop = rng.choice(loops)
                out += [f"o{n} if [#<_k> GT {rng.randint(0, 20)}]",
                        f"  o{loop} {rng.choice(self.jumps)}", f"o{n} endif"]
            elif kind == "if":
                out += [f"o{n} if [#<_k> MOD 3 EQ {rng.randint(0, 2)}]",
                        *self.body(depth - 1, loops)]
                if rng.random() < 0.5:
                    out += [f"o{n} elseif [#<_k> GT {rng.randint(0, 9)}]", *self.body(depth - 1, loops)]
                if rng.random() < 0.5:
                    out += [f"o{n} else", *self.body(depth - 1, loops)]
                out.append(f"o{n} endif")
            elif kind == "while":
                out += [f"#<_w{n}> = 0", f"o{n} while [#<_w{n}> LT {rng.randint(0, 3)}]",
                        f"  #<_w{n}> = [#<_w{n}> + 1]", *self.body(depth - 1, loops + [n]),
                        f"o{n} endwhile"]
            elif kind == "repeat":
                out += [f"o{n} repeat [{rng.randint(0, 3)}]", *self.body(depth - 1, loops),
                        f"o{n} endrepeat"]
            elif kind == "do":
                out += [f"#<_d{n}> = 0", f"o{n} do", f"  #<_d{n}> = [#<_d{n}> + 1]",
                        *self.body(depth - 1, loops + [n]), f"o{n} while [#<_d{n}> LT {rng.randint(1, 3)}]"]
            elif kind == "call":
                name = f"s{n}"
                self.subs += [f"o<{name}> sub", "  G1 X[#<_x> + #1] Y[#<_y> - #2]",
                              *self.body(depth - 2, []), f"o<{name}> endsub"]
                out.append(f"o<{name}> call [{rng.randint(-2, 2)}] [{rng.randint(-2, 2)}]")
        return out


def oword_program(rng: random.Random, depth: int = 3, jumps=("break", "continue")) -> str:
    """``jumps=()`` leaves out break and continue: rs274 2.9 (Debian's) keeps a stale flag
    after them (it runs nothing after a while loop whose last pass ended in 'continue', and
    skips lines after a 'break' later on); the corpus's LinuxCNC tests them (do-while-break,
    oword-bug315)."""
    nest = _Nest(rng)
    nest.jumps = jumps
    main = nest.body(depth, [])
    lines = ["G21 G17 G90 F600", "#<_k> = 0", "G0 X0 Y0 Z1", *nest.subs, *main, "M2"]
    return "\n".join(lines) + "\n"


def comp_program(rng: random.Random) -> str:
    """A random path of lines and R arcs under G41.1/G42.1 (random diameter), with an entry
    and an exit move; often one that the tool cannot follow without gouging."""
    side = rng.choice(("G41.1", "G42.1"))
    lines = ["G21 G17 G90 F500", "G0 X-20 Y-20 Z1", f"{side} D{rng.choice((0.5, 1, 2, 4))}",
             "G1 X0 Y0"]
    x = y = 0.0
    for _ in range(rng.randint(2, 8)):
        nx, ny = rng.randint(-8, 8) * 2.5, rng.randint(-8, 8) * 2.5
        if (nx, ny) == (x, y):
            continue
        if rng.random() < 0.4:
            half = ((nx - x) ** 2 + (ny - y) ** 2) ** 0.5 / 2
            radius = round(half * rng.choice((1.01, 1.5, 3)), 4) * rng.choice((1, -1))
            lines.append(f"{rng.choice(('G2', 'G3'))} X{nx} Y{ny} R{radius}")
        else:
            lines.append(f"G1 X{nx} Y{ny}")
        x, y = nx, ny
    lines += ["G40", "G1 X40 Y40", "M2"]
    return "\n".join(lines) + "\n"


def polar_program(rng: random.Random) -> str:
    """Moves by @ (distance) and ^ (angle) in G90 and G91, mixed with X/Y moves, R arcs to
    polar end points, drilling at polar positions (G90, and G91 with L repeats), in a work
    system that is offset, rotated (G10 L2 R) and shifted by G92, in mm or inches."""
    units = rng.choice(("G20", "G21"))
    lines = [f"{units} G17 G90 {rng.choice(('G98', 'G99'))} F{rng.randint(5, 50)}",
             f"G10 L2 P1 X{rng.randint(-3, 3)} Y{rng.randint(-3, 3)} R{rng.choice((0, 30, -45, 90))}",
             f"G0 X{rng.randint(1, 5)} Y{rng.randint(1, 5)} Z1"]
    if rng.random() < 0.3:
        lines.append(f"G92 X{rng.randint(-2, 2)} Y{rng.randint(-2, 2)}")
    lines.append("G0 X3 Y2")  # away from the origin, for the G91 moves
    x, y = 3.0, 2.0
    for _ in range(rng.randint(3, 10)):
        kind = rng.random()
        if kind < 0.15:
            x, y = rng.randint(1, 6) * rng.choice((1, -1)), rng.randint(1, 6)
            lines.append(f"G90 G1 X{x} Y{y}")
            continue
        incremental = rng.random() < 0.5
        # a turn by whole circles or a stretch by 0 would move by rounding errors only
        radius = rng.choice([n / 8 for n in range(-40, 41) if n])
        angle = rng.choice([n * 5 for n in range(-71, 72) if n % 72])
        words = rng.choice((("@", "^"), ("@",), ("^",)))
        text = " ".join(f"{w}{radius if w == '@' else angle}" for w in words)
        r0, t0 = math.hypot(x, y), math.atan2(y, x)
        if incremental:
            r1 = r0 + radius if "@" in words else r0
            t1 = t0 + math.radians(angle) if "^" in words else t0
        else:
            r1 = radius if "@" in words else r0
            t1 = math.radians(angle) if "^" in words else t0
        nx, ny = r1 * math.cos(t1), r1 * math.sin(t1)
        if math.hypot(nx, ny) < 0.5 or math.hypot(nx - x, ny - y) < 0.01:
            continue  # G91 polar moves from the origin are an error; no moves by rounding
        head = "G91" if incremental else "G90"
        chord = math.hypot(nx - x, ny - y)
        if kind < 0.4 and chord > 0.1:
            arc_r = round(chord / 2 * rng.choice((1.2, 2, 4)), 4) * rng.choice((1, -1))
            lines.append(f"{head} {rng.choice(('G2', 'G3'))} {text} R{arc_r}")
        elif kind < 0.55:
            repeats = rng.randint(1, 3) if incremental else 1
            lines += [f"{head} G81 {text} Z-1 R0.5 L{repeats}", "G80", "G90 G0 Z1"]
            if incremental:  # each repeat moves on by the polar words (gcode/polar.py)
                for _ in range(repeats - 1):
                    r1 = math.hypot(nx, ny) + (radius if "@" in words else 0.0)
                    t1 = math.atan2(ny, nx) + (math.radians(angle) if "^" in words else 0.0)
                    nx, ny = r1 * math.cos(t1), r1 * math.sin(t1)
                if math.hypot(nx, ny) < 0.5:
                    lines += ["G90 G0 X3 Y2"]
                    nx, ny = 3.0, 2.0
        else:
            lines.append(f"{head} {rng.choice(('G0', 'G1'))} {text}"
                         + (f" Z{rng.randint(-2, 2)}" if rng.random() < 0.3 else ""))
        x, y = nx, ny
    lines += ["G90", "M2"]
    return "\n".join(lines) + "\n"


def rotated_arc_program(rng: random.Random) -> str:
    """G18 and G19 arcs (centre and radius format, helices, extra turns, G90/G91, G90.1 and
    G91.1) in a coordinate system offset and rotated by G10 L2 R, in mm or inches."""
    units = rng.choice(("G20", "G21"))
    angle = rng.choice((30, -45, 60, 90, 137.5, -170))
    lines = [f"{units} G90 G90.1 F{rng.randint(5, 50)}",
             f"G10 L2 P1 X{rng.randint(-3, 3)} Y{rng.randint(-3, 3)} R{angle}",
             f"G0 X{rng.randint(-3, 3)} Y{rng.randint(-3, 3)} Z{rng.randint(-3, 3)}"]
    p = {"X": 0.0, "Y": 0.0, "Z": 0.0}  # program position, read back from the G0 above
    for word in lines[-1].split()[1:]:
        p[word[0]] = float(word[1:])
    for _ in range(rng.randint(2, 8)):
        plane = rng.choice(("G18", "G19"))
        a, b, n = {"G18": ("Z", "X", "Y"), "G19": ("Y", "Z", "X")}[plane]
        centre_words = {"G18": ("K", "I"), "G19": ("J", "K")}[plane]
        radius = rng.randint(2, 12) / 4
        start_angle = rng.uniform(-math.pi, math.pi)
        ca = p[a] - radius * math.cos(start_angle)
        cb = p[b] - radius * math.sin(start_angle)
        end_angle = start_angle + rng.uniform(-3, 3)
        end = {a: round(ca + radius * math.cos(end_angle), 4),
               b: round(cb + radius * math.sin(end_angle), 4)}
        if rng.random() < 0.3:
            end[n] = p[n] + rng.randint(-4, 4) / 2  # a helix along the normal axis
        code = rng.choice(("G2", "G3"))
        incremental = rng.random() < 0.3
        words = [f"{k}{round(v - p[k], 4) if incremental else v}" for k, v in end.items()]
        chord = math.hypot(end[a] - p[a], end[b] - p[b])
        if rng.random() < 0.3 and chord > 0.05:
            words.append(f"R{round(chord / 2 * rng.choice((1.1, 2.0)), 4)}")
        else:
            relative = rng.random() < 0.5
            words += [f"{centre_words[0]}{round(ca - p[a], 4) if relative else round(ca, 4)}",
                      f"{centre_words[1]}{round(cb - p[b], 4) if relative else round(cb, 4)}"]
            lines.append("G91.1" if relative else "G90.1")
            if rng.random() < 0.2:
                words.append("P2")
        lines.append(f"{plane} {'G91' if incremental else 'G90'} {code} {' '.join(words)}")
        p.update(end)
        if rng.random() < 0.3:
            lines.append(f"G90 G1 Y{p['Y'] + 1}")  # a straight move in the rotated system
            p["Y"] += 1
    lines += ["G90 G17", "M2"]
    return "\n".join(lines) + "\n"
