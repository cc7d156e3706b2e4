"""The modelDescription.xml of an arm's FMU, FMI 2.0 or 3.0, from its Layout; and FMI 3.0's
sources/buildDescription.xml. The instantiation token (FMI 2.0's GUID) is a digest of the
description itself, so the binary built with it refuses any other description."""
from __future__ import annotations

import hashlib
import uuid
import xml.etree.ElementTree as ET

from ..version import __version__

TOKEN_PLACEHOLDER = "{00000000-0000-0000-0000-000000000000}"
LOG_CATEGORIES = (("logStatusError", "an FMI function failed: why, in words"),
                  ("logEvents", "each doStep's end (with debug logging on)"))
# FMI 2.0 <Real>/<ScalarVariable> and FMI 3.0 <Float64> causality and variability of each kind
CAUSALITY = {"independent": ("independent", "continuous"), "fixed": ("parameter", "fixed"),
             "tunable": ("parameter", "tunable"), "state": ("local", "continuous"),
             "input": ("input", "continuous"), "output": ("output", "continuous"),
             "derivative": ("local", "continuous")}


def _number(value: float) -> str:
    return repr(float(value))


def _units(layout) -> list:
    """Every unit the variables use, once, in order of first use."""
    seen = {}
    for v in layout.variables:
        if not v.unit.dimensionless:
            seen.setdefault(v.unit.name, v.unit)
    return list(seen.values())


def _unit_definitions(root, layout):
    units = ET.SubElement(root, "UnitDefinitions")
    for unit in _units(layout):
        element = ET.SubElement(units, "Unit", name=unit.name)
        ET.SubElement(element, "BaseUnit", {k: str(e) for k, e in unit.base.items()})


def _log_categories(root):
    categories = ET.SubElement(root, "LogCategories")
    for name, description in LOG_CATEGORIES:
        ET.SubElement(categories, "Category", name=name, description=description)


def _attributes(v) -> dict:
    """The attributes both versions give a real variable's value: unit, start, min, max."""
    out = {}
    if not v.unit.dimensionless:
        out["unit"] = v.unit.name
    if v.kind not in ("output", "derivative", "independent"):
        out["start"] = _number(v.start)
    if v.minimum is not None:
        out["min"] = _number(v.minimum)
    if v.maximum is not None:
        out["max"] = _number(v.maximum)
    if v.nominal is not None:
        out["nominal"] = _number(v.nominal)
    return out


def _initial(v) -> dict:
    if v.kind in ("output", "derivative"):
        return {"initial": "calculated"}
    if v.kind in ("fixed", "tunable", "state"):
        return {"initial": "exact"}
    return {}


def _experiment(root, experiment):
    ET.SubElement(root, "DefaultExperiment", {k: _number(v) for k, v in experiment.items()})


def _root(version, name, description, token_attribute, kind_element, kind_attributes):
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": version, "modelName": name, token_attribute: TOKEN_PLACEHOLDER,
        "description": description, "generationTool": f"flexarm {__version__}",
        "variableNamingConvention": "flat"})
    if version == "2.0":
        root.set("numberOfEventIndicators", "0")
    element = ET.SubElement(root, kind_element, kind_attributes)
    return root, element


def _text(root) -> str:
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def with_token(text: str) -> tuple:
    """(the description with its token, the token): a UUID of the description's sha256."""
    token = "{" + str(uuid.UUID(bytes=hashlib.sha256(text.encode()).digest()[:16])) + "}"
    return text.replace(TOKEN_PLACEHOLDER, token), token


def _kind_attributes(layout, name, version) -> dict:
    state = "canGetAndSetFMUstate" if version == "2.0" else "canGetAndSetFMUState"
    attributes = {"modelIdentifier": name, state: "false",
                  "canSerializeFMUstate" if version == "2.0" else "canSerializeFMUState": "false"}
    if version == "2.0":
        attributes["providesDirectionalDerivative"] = "false"
    if layout.kind == "cs":
        attributes["canHandleVariableCommunicationStepSize"] = "true"
    return attributes


