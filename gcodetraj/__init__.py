"""gcodetraj: compile CNC G-code into time-optimal, jerk-limited setpoint tables."""

import os

# IPOPT's linear solver (MUMPS) runs its BLAS on OpenMP threads, read when casadi first loads
# IPOPT. On our NLPs they only contend: the polish of the OMG-tools pocket at 0.2 mm took 5.1 s of wall and
# 11.5 s of CPU with two threads on two cores, 3.3 s and 3.3 s with one. A user's setting wins.
os.environ.setdefault("OMP_NUM_THREADS", "1")

__version__ = "0.1.0"
