"""Sample a trajectory at the servo period and write tables and reports."""
