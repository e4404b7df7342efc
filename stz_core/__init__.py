"""Kothari-Elbanna STZ model of a sheared granular gouge layer."""
