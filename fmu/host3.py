"""Loading the FMI 3.0 gouge as an fmpy ``FMU3Slave`` with its log captured:
the FMI 3.0 counterpart of :mod:`fmu.host`, for the tests and scripts.

Array variables are read with as many values as their structural parameter
says now (fmpy's model description sizes them by the start value).
"""

from __future__ import annotations

import shutil
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave

from .host import STATUS_NAMES, InitializationError, LogRecord


@dataclass
class LoadedSlave3:
    """An instantiated FMU3Slave with its model description and log."""

    fmu: FMU3Slave
    model_description: Any
    unzip_dir: str
    log: list[LogRecord] = field(default_factory=list)
    remove: bool = True

    @property
    def variables(self) -> dict[str, Any]:
        """Model variables by name."""
        return {v.name: v for v in self.model_description.modelVariables}

    def vr(self, name: str) -> int:
        """Value reference of the variable ``name``."""
        return self.variables[name].valueReference

    def set(self, values: Mapping[str, Any]) -> None:
        """Set scalar variables by name, each with the setter of its FMI type."""
        for name, value in values.items():
            var = self.variables[name]
            if var.type == "Float64":
                self.fmu.setFloat64([var.valueReference], [float(value)])
            elif var.type == "Int32":
                self.fmu.setInt32([var.valueReference], [int(value)])
            elif var.type == "String":
                self.fmu.setString([var.valueReference], [str(value)])
            else:
                raise TypeError(f"variable '{name}' has unsupported type {var.type}")

    def size(self, name: str) -> int:
        """Number of values of the variable ``name`` now (1 for a scalar)."""
        var = self.variables[name]
        n = 1
        for dim in var.dimensions:
            if dim.start is not None:
                n *= int(dim.start)
            else:
                n *= int(self.fmu.getInt32([dim.valueReference])[0])
        return n

    def get_floats(self, names: Iterable[str]) -> list[float]:
        """Float64 values of scalar variables ``names``."""
        names = list(names)
        return list(self.fmu.getFloat64([self.vr(n) for n in names]))

    def get_array(self, name: str) -> list[float]:
        """The values of the Float64 array ``name``, sized by its structural parameter."""
        return list(self.fmu.getFloat64([self.vr(name)], self.size(name)))

    def messages(self, status: str | None = None) -> list[str]:
        """Logged messages, optionally only those of one status."""
        return [r.message for r in self.log if status is None or r.status == status]

    def close(self) -> None:
        """Terminate, free the instance and remove the extracted files."""
        try:
            self.fmu.terminate()
        except FMICallException:
            pass  # terminate is refused in some states; freeing is always allowed
        finally:
            self.fmu.freeInstance()
            if self.remove:
                shutil.rmtree(self.unzip_dir, ignore_errors=True)


def load3(path: Path | str, instance_name: str, start: Mapping[str, Any] | None = None,
          initialize: bool = True) -> LoadedSlave3:
    """Extract and instantiate the FMI 3.0 FMU at ``path``, set ``start``
    values and (unless ``initialize`` is False) run it through initialization
    (its clock starts at 0)."""
    md = read_model_description(str(path))
    unzip_dir = extract(str(path))
    fmu = FMU3Slave(guid=md.guid, unzipDirectory=unzip_dir, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName=instance_name)
    slave = LoadedSlave3(fmu, md, unzip_dir)

    def log(_env: Any, status: int, category: bytes | None, message: bytes | None) -> None:
        slave.log.append(LogRecord(
            STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else str(status),
            (category or b"").decode("utf-8", "replace"), (message or b"").decode("utf-8", "replace"),
        ))

    fmu.instantiate(loggingOn=True, logMessage=log)
    if start:
        slave.set(start)
    if initialize:
        fmu.enterInitializationMode(startTime=0.0)
        try:
            fmu.exitInitializationMode()
        except FMICallException as exc:
            logged = "; ".join(r.message for r in slave.log if r.status in ("error", "fatal"))
            slave.close()
            raise InitializationError(
                f"{Path(path).name} refused its initialization ({exc}): {logged or 'nothing logged'}"
            ) from None
    return slave


__all__ = ["LoadedSlave3", "load3"]
