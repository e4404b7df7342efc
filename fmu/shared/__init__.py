"""What every FMU of the project shares, whatever binds it to FMI: the link to the
core (:mod:`._core`), the communication-point clock, the loader's parameter
registry, and the writers of the model description, the documentation page and
the SSP system (read from the core's registry, so that the pythonfmu and the
native FMUs describe the same variables)."""
