"""The gouge layer as an FMI 2.0 co-simulation FMU, and a spring-block loader.

``fmu.build`` packages :mod:`fmu.gouge_slave` (``StzGouge.fmu``) and
:mod:`fmu.loader_slave` (``SpringBlockLoader.fmu``) with pythonfmu, together
with a private copy of the core; ``fmu.cosim`` couples the two through fmpy;
``fmu.ssp`` writes the SSP system of the pair.  Both slaves share their FMI
side (variables, state machine, refusals, clock, state format), :mod:`fmu.shell`,
and keep only their models.  The FMU adds no physics: every step is one
:meth:`stz_core.layer.GougeLayer.advance`.

This module imports nothing heavy, so that the vendored copy inside an FMU
stays cheap to load.
"""
