"""FMI 2.0 Co-Simulation export: ``flexjoint export-fmu``.

    flexjoint export-fmu --what closed-loop [--config FILE] [--set k=v ...] --out loop.fmu

The FMU's binary (``flexjoint_fmu.so``, built with the library, the C API
compiled in) is installed in this package; the exporter writes the zip:
``modelDescription.xml``, ``binaries/linux64/<modelIdentifier>.so`` and
``resources/start_values.txt`` (the configuration's values, read by the binary
at instantiation).

One key table: the binary's parameters are the library's configuration keys
(config_keys.def, read by the binary through fj_key_at), and the model
variables written here are generated from `flexjoint.config.SCHEMA` (itself
read from the same table of the library this package loaded: names
``section.key``, lists as ``key[i]``, choices as Enumerations, start values
from the resolved configuration, the keys the model's handle reads) and matched
against the binary's table (`flexjoint_fmu_describe`), name, type and choices;
a key on one side only is an error (`FmuTableMismatch`): a binary of another
version than the library is refused.

Conventions: the FMU advances in whole samples of ``simulation.dt`` (a
communication step must be a multiple of it); at a communication point t the
outputs are the sample taken at t (x(t), the torque u(t) held over
[t, t + dt), y_ref(t), the estimates). Sine sums have all 8 slots (unused
terms: amplitude 0). ``simulation.duration`` is the DefaultExperiment stop
time; ``controller.parameter_ranges`` becomes the ``controller.theta_bounds``
start values; timed ``plant_change`` entries cannot be expressed (export error).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import zipfile
from pathlib import Path
from typing import Iterable, Mapping
from xml.etree import ElementTree as ET

from .. import _lib
from .._io import atomic_write
from ..config import SCHEMA, Config, ConfigError, effective_theta_bounds

MODELS = {"closed-loop": 0, "controller": 1}
MODEL_IDENTIFIERS = {"closed-loop": "flexjoint_closed_loop", "controller": "flexjoint_controller"}
MODEL_TITLES = {"closed-loop": "flexjoint closed loop: flexible-joint plant (eq. 1) under the configured controller",
                "controller": "flexjoint controller (backstepping, DSC or ADSC with K-filters) for a plant of "
                              "your own: inputs y (ADSC) or the full state, the reference and its derivatives; "
                              "output u"}
# Which schema keys are parameters of each FMU: the keys its handle reads (the key table's use flags:
# the closed loop fj_sim's, the controller fj_ctrl's: simulation.dt, the nominal plant, controller.*).
# A name the library's table does not have (a schema drifted from it) is in every model, so that the
# match with the binary reports it.
_MODEL_USE = {"closed-loop": _lib.USE_SIM, "controller": _lib.USE_CTRL}


def _in_model(what: str, name: str) -> bool:
    key = _lib.KEY_BY_PATH.get(name.split("[", 1)[0])
    return key is None or bool(key.use & _MODEL_USE[what])


MODEL_KEYS = {what: (lambda name, what=what: _in_model(what, name)) for what in _MODEL_USE}

# Schema keys that are not FMU variables, and why: the host-only keys of the table (the Python
# package reads them), and the parameter ranges.
_HOST_REASONS = {
    "simulation.duration": "the DefaultExperiment stopTime",
    "simulation.log_every": "flexjoint.simulate's output thinning (the importer picks the output interval)",
    "simulation.max_output_bytes": "flexjoint.simulate's output memory bound (the importer stores the outputs)",
}
NOT_VARIABLES = {k.path: _HOST_REASONS.get(k.path, "read by the Python package only") for k in _lib.KEYS if k.host_only}
NOT_VARIABLES["controller.parameter_ranges"] = "folded into the controller.theta_bounds start values"


class FmuTableMismatch(RuntimeError):
    """The binary's variable table and the TOML schema disagree (a build of
    another version, or a key added on one side only)."""


def binary_path() -> Path:
    """The FMU binary: ``$FLEXJOINT_FMU_BINARY`` when set (a path that cannot be used is an error naming it,
    never a silent fall-back), else the installed package's, else the development build beside
    ``$FLEXJOINT_LIBRARY`` (build/dev)."""
    env = os.environ.get("FLEXJOINT_FMU_BINARY")
    if env:
        p = Path(env)
        if not p.exists():
            raise _lib.FlexjointError(f"FLEXJOINT_FMU_BINARY={env}: not found", _lib.ERR_NULL_POINTER)
        if not p.is_file():
            raise _lib.FlexjointError(f"FLEXJOINT_FMU_BINARY={env}: not a file (a built flexjoint_fmu.so)",
                                      _lib.ERR_NULL_POINTER)
        return p
    candidates = [Path(__file__).resolve().parent / "fmi_binaries" / "flexjoint_fmu.so"]
    if os.environ.get("FLEXJOINT_LIBRARY"):
        candidates.append(Path(os.environ["FLEXJOINT_LIBRARY"]).resolve().parent / "cpp" / "fmi" / "flexjoint_fmu.so")
    for c in candidates:
        if c.is_file():
            return c
    raise _lib.FlexjointError("FMU binary flexjoint_fmu.so not found (tried: "
                              + ", ".join(str(c) for c in candidates) + "); reinstall the package",
                              _lib.ERR_NULL_POINTER)


def _binary_label(path: Path) -> str:
    env = os.environ.get("FLEXJOINT_FMU_BINARY")
    return f"FLEXJOINT_FMU_BINARY={env}" if env else str(path)


def describe(what: str) -> dict:
    """The binary's table for model `what`: {"guid", "variables": [{name, vr, type, causality, ...}]}.
    A binary that cannot be loaded or is not flexjoint's FMU binary is a FlexjointError naming it."""
    if what not in MODELS:
        raise ConfigError(f"--what: expected one of {', '.join(MODELS)}, got {what!r}", _lib.ERR_BAD_KIND)
    path = binary_path()
    try:
        describe_fn = _lib.fmu_describe_function(str(path))
    except OSError as exc:
        raise _lib.FlexjointError(f"{_binary_label(path)}: cannot be loaded ({' '.join(str(exc).split())})",
                                  _lib.ERR_ABI_MISMATCH) from None
    if describe_fn is None:
        raise _lib.FlexjointError(f"{_binary_label(path)}: is not a flexjoint FMU binary (no flexjoint_fmu_describe); "
                                  "point FLEXJOINT_FMU_BINARY at a built flexjoint_fmu.so, or unset it",
                                  _lib.ERR_ABI_MISMATCH)
    text = describe_fn(MODELS[what])
    if text is None:
        raise _lib.FlexjointError(f"the FMU binary {path} has no {what} model", _lib.ERR_BAD_KIND)
    try:
        return json.loads(text.decode())
    except (UnicodeDecodeError, ValueError) as exc:
        raise _lib.FlexjointError(f"{_binary_label(path)}: its variable table is not valid JSON ({exc})",
                                  _lib.ERR_ABI_MISMATCH) from None


