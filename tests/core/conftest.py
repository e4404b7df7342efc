"""Tests of the core (stz_core): they need only the core's own dependencies.

Nothing here imports the FMU, the service or the reports, so `python -m pytest
tests/core` runs on an install of the core alone (`pip install .`); the few CLI
tests of commands that live in other layers (`stz fmu`, `stz report`) say so by
importing those layers inside the test.
"""
