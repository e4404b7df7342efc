"""Native (C99) FMUs of the gouge layer and the spring-block loader: no Python
inside.  ``src/`` holds the C sources (the layer's numerics, the FMI entry
points once per FMI version, the model callbacks); :mod:`stz_fmu.native.codegen`
writes the parameter tables from the registries, :mod:`stz_fmu.native.compile`
compiles them with the system C compiler and :mod:`stz_fmu.native.pack` packs the
FMUs."""