def schema_variables(data: Mapping) -> list[dict]:
    """The parameters an FMU must have, generated from config.SCHEMA with their
    start values from the resolved configuration `data`."""
    out: list[dict] = []

    def add(name, vtype, value, choices=None):
        out.append({"name": name, "type": vtype, "start": value, "choices": choices})

    def walk(prefix, schema, values):
        for key, spec in schema.items():
            name = f"{prefix}.{key}" if prefix else key
            if isinstance(spec, dict):
                walk(name, spec, values[key])
                continue
            if name in NOT_VARIABLES:
                continue
            kind, value = spec[1], values.get(key, spec[0])
            if kind == "float":
                add(name, "real", float(value))
            elif kind == "int":
                add(name, "integer", int(value))
            elif kind == "float?":
                add(name, "real", math.inf if value is None else float(value))
            elif kind == "bounds?":
                bounds = effective_theta_bounds(values)
                for i in range(4):
                    lo, hi = (-math.inf, math.inf) if bounds is None else bounds[i]
                    add(f"{name}[{i + 1},1]", "real", float(lo))
                    add(f"{name}[{i + 1},2]", "real", float(hi))
            elif isinstance(kind, str) and kind.startswith("str:"):
                choices = kind[4:].split(",")
                add(name, "enumeration", choices.index(value), choices)
            elif isinstance(kind, tuple) and kind[0] == "floats":
                n = kind[1] if kind[1] is not None else _lib.KEY_BY_PATH[name].count  # a list: its capacity
                padded = list(value) + [0.0] * (n - len(value))
                for i, v in enumerate(padded):
                    add(f"{name}[{i + 1}]", "real", float(v))
            else:  # pragma: no cover - a new kind of key must be mapped here
                raise FmuTableMismatch(f"{name}: schema kind {kind!r} has no FMU mapping")

    walk("", SCHEMA, data)
    return out


