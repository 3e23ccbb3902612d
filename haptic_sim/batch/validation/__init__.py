"""``haptic-sim validate``: cross-validation of the two plants of each device, the MuJoCo
one and the analytic one (``device.backend``), on the cases of cases.py, run in pairs on the
sweep's process pool (run.py), compared metric by metric (compare.py) and written to
docs/validation.md (page.py)."""
