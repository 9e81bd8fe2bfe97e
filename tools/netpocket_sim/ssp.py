"""The system as an SSP 1.0 file: ``<name>.ssp`` (a zip) holding ``SystemStructure.ssd`` and
``resources/NetPocket.fmu``, ``resources/AttitudeController.fmu``.

The SSD declares both FMUs as components, the connections of docs/design/system.md §7 that both declare
(:func:`~.wiring.system_wiring`), each component's connectors (the wired ones and every plant
output, so an SSP runner records them) and, inline, the parameter bindings of a scenario (one
ssv:ParameterSet per component, names relative to the component). It is checked against the
SSP 1.0 schema by reading it back with fmpy's :func:`fmpy.ssp.ssd.read_ssd`.

Two ways to run it: :func:`run_ssp` uses this package's master (connections and parameters
from the file), :func:`run_with_fmpy` uses ``fmpy.ssp.simulation.simulate_ssp`` (with the
file's parameter bindings passed explicitly, since fmpy's runner does not apply an SSD's
bindings by itself).
"""

from __future__ import annotations

import shutil
import tempfile
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np

from .interface import FmuInterface, Scalar
from .master import MasterOptions, SimulationResult, simulate
from .wiring import CONTROLLER, PLANT, Connection, Wiring, system_wiring

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
}
for _prefix, _uri in NS.items():
    ET.register_namespace(_prefix, _uri)

SYSTEM_NAME = "NetPocketCapture"
"""Name of the SSD's root system."""


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def _type_element(parent: ET.Element, fmi_type: str, unit: str | None = None) -> None:
    kind = "Integer" if fmi_type == "Enumeration" else fmi_type
    ET.SubElement(parent, _q("ssc", kind))


def _value_text(fmi_type: str, value: Scalar) -> tuple[str, str]:
    if fmi_type == "Real":
        return "Real", repr(float(value))
    if fmi_type in ("Integer", "Enumeration"):
        return "Integer", str(int(value))
    return "Boolean", "true" if bool(value) else "false"


def _component(
    system_elements: ET.Element,
    name: str,
    iface: FmuInterface,
    connectors: list[str],
    parameters: Mapping[str, Scalar],
    set_name: str,
) -> None:
    comp = ET.SubElement(
        system_elements,
        _q("ssd", "Component"),
        {"name": name, "type": "application/x-fmu-sharedlibrary", "source": f"resources/{name}.fmu"},
    )
    conns = ET.SubElement(comp, _q("ssd", "Connectors"))
    for c in connectors:
        v = iface.variables[c]
        el = ET.SubElement(conns, _q("ssd", "Connector"), {"name": c, "kind": v.causality})
        _type_element(el, v.type)
    if parameters:
        bindings = ET.SubElement(comp, _q("ssd", "ParameterBindings"))
        binding = ET.SubElement(bindings, _q("ssd", "ParameterBinding"))
        values = ET.SubElement(binding, _q("ssd", "ParameterValues"))
        pset = ET.SubElement(values, _q("ssv", "ParameterSet"), {"version": "1.0", "name": set_name})
        params = ET.SubElement(pset, _q("ssv", "Parameters"))
        for pname, value in parameters.items():
            kind, text = _value_text(iface.variables[pname].type, value)
            p = ET.SubElement(params, _q("ssv", "Parameter"), {"name": pname})
            ET.SubElement(p, _q("ssv", kind), {"value": text})


