"""gcodetraj: compile CNC G-code into time-optimal, jerk-limited setpoint tables."""

__version__ = "0.1.0"
