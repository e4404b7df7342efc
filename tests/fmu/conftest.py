"""Tests of the FMUs (fmu/): they need the `fmu` extra (pythonfmu, fmpy) and, for the
second importer, libcosimpy. The FMUs are built once per session from the working
tree (fmu_fixtures.py beside this file)."""

from fmu_fixtures import fmus  # noqa: F401  (the session-wide FMU build)
