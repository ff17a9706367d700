"""Random LinuxCNC programs for fuzzing and for the rs274 oracle: canned cycles in every
plane and mode, and nests of O-word blocks (if/else, while, do-while, repeat, break,
continue, subroutine calls with arguments). Every program ends with M2."""

from __future__ import annotations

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
