"""The pythonfmu (FMI 2.0) and pythonfmu3 (FMI 3.0) shells: the slaves that run
inside a Python host, with the FMI state machine, refusals and FMU state written
once in :mod:`.shell_base` and bound to each FMI version by :mod:`.shell` and
:mod:`.shell3`.  These modules, with :mod:`stz_fmu.shared`'s clock and loader
parameters, are what a pythonfmu FMU vendors."""
