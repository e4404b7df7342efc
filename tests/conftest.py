"""Fixtures shared across test modules."""

from fmu_fixtures import fmus  # noqa: F401  (the session-wide FMU build)