def _model_variables(what: str, data: Mapping) -> tuple[dict, list[dict]]:
    """Match the binary's table with the schema's; each entry gets its start value."""
    desc = describe(what)
    params = {v["name"]: v for v in schema_variables(data) if MODEL_KEYS[what](v["name"])}
    binary = desc["variables"]
    bin_params = {v["name"] for v in binary if v["causality"] == "parameter"}
    only_schema = sorted(set(params) - bin_params)
    only_binary = sorted(bin_params - set(params))
    if only_schema or only_binary:
        raise FmuTableMismatch(f"the {what} FMU binary and config.SCHEMA disagree: only in the schema: "
                               f"{only_schema or 'none'}; only in the binary: {only_binary or 'none'}")
    merged = []
    for v in binary:
        v = dict(v)
        if v["causality"] == "parameter":
            s = params[v["name"]]
            if s["type"] != v["type"]:
                raise FmuTableMismatch(f"{v['name']}: {s['type']} in the schema, {v['type']} in the binary")
            if v["type"] == "enumeration" and s["choices"] != v["choices"].split(","):
                raise FmuTableMismatch(f"{v['name']}: choices {s['choices']} in the schema, "
                                       f"{v['choices']} in the binary")
            v["start"] = s["start"]
            v["choices"] = s["choices"]
        merged.append(v)
    return desc, merged


def _xml_real(v: float) -> str:
    if math.isinf(v):
        return "INF" if v > 0 else "-INF"
    return repr(float(v))


def model_description(what: str, config: Config) -> tuple[str, str]:
    """(modelDescription.xml text, resources/start_values.txt text)."""
    from .. import __version__
    data = config.data
    if data["plant_change"]:
        raise ConfigError("plant_change: timed plant changes cannot be expressed in the FMU "
                          "(remove them, or set plant.* parameters per run)")
    desc, variables = _model_variables(what, data)
    sim = data["simulation"]
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": MODEL_IDENTIFIERS[what], "guid": desc["guid"],
        "description": MODEL_TITLES[what], "generationTool": f"flexjoint {__version__}",
        "variableNamingConvention": "structured", "numberOfEventIndicators": "0"})
    ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": MODEL_IDENTIFIERS[what], "canHandleVariableCommunicationStepSize": "true",
        "canInterpolateInputs": "false", "canBeInstantiatedOnlyOncePerProcess": "false",
        "canNotUseMemoryManagementFunctions": "true", "canGetAndSetFMUstate": "false",
        "canSerializeFMUstate": "false", "providesDirectionalDerivative": "false"})
    enums = {}
    for v in variables:
        if v["type"] == "enumeration":
            enums.setdefault(v["name"], v["choices"])
    if enums:
        types = ET.SubElement(root, "TypeDefinitions")
        for name, choices in enums.items():
            st = ET.SubElement(types, "SimpleType", {"name": f"{name}.type"})
            en = ET.SubElement(st, "Enumeration")
            for i, c in enumerate(choices):
                ET.SubElement(en, "Item", {"name": c, "value": str(i)})
    cats = ET.SubElement(root, "LogCategories")
    ET.SubElement(cats, "Category", {"name": "logStatusError", "description": "errors, with the C message"})
    ET.SubElement(cats, "Category", {"name": "logStatusWarning", "description": "controller faults (u = 0)"})
    ET.SubElement(root, "DefaultExperiment", {"startTime": "0.0", "stopTime": _xml_real(sim["duration"]),
                                              "stepSize": _xml_real(sim["dt"])})
    mv = ET.SubElement(root, "ModelVariables")
    starts, outputs = [], []
    for index, v in enumerate(variables, start=1):
        if v["vr"] != index - 1:
            raise FmuTableMismatch(f"{v['name']}: value reference {v['vr']} out of order")
        attrs = {"name": v["name"], "valueReference": str(v["vr"]), "description": v["description"]}
        if v["causality"] == "parameter":
            attrs.update(causality="parameter", variability="fixed", initial="exact")
            sv = ET.SubElement(mv, "ScalarVariable", attrs)
            if v["type"] == "real":
                ET.SubElement(sv, "Real", {"start": _xml_real(v["start"])})
                starts.append(f"{v['vr']} {float(v['start'])!r}")
            elif v["type"] == "integer":
                ET.SubElement(sv, "Integer", {"start": str(int(v["start"]))})
                starts.append(f"{v['vr']} {int(v['start'])}")
            else:
                ET.SubElement(sv, "Enumeration", {"declaredType": f"{v['name']}.type", "start": str(v["start"])})
                starts.append(f"{v['vr']} {int(v['start'])}")
        elif v["causality"] == "input":
            attrs.update(causality="input", variability="discrete")
            sv = ET.SubElement(mv, "ScalarVariable", attrs)
            ET.SubElement(sv, "Real", {"start": "0.0"})
        else:
            attrs.update(causality="output", variability="discrete", initial="calculated")
            sv = ET.SubElement(mv, "ScalarVariable", attrs)
            ET.SubElement(sv, "Integer" if v["type"] == "integer" else "Real")
            outputs.append(index)
    ms = ET.SubElement(root, "ModelStructure")
    out_el = ET.SubElement(ms, "Outputs")
    for i in outputs:
        ET.SubElement(out_el, "Unknown", {"index": str(i)})
    init_el = ET.SubElement(ms, "InitialUnknowns")
    for i in outputs:
        ET.SubElement(init_el, "Unknown", {"index": str(i)})
    ET.indent(root)
    xml = '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
    start_text = "# value reference, start value (written by flexjoint export-fmu)\n" + "\n".join(starts) + "\n"
    return xml, start_text


