"""Tests of the reports (reports/): the claims criteria on synthetic series, the
claims table, the committed report against the current code, and a quick report."""
