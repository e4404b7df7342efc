"""Python-side masters: loading an FMU in fmpy with its log captured (:mod:`.host`,
:mod:`.host3`) and the project's own co-simulation of the gouge on the loader
(:mod:`.cosim`, the ``stz cosim`` command)."""