def export_fmu(out: str | Path, what: str = "closed-loop", config: Mapping | Config | None = None) -> Path:
    """Write the FMU `what` ("closed-loop" or "controller") for `config` to
    `out`; returns the path. The configuration is validated by the C library
    first (the same message as flexjoint simulate / flexjoint.Controller)."""
    from ..api import Simulation
    cfg = config if isinstance(config, Config) else Config(config)
    if what == "controller":
        from ..controller import Controller
        Controller(cfg).close()  # the C library's validation of the controller keys
    else:
        Simulation(cfg).close()  # the C library's validation of every value
    xml, starts = model_description(what, cfg)
    out = Path(out)
    binary = binary_path()
    lic = Path(__file__).resolve().parent / "fmi_binaries" / "LICENSE-FMI.txt"

    def write(fh):
        with zipfile.ZipFile(fh, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("modelDescription.xml", xml)
            z.write(binary, f"binaries/linux64/{MODEL_IDENTIFIERS[what]}.so")
            z.writestr("resources/start_values.txt", starts)
            z.writestr("resources/config.json", cfg.to_json())
            if lic.is_file():
                z.write(lic, "documentation/licenses/LICENSE-FMI.txt")

    # atomically: a temporary file beside `out`, then a rename; a full disk or an interrupt leaves no
    # partial .fmu (and an existing one as it was)
    atomic_write(out, write)
    return out


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="flexjoint export-fmu",
                                description="Write an FMI 2.0 Co-Simulation FMU of the closed loop "
                                            "(plant + controller) or of the controller alone.")
    p.add_argument("--what", choices=sorted(MODELS), default="closed-loop", help="which FMU")
    p.add_argument("--config", help="TOML file, or the name of a shipped configuration (start values)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override one key (as in flexjoint simulate); repeatable")
    p.add_argument("--out", required=True, help="the .fmu file to write (atomically: a temporary file, then a rename)")
    return p


def main(argv: Iterable[str] | None = None) -> int:
    args = parser().parse_args(list(argv) if argv is not None else None)
    from ..cli import CliError, check_output_path
    check_output_path(args.out, "--out")   # before the export: a missing folder, a device, a directory
    cfg = Config.load(args.config, args.overrides)
    try:
        path = export_fmu(args.out, args.what, cfg)
    except OSError as exc:   # a full disk: nothing is left behind (atomic), say which file
        raise CliError(f"--out {args.out!r}: cannot write it ({exc.strerror or exc})") from None
    print(f"wrote {path} ({args.what}, FMI 2.0 Co-Simulation, {len(describe(args.what)['variables'])} variables)")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
