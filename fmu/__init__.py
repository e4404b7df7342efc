"""The gouge layer as FMI 2.0 and FMI 3.0 co-simulation FMUs, and a spring-block loader.

The package is laid out by what binds the model to FMI:

- :mod:`stz_fmu.shared`: what every FMU shares (the core link, the clock, the
  loader's parameters, the model-description, documentation and SSP writers);
- :mod:`stz_fmu.pythonfmu`: the pythonfmu/pythonfmu3 shells, which run the core's
  :class:`stz_core.layer.GougeLayer` inside a Python host
  (``StzGouge.fmu``, ``StzGouge3.fmu``, ``SpringBlockLoader.fmu``);
- :mod:`stz_fmu.native`: the layer and the loader in C99 with the FMI entry points
  once per version (no Python inside; ``stz fmu build --native``);
- :mod:`stz_fmu.hosts`: Python-side masters (fmpy loading, ``stz cosim``);
- :mod:`stz_fmu.build` and :mod:`stz_fmu.cli`: ``stz fmu build`` for both bindings.

The FMUs add no physics: every step is the core's.
"""
