"""`gcodetraj simulate`: how the machine's feed drives follow a setpoint table.

params.py the ``[drive]`` section (pydantic); model.py one axis's drive as sampled state space
(zero-order hold) and the stability check of its loop; integrate.py the time loop; outputs.py
the actual-positions table and the report; plot.py the figures (matplotlib, only when asked).
The entry call is gcodetraj.api.simulate_program.
"""
