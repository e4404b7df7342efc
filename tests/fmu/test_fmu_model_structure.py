"""The outputs' dependencies in every FMU's ModelStructure (issue 18): an output
at a communication point is computed from the state the last step left, so it
depends on no input of that instant (`dependencies=""`), FMI 2.0 and 3.0; without
the attribute a master must assume it depends on every input, and OMSimulator
reported an algebraic loop for the gouge on the loader."""

from __future__ import annotations

import xml.etree.ElementTree as ET
import zipfile

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu
from stz_fmu.shared.fmi3_description import declare_dependencies3
from stz_fmu.shared.model_description import ModelDescriptionError, declare_dependencies

FMUS = ("gouge", "gouge3", "loader", "loader3")


def _xml(path) -> ET.Element:
    with zipfile.ZipFile(path) as z:
        return ET.fromstring(z.read("modelDescription.xml"))


@pytest.mark.parametrize("which", FMUS)
def test_fmpy_validates_the_model_descriptions(fmus, which):
    assert validate_fmu(str(getattr(fmus, which))) == []


@pytest.mark.parametrize("which", FMUS)
def test_every_output_is_declared_without_direct_dependencies(fmus, which):
    root = _xml(getattr(fmus, which))
    if root.get("fmiVersion") == "2.0":
        variables = root.findall("ModelVariables/ScalarVariable")
        outputs = {i for i, sv in enumerate(variables, 1) if sv.get("causality") == "output"}
        unknowns = root.findall("ModelStructure/Outputs/Unknown")
        assert {int(u.get("index")) for u in unknowns} == outputs
    else:
        outputs = {v.get("valueReference") for v in root.find("ModelVariables")
                   if v.get("causality") == "output"}
        unknowns = root.findall("ModelStructure/Output")
        assert {u.get("valueReference") for u in unknowns} == outputs
    assert outputs
    assert [u.get("dependencies") for u in unknowns] == [""] * len(outputs)
    assert all("dependenciesKind" not in u.attrib for u in unknowns)
    md = read_model_description(str(getattr(fmus, which)))
    assert md.outputs and all(o.dependencies == [] for o in md.outputs)


_FMI2 = b"""<?xml version="1.0"?>
<fmiModelDescription fmiVersion="2.0"><ModelVariables>
<ScalarVariable name="u" causality="input" valueReference="0"><Real start="0"/></ScalarVariable>
<ScalarVariable name="y" causality="output" valueReference="1"><Real/></ScalarVariable>
<ScalarVariable name="z" causality="output" valueReference="2"><Real/></ScalarVariable>
</ModelVariables><ModelStructure><Outputs><Unknown index="2"/><Unknown index="3"/></Outputs></ModelStructure>
</fmiModelDescription>"""
_FMI3 = b"""<?xml version="1.0"?>
<fmiModelDescription fmiVersion="3.0"><ModelVariables>
<Float64 name="u" causality="input" valueReference="7"/>
<Float64 name="y" causality="output" valueReference="8"/>
</ModelVariables><ModelStructure><Output valueReference="8"/></ModelStructure></fmiModelDescription>"""


def test_a_declared_feedthrough_is_written_as_the_inputs_indices():
    root = ET.fromstring(_FMI2)
    declare_dependencies(root, {"z": ["u"]})
    assert [(u.get("dependencies"), u.get("dependenciesKind")) for u in root.iter("Unknown")] == [
        ("", None), ("1", "dependent")]
    root3 = ET.fromstring(_FMI3)
    declare_dependencies3(root3, {"y": ["u"]})
    assert root3.find("ModelStructure/Output").get("dependencies") == "7"


@pytest.mark.parametrize("feedthrough", [{"y": ["nonesuch"]}, {"y": ["z"]}, {"u": ["u"]}])
def test_a_feedthrough_that_names_no_input_or_no_output_is_refused(feedthrough):
    with pytest.raises(ModelDescriptionError):
        declare_dependencies(ET.fromstring(_FMI2), feedthrough)
    with pytest.raises(ModelDescriptionError):
        declare_dependencies3(ET.fromstring(_FMI3), feedthrough)