def model_description_2(layout, name, description, experiment, sources) -> tuple:
    """(FMI 2.0 modelDescription.xml text, GUID)."""
    kind = "ModelExchange" if layout.kind == "me" else "CoSimulation"
    root, element = _root("2.0", name, description, "guid", kind,
                          _kind_attributes(layout, name, "2.0"))
    files = ET.SubElement(element, "SourceFiles")
    for source in sources:
        ET.SubElement(files, "File", name=source)
    _unit_definitions(root, layout)
    _log_categories(root)
    _experiment(root, experiment)
    variables = ET.SubElement(root, "ModelVariables")
    for vr, v in enumerate(layout.variables):
        causality, variability = CAUSALITY[v.kind]
        scalar = ET.SubElement(variables, "ScalarVariable", {
            "name": v.name, "valueReference": str(vr), "description": v.description,
            "causality": causality, "variability": variability, **_initial(v)})
        real = _attributes(v)
        if v.derivative_of is not None:
            real["derivative"] = str(v.derivative_of + 1)     # a 1-based ScalarVariable index
        ET.SubElement(scalar, "Real", real)
    structure = ET.SubElement(root, "ModelStructure")
    outputs = layout.references(("output",))
    derivatives = [i for i, v in enumerate(layout.variables) if v.derivative_of is not None]
    for tag, references in (("Outputs", outputs), ("Derivatives", derivatives),
                            ("InitialUnknowns", _initial_unknowns(layout))):
        if references:
            block = ET.SubElement(structure, tag)
            for i in references:
                ET.SubElement(block, "Unknown", index=str(i + 1))
    return with_token(_text(root))


def _initial_unknowns(layout) -> list:
    """Outputs and the derivatives the FMU calculates (initial="calculated")."""
    return [i for i, v in enumerate(layout.variables) if v.kind in ("output", "derivative")]


def model_description_3(layout, name, description, experiment) -> tuple:
    """(FMI 3.0 modelDescription.xml text, instantiationToken)."""
    kind = "ModelExchange" if layout.kind == "me" else "CoSimulation"
    attributes = _kind_attributes(layout, name, "3.0")
    if layout.kind == "cs":
        attributes["hasEventMode"] = "false"
    root, _ = _root("3.0", name, description, "instantiationToken", kind, attributes)
    _unit_definitions(root, layout)
    _log_categories(root)
    _experiment(root, experiment)
    variables = ET.SubElement(root, "ModelVariables")
    for vr, v in enumerate(layout.variables):
        causality, variability = CAUSALITY[v.kind]
        element = {"name": v.name, "valueReference": str(vr), "description": v.description,
                   "causality": causality, "variability": variability, **_initial(v),
                   **_attributes(v)}
        if v.derivative_of is not None:
            element["derivative"] = str(v.derivative_of)      # a value reference
        ET.SubElement(variables, "Float64", element)
    structure = ET.SubElement(root, "ModelStructure")
    for i in layout.references(("output",)):
        ET.SubElement(structure, "Output", valueReference=str(i))
    for i, v in enumerate(layout.variables):
        if v.derivative_of is not None:
            ET.SubElement(structure, "ContinuousStateDerivative", valueReference=str(i))
    for i in _initial_unknowns(layout):
        ET.SubElement(structure, "InitialUnknown", valueReference=str(i))
    return with_token(_text(root))


def build_description_3(name, sources) -> str:
    """FMI 3.0's sources/buildDescription.xml: the C99 files that build the binary."""
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    config = ET.SubElement(root, "BuildConfiguration", modelIdentifier=name)
    files = ET.SubElement(config, "SourceFileSet", language="C99")
    for source in sources:
        ET.SubElement(files, "SourceFile", name=source)
    return _text(root)
