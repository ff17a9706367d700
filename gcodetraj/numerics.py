"""Named numerical tolerances: what each small number guards against.

Relative unless a unit is given. Tuning constants of one algorithm stay beside it, with the
measurement that set them; these are the ones shared across modules.
"""

ROUNDING = 1e-12  # float rounding of a closed-form value: the slack a certified bound carries
CHECK_SLACK = 1e-9  # exact checks after a solve: rounding only, never a solver's own tolerance
TINY = 1e-300  # floor of a scale or denominator that may be exactly zero
ZERO_LENGTH_MM = 1e-12  # a move shorter than this has no direction
