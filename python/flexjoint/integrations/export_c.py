"""``flexjoint export-c CONFIG --out my_joint.h``: a controller computed on the host, shipped as a C header.

The firmware then never parses TOML and never runs configure's numerics (matrix exponentials, the lqg's
Riccati equation, the dob's pole placement): the header holds

- ``static const fj_config PREFIX_config``: every key of the configuration (designated initializers in
  the key table's order, exactly the fj_config `flexjoint.Controller(config)` passes to the library);
- ``static const double PREFIX_data[N]`` and ``static const int64_t PREFIX_ints[M]``: the data of
  fj_ctrl_export (flexjoint/export.hpp: a format tag, then every member configure() computed), as C99
  hexadecimal floating literals (exact: 0x1.921fb54442d18p+1), HUGE_VAL for an infinity;
- ``static inline int32_t PREFIX_init(mem, mem_len, &ctrl, err, err_len)``: fj_ctrl_init_exported of
  the three.

A controller placed with it steps bit-identically to ``Controller(config)`` (the same u for the same
readings: python/tests/test_export_c.py compiles such a program and compares it with
`Controller.replay`). docs/export-c.md has the format, the sizes per kind and the costs.
"""
from __future__ import annotations

import argparse
import math
import re
import struct
import sys
from pathlib import Path
from typing import Iterable, Mapping

from .. import _lib
from .._io import atomic_write
from ..config import Config, ConfigError

_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_PER_LINE = 4


def controller_data(config: Mapping | Config | str | None = None):
    """(the Config, its fj_config as a `_lib.ConfigStruct`, data float64 (N), ints int64 (M), the kind) of
    the controller `config` configures: fj_ctrl_export of a `flexjoint.Controller(config)`."""
    from ..controller import Controller
    cfg = config if isinstance(config, Config) else (Config.load(config) if isinstance(config, (str, Path))
                                                     else Config(config))
    c_cfg = cfg.to_c()
    with Controller(cfg) as ctrl:
        status, data, ints = _lib.ctrl_export(ctrl.handle)
        ctrl._check(status, "export")
        kind = ctrl.kind
    return cfg, c_cfg, data, ints, kind


def c_double(v: float) -> str:
    """An exact C99 literal of the double v."""
    v = float(v)
    if math.isnan(v):
        return "NAN"
    if math.isinf(v):
        return "HUGE_VAL" if v > 0 else "-HUGE_VAL"
    return v.hex()


def _braced(values: list[str], indent: str) -> str:
    if len(values) <= _PER_LINE:
        return "{" + ", ".join(values) + "}"
    rows = [", ".join(values[i:i + _PER_LINE]) for i in range(0, len(values), _PER_LINE)]
    return "{\n" + ",\n".join(indent + "    " + r for r in rows) + "\n" + indent + "}"


def config_initializer(c_cfg) -> str:
    """The designated initializer of an fj_config holding exactly the bytes of every key of c_cfg."""
    buf = c_cfg.buffer
    lines = ["    .abi_version = FJ_ABI_VERSION,", "    .struct_size = (uint32_t)sizeof(fj_config),"]
    seen = set()
    for k in sorted((k for k in _lib.KEYS if k.offset is not None and k.member), key=lambda k: k.offset):
        if k.member in seen:
            continue
        seen.add(k.member)
        t = k.type
        if t in (_lib.KEY_DOUBLE, _lib.KEY_OPTIONAL, _lib.KEY_LIST):
            n = k.size // 8
            vals = [c_double(v) for v in struct.unpack_from(f"={n}d", buf, k.offset)]
            text = vals[0] if n == 1 and t != _lib.KEY_LIST else _braced(vals, "    ")
        elif t in (_lib.KEY_PAIRS, _lib.KEY_RANGES):
            n = k.size // 8
            vals = struct.unpack_from(f"={n}d", buf, k.offset)
            text = _braced(["{" + c_double(vals[i]) + ", " + c_double(vals[i + 1]) + "}" for i in range(0, n, 2)],
                           "    ")
        elif t in (_lib.KEY_INT32, _lib.KEY_COUNT, _lib.KEY_ENUM):
            text = str(struct.unpack_from("=i", buf, k.offset)[0])
        elif t == _lib.KEY_UINT64:
            text = f"UINT64_C({struct.unpack_from('=Q', buf, k.offset)[0]})"
        elif t == _lib.KEY_CHANGES:
            rows = []
            for i in range(k.count):
                tt, mask, *params = _lib._CHANGE.unpack_from(buf, k.offset + i * _lib._CHANGE.size)
                rows.append("{" + ", ".join([c_double(tt), f"{mask}u"] + [c_double(p) for p in params]) + "}")
            text = _braced(rows, "    ")
        else:  # pragma: no cover - a new key type: the generator must learn it
            raise ConfigError(f"export-c: key {k.path} has a type this exporter does not know ({t})")
        lines.append(f"    .{k.member} = {text},  /* {k.path} */")
    return "{\n" + "\n".join(lines) + "\n}"


