"""A host that extracts one FMU twice and frees each copy (``freeInstance()``
then ``freeLibrary()``, as older fmpy scripts do), then exits normally; run
``count`` times, each in a forked child, so that every exit is a real process
exit (Python's exit handlers, then the C library's and the binaries'
destructors) without paying for the imports each time.

    python two_extraction_host.py FMU COUNT [--rm] [--step]

prints ``{"exits": COUNT, "crashes": N, "statuses": [...]}`` (a crash: an exit
status other than 0, a signal included); ``--rm`` also removes each extraction
folder after ``freeLibrary``, as ``fmpy.simulate_fmu`` does.  The FMU's Python
code (not its binary) is imported once in the parent, so that the children do
not spend their time importing it; ``--step`` makes one step per copy.
"""

from __future__ import annotations

import importlib
import json
import os
import shutil
import sys

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave


def two_extractions(path: str, remove: bool, step: bool) -> None:
    """Instantiate, initialize, (``step``: step once) and free two extracted copies of ``path``."""
    for k in range(2):
        md = read_model_description(path)
        folder = extract(path)
        v3 = md.fmiVersion.startswith("3")
        cls = FMU3Slave if v3 else FMU2Slave
        f = cls(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName=f"copy{k}")
        f.instantiate()
        if v3:
            f.enterInitializationMode(startTime=0.0)
        else:
            f.setupExperiment(startTime=0.0)
            f.enterInitializationMode()
        f.exitInitializationMode()
        if step:
            f.doStep(0.0, 1e-4)
        f.terminate()
        f.freeInstance()
        f.freeLibrary()
        if remove:
            shutil.rmtree(folder, ignore_errors=True)


def import_python_code(path: str) -> None:
    """Import the FMU's Python code (not its binary) once here, so that each
    child finds it imported and spends its time on the binaries' load and
    unload, which are what the exit depends on."""
    folder = extract(path)
    resources = os.path.join(folder, "resources")
    with open(os.path.join(resources, "slavemodule.txt")) as f:
        module = f.read().strip()
    sys.path.insert(0, resources)
    importlib.import_module(module)
    sys.path.remove(resources)


def main() -> None:
    path, count = sys.argv[1], int(sys.argv[2])
    remove, step = "--rm" in sys.argv[3:], "--step" in sys.argv[3:]
    import_python_code(path)
    statuses = []
    for _ in range(count):
        pid = os.fork()
        if pid == 0:
            try:
                with open(os.devnull, "w") as null:
                    os.dup2(null.fileno(), 1)
                two_extractions(path, remove, step)
            except BaseException:
                os._exit(3)
            sys.exit(0)  # the normal exit: atexit, interpreter finalization, C exit handlers
        _, status = os.waitpid(pid, 0)
        statuses.append(os.waitstatus_to_exitcode(status))
    print(json.dumps({"exits": count, "crashes": sum(s != 0 for s in statuses), "statuses": statuses}))


if __name__ == "__main__":
    main()