def system_structure(
    plant: FmuInterface,
    controller: FmuInterface,
    plant_parameters: Mapping[str, Scalar] | None = None,
    controller_parameters: Mapping[str, Scalar] | None = None,
    parameter_set_name: str = "scenario",
    start_time: float = 0.0,
    stop_time: float | None = None,
) -> bytes:
    """The SystemStructure.ssd document (UTF-8 bytes) of the two FMUs.

    Raises:
        ValueError: a parameter the FMU does not declare, or an invalid value (naming it).
    """
    pp, cp = dict(plant_parameters or {}), dict(controller_parameters or {})
    plant.check_settable(pp)
    controller.check_settable(cp)
    wiring = system_wiring(plant, controller)
    root = ET.Element(_q("ssd", "SystemStructureDescription"), {"version": "1.0", "name": SYSTEM_NAME})
    system = ET.SubElement(root, _q("ssd", "System"), {"name": SYSTEM_NAME})
    elements = ET.SubElement(system, _q("ssd", "Elements"))
    plant_conn = [c.start for c in wiring.plant_to_controller] + [c.end for c in wiring.controller_to_plant]
    plant_conn += [n for n in plant.outputs if n not in plant_conn]
    ctl_conn = [c.end for c in wiring.plant_to_controller] + [c.start for c in wiring.controller_to_plant]
    ctl_conn += [n for n in controller.outputs if n not in ctl_conn]
    _component(elements, PLANT, plant, plant_conn, pp, parameter_set_name)
    _component(elements, CONTROLLER, controller, ctl_conn, cp, parameter_set_name)
    connections = ET.SubElement(system, _q("ssd", "Connections"))
    for c in wiring.all:
        ET.SubElement(
            connections,
            _q("ssd", "Connection"),
            {
                "startElement": c.start_element,
                "startConnector": c.start,
                "endElement": c.end_element,
                "endConnector": c.end,
            },
        )
    exp = {"startTime": repr(float(start_time))}
    if stop_time is not None:
        exp["stopTime"] = repr(float(stop_time))
    ET.SubElement(root, _q("ssd", "DefaultExperiment"), exp)
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def write_ssp(
    path: str | Path,
    plant_fmu: str | Path,
    controller_fmu: str | Path,
    plant_parameters: Mapping[str, Scalar] | None = None,
    controller_parameters: Mapping[str, Scalar] | None = None,
    parameter_set_name: str = "scenario",
    stop_time: float | None = None,
) -> Path:
    """Write the .ssp archive and check it by reading it back (schema-validated).

    Returns:
        the written path.
    """
    plant = FmuInterface.read(plant_fmu)
    controller = FmuInterface.read(controller_fmu)
    ssd = system_structure(
        plant, controller, plant_parameters, controller_parameters, parameter_set_name, stop_time=stop_time
    )
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("SystemStructure.ssd", ssd)
        zf.write(plant_fmu, f"resources/{PLANT}.fmu")
        zf.write(controller_fmu, f"resources/{CONTROLLER}.fmu")
    read_ssp(path)  # raises if the schema or the content is wrong
    return path


@dataclass(frozen=True)
class SspContents:
    """What an SSP file of this system says.

    Attributes:
        connections: the connections, as in :class:`~.wiring.Connection`.
        parameters: component name -> parameter name -> value (as the ssv strings parsed to
            the FMU's type by the master).
        stop_time: DefaultExperiment stopTime, s, or None.
        sources: component name -> path of its FMU inside the archive.
    """

    connections: tuple[Connection, ...]
    parameters: dict[str, dict[str, str]]
    stop_time: float | None
    sources: dict[str, str]


def read_ssp(path: str | Path) -> SspContents:
    """Parse (and schema-validate, through fmpy's read_ssd) an SSP file of this system.

    Raises:
        ValueError: the file fails the SSP 1.0 schema or is not a system of the two FMUs.
    """
    from fmpy.ssp.ssd import Component as SsdComponent
    from fmpy.ssp.ssd import read_ssd

    try:
        ssd = read_ssd(str(path), validate=True)
    except Exception as exc:
        raise ValueError(f"ssp: {path} is not a valid SSP 1.0 file: {exc}") from exc
    comps = [e for e in ssd.system.elements if isinstance(e, SsdComponent)]
    names = {c.name for c in comps}
    if names != {PLANT, CONTROLLER}:
        raise ValueError(f"ssp: components must be {PLANT} and {CONTROLLER}, found {sorted(names)}")
    params: dict[str, dict[str, str]] = {}
    for c in comps:
        params[c.name] = {}
        for b in c.parameterBindings:
            for pset in b.parameterValues:
                for p in pset.parameters:
                    params[c.name][p.name] = p.value
    conns = tuple(
        Connection(x.startElement, x.startConnector, x.endElement, x.endConnector)
        for x in ssd.system.connections
    )
    with zipfile.ZipFile(path) as zf:
        root = ET.fromstring(zf.read("SystemStructure.ssd"))
    exp = root.find("ssd:DefaultExperiment", NS)
    stop = exp.get("stopTime") if exp is not None else None
    return SspContents(
        connections=conns,
        parameters=params,
        stop_time=None if stop is None else float(stop),
        sources={c.name: c.source for c in comps},
    )