def header_text(config: Mapping | Config | str | None, name: str, source: str = "") -> str:
    """The text of the header (see the module's docstring) with the identifiers' prefix `name`."""
    if not isinstance(name, str) or not _IDENT.match(name):
        raise ConfigError(f"export-c: --name {name!r} is not a C identifier")
    cfg, c_cfg, data, ints, kind = controller_data(config)
    guard = name.upper() + "_H"
    dt = float(data[0])
    data_lines = _braced([c_double(v) for v in data], "")
    ints_lines = _braced([f"INT64_C({int(v)})" for v in ints], "")
    src = source or "(a configuration mapping)"
    return f"""/* {name}: a flexjoint controller exported by `flexjoint export-c` (do not edit; export again).
 *
 * Source configuration: {src}
 * flexjoint {_lib.version()}, C ABI {_lib.ABI_VERSION}; controller kind {kind} ({int(ints[2])}); dt = {dt!r} s
 * Data: {name.upper()}_N_DATA = {data.size} doubles, {name.upper()}_N_INTS = {ints.size} int64 (format {int(ints[1])}:
 * flexjoint/export.hpp; the values are exact: C99 hexadecimal floating literals).
 *
 * Use (no TOML, no configure numerics, no heap):
 *     #include "{name}.h"
 *     static unsigned char mem[FJ_CTRL_STORAGE_BYTES] __attribute__((aligned(FJ_CTRL_STORAGE_ALIGN)));
 *     fj_ctrl* ctrl;  char err[160];
 *     if ({name}_init(mem, sizeof mem, &ctrl, err, sizeof err) != FJ_OK) {{ ... err says why ... }}
 *     each sample: fj_ctrl_step(ctrl, &in, sizeof in, &out, sizeof out);
 * {name}_init is fj_ctrl_init_exported: it validates the config, checks the format tag (kind, ABI,
 * lengths, dt), loads the data and resets; the controller then steps bit-identically to the Python
 * flexjoint.Controller of the source configuration. Link a library of the same ABI ({_lib.ABI_VERSION}).
 */
#ifndef {guard}
#define {guard}

#include <math.h>
#include <stddef.h>
#include <stdint.h>

#include "flexjoint/c/flexjoint.h"

#define {name.upper()}_N_DATA {data.size}
#define {name.upper()}_N_INTS {ints.size}

static const fj_config {name}_config = {config_initializer(c_cfg)};

static const double {name}_data[{data.size}] = {data_lines};

static const int64_t {name}_ints[{ints.size}] = {ints_lines};

/* fj_ctrl_init_exported of the three arrays above (see the comment at the top). */
static inline int32_t {name}_init(void* mem, size_t mem_len, fj_ctrl** out, char* err, size_t err_len) {{
    return fj_ctrl_init_exported(mem, mem_len, &{name}_config, sizeof({name}_config), {name}_data,
                                 {name.upper()}_N_DATA, {name}_ints, {name.upper()}_N_INTS, out, err, err_len);
}}

#endif /* {guard} */
"""


def default_name(path: str | Path) -> str:
    """The identifiers' prefix for an output file: its stem as a C identifier ("my-joint.h": my_joint)."""
    stem = re.sub(r"[^A-Za-z0-9_]", "_", Path(path).stem) or "fj_export"
    return stem if not stem[0].isdigit() else "fj_" + stem


def export_c(config: Mapping | Config | str | None, path: str | Path, name: str | None = None) -> Path:
    """Write the header of the controller `config` configures to `path` (atomically); `name` is the
    prefix of its identifiers (default: the file's stem). Returns the path."""
    path = Path(path)
    text = header_text(config, name or default_name(path),
                       source=str(config) if isinstance(config, (str, Path)) else "")
    atomic_write(path, lambda fh: fh.write(text.encode()))
    return path


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="flexjoint export-c",
                                description="Write a C header with a controller's complete, already discretized "
                                            "data (fj_ctrl_init_exported): the firmware runs no configure numerics.")
    p.add_argument("config", help="TOML file, or the name of a shipped configuration")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override one key (as in flexjoint simulate); repeatable")
    p.add_argument("--out", required=True, help="the header to write (atomically: a temporary file, then a rename)")
    p.add_argument("--name", help="prefix of the header's identifiers (default: the file's stem)")
    return p


def main(argv: Iterable[str] | None = None) -> int:
    args = parser().parse_args(list(argv) if argv is not None else None)
    from ..cli import CliError, check_output_path
    check_output_path(args.out, "--out", suffixes={"h"})
    name = args.name or default_name(args.out)
    if not _IDENT.match(name):
        raise CliError(f"--name {name!r} is not a C identifier")
    cfg = Config.load(args.config, args.overrides)
    try:
        text = header_text(cfg, name, source=args.config)
        atomic_write(Path(args.out), lambda fh: fh.write(text.encode()))
    except OSError as exc:
        raise CliError(f"--out {args.out!r}: cannot write it ({exc.strerror or exc})") from None
    print(f"wrote {args.out} ({name}_config, {name}_data, {name}_ints, {name}_init)")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
