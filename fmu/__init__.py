"""The gouge layer as FMI 2.0 and FMI 3.0 co-simulation FMUs, and a spring-block loader.

``fmu.build`` packages :mod:`fmu.gouge_slave` (``StzGouge.fmu``) and
:mod:`fmu.loader_slave` (``SpringBlockLoader.fmu``) with pythonfmu, and
:mod:`fmu.gouge_slave3` (``StzGouge3.fmu``, FMI 3.0) with pythonfmu3, each
together with a private copy of the core; ``fmu.cosim`` couples the first two
through fmpy; ``fmu.ssp`` writes the SSP system of the pair.  All slaves share
their FMI side (variables, state machine, refusals, clock, state format),
:mod:`fmu.shell_base` (bound to pythonfmu by :mod:`fmu.shell` and to
pythonfmu3 by :mod:`fmu.shell3`), and keep only their models; both gouge
units share :mod:`fmu.gouge_model`.  The FMU adds no physics: every step is one
:meth:`stz_core.layer.GougeLayer.advance`.

This module imports nothing heavy, so that the vendored copy inside an FMU
stays cheap to load.
"""
