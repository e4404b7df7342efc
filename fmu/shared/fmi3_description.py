"""Post-processing of the FMI 3.0 modelDescription.xml that pythonfmu3 writes:
units (``UnitDefinitions`` and a ``unit`` on every Float64 that has one) and
``min``/``max`` from the registry, as :mod:`fmu.shared.model_description` does for
FMI 2.0, from the same :class:`~fmu.shared.model_description.VariableInfo` table.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping

from .model_description import BASE_UNITS, ModelDescriptionError, VariableInfo

#: Children of fmiModelDescription in the order the FMI 3.0 schema requires.
_ORDER = (
    "ModelExchange", "CoSimulation", "ScheduledExecution", "UnitDefinitions", "TypeDefinitions",
    "LogCategories", "DefaultExperiment", "ModelVariables", "ModelStructure",
)

#: Variable elements that carry a unit or a range.
_NUMERIC = {"Float64": float, "Int32": int}


def annotate3(xml_text: bytes, info: Mapping[str, VariableInfo]) -> bytes:
    """Return the FMI 3.0 ``xml_text`` with units, unit definitions and ranges.

    ``info`` must name every variable; a unit not in :data:`BASE_UNITS` or a
    variable without a description raises :class:`ModelDescriptionError`.
    """
    root = ET.fromstring(xml_text)
    if root.get("fmiVersion") != "3.0":
        raise ModelDescriptionError(
            f"not an FMI 3.0 model description (fmiVersion {root.get('fmiVersion')!r})")
    variables = root.find("ModelVariables")
    if variables is None:
        raise ModelDescriptionError("modelDescription has no ModelVariables")
    used: set[str] = set()
    for var in variables:
        name = var.get("name", "")
        if not var.get("description"):
            raise ModelDescriptionError(f"variable '{name}' has no description")
        if name not in info:
            raise ModelDescriptionError(f"no unit or range given for variable '{name}'")
        vi = info[name]
        kind = _NUMERIC.get(var.tag)
        if kind is None:
            continue
        if var.tag == "Float64" and vi.unit:
            if vi.unit not in BASE_UNITS:
                raise ModelDescriptionError(f"variable '{name}': unit '{vi.unit}' has no definition")
            var.set("unit", vi.unit)
            used.add(vi.unit)
        for attr, bound in (("min", vi.minimum), ("max", vi.maximum)):
            if bound is not None:
                var.set(attr, repr(float(bound)) if kind is float else str(int(bound)))
    for old in root.findall("UnitDefinitions"):
        root.remove(old)
    if used:
        units = ET.Element("UnitDefinitions")
        for unit in sorted(used):
            u = ET.SubElement(units, "Unit", {"name": unit})
            ET.SubElement(u, "BaseUnit", {k: str(v) for k, v in BASE_UNITS[unit].items()})
        root.append(units)
    children = list(root)
    for c in children:
        root.remove(c)
    for c in sorted(children, key=lambda c: _ORDER.index(c.tag) if c.tag in _ORDER else len(_ORDER)):
        root.append(c)
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)