def _extract_fmus(path: Path, contents: SspContents, into: Path) -> tuple[Path, Path]:
    with zipfile.ZipFile(path) as zf:
        zf.extractall(into)
    return into / contents.sources[PLANT], into / contents.sources[CONTROLLER]


def _wiring_from(contents: SspContents, plant: FmuInterface, controller: FmuInterface) -> Wiring:
    p2c = tuple(c for c in contents.connections if c.start_element == PLANT and c.end_element == CONTROLLER)
    c2p = tuple(c for c in contents.connections if c.start_element == CONTROLLER and c.end_element == PLANT)
    other = [c for c in contents.connections if c not in p2c + c2p]
    if other:
        raise ValueError(f"ssp: connections between unknown elements: {other}")
    for c in p2c:
        if not plant.has(c.start, "output") or not controller.has(c.end, "input"):
            raise ValueError(f"ssp: connection {c.start} -> {c.end}: not an output -> input pair")
    for c in c2p:
        if not controller.has(c.start, "output") or not plant.has(c.end, "input"):
            raise ValueError(f"ssp: connection {c.start} -> {c.end}: not an output -> input pair")
    return Wiring(p2c, c2p, ())


def run_ssp(
    path: str | Path,
    step_size: float,
    stop_time: float | None = None,
    record: list[str] | None = None,
) -> SimulationResult:
    """Run the SSP file with this package's master: its FMUs, connections and parameters.

    Args:
        step_size: communication step, s.
        stop_time: s; the file's DefaultExperiment stopTime if None.
    """
    path = Path(path)
    contents = read_ssp(path)
    stop = stop_time if stop_time is not None else contents.stop_time
    if stop is None:
        raise ValueError("stop_time: not given and the SSP file has no DefaultExperiment stopTime")
    tmp = Path(tempfile.mkdtemp(prefix="netpocket_ssp_"))
    try:
        plant_fmu, ctl_fmu = _extract_fmus(path, contents, tmp)
        plant, controller = FmuInterface.read(plant_fmu), FmuInterface.read(ctl_fmu)
        wiring = _wiring_from(contents, plant, controller)
        options = MasterOptions(
            stop_time=stop,
            step_size=step_size,
            plant_parameters=contents.parameters[PLANT],
            controller_parameters=contents.parameters[CONTROLLER],
            record=record,
        )
        return simulate(plant_fmu, ctl_fmu, options, wiring=wiring)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def run_with_fmpy(path: str | Path, step_size: float, stop_time: float | None = None) -> np.ndarray:
    """Run the SSP file with ``fmpy.ssp.simulation.simulate_ssp``.

    fmpy's runner ignores the SSD's ParameterBindings, so they are passed as its
    ``parameter_set`` argument (names ``<component>.<variable>``). It is a Jacobi scheme that
    starts every connector at 0.0 (so the controller's first step sees q = (0, 0, 0, 0)), sets
    no inputs during initialisation and does not handle fmi2Discard. The real
    AttitudeController refuses the zero quaternion (fmi2Error at its first fmi2DoStep: "q:
    quaternion norm 0 is not close to 1"), so with fmpy 0.3.32 this runner cannot drive the
    real system; :func:`run_ssp` can. It raises fmpy's FMICallException then.

    Returns:
        fmpy's structured array: ``time`` then ``<component>.<connector>`` columns.
    """
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import Parameter, ParameterSet

    contents = read_ssp(path)
    stop = stop_time if stop_time is not None else contents.stop_time
    pset = ParameterSet(name="bindings")
    for comp, params in contents.parameters.items():
        for name, value in params.items():
            pset.parameters.append(Parameter(name=f"{comp}.{name}", value=value))
    return simulate_ssp(str(path), stop_time=stop, step_size=step_size, parameter_set=pset)
