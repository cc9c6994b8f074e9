"""Run configuration: schema with the paper's defaults, TOML loading,
``--set section.key=value`` overrides, type checks, and the conversion to the
C struct.

A configuration is a nested mapping of sections (the TOML file's tables);
missing keys take the defaults below. Type and key errors are raised here as
`ConfigError` naming the key; value checks (positivity, Hurwitz, tau >= dt)
are the C library's, whose messages name the same keys.
"""
from __future__ import annotations

import copy
import json
import math
import numbers
import tomllib
import warnings
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np

from . import _lib
from ._io import read_text
from ._lib import FlexjointError

# The integer keys only the Python package reads (the host-only rows of the key table): their range
# is a Python check. The integer keys of fj_config are checked against their C member (int32_t,
# uint64_t) before packing: a value is never truncated to the member's width. The meaning (e.g.
# plant_substeps 1..1000) is the C validation's.
_INT32 = (-2 ** 31, 2 ** 31 - 1, "the int32 C field")
_UINT64 = (0, 2 ** 64 - 1, "the uint64 C field")
_HOST_INT_RANGES = {
    "simulation.log_every": (1, 2 ** 62, "a sample stride"),
    "simulation.max_output_bytes": (0, 2 ** 62, "a byte count"),
}
PLANT_CHANGE_KEYS = ("t", "I", "J", "K", "Mgl")
_PARAM_BITS = {"I": 1, "J": 2, "K": 4, "Mgl": 8}  # FJ_PLANT_CHANGE_I, _J, _K, _MGL


def _kind(key: _lib.Key):
    """The schema kind of a key of the library's table."""
    t = key.type
    if t == _lib.KEY_DOUBLE:
        return "float" if key.count == 1 else ("floats", key.count)
    if t in (_lib.KEY_INT32, _lib.KEY_UINT64, _lib.KEY_HOST_INT):
        return "int"
    if t == _lib.KEY_HOST_DOUBLE:
        return "float"
    if t == _lib.KEY_OPTIONAL:
        return "float?"
    if t == _lib.KEY_ENUM:
        return "str:" + ",".join(key.choices)
    if t == _lib.KEY_LIST:
        return ("floats", None)
    if t == _lib.KEY_PAIRS:
        return "bounds?"
    if t == _lib.KEY_RANGES:
        return "ranges?"
    raise AssertionError(f"{key.path}: no schema kind for key type {t}")  # pragma: no cover


def _default(key: _lib.Key, c: _lib.ConfigStruct):
    """A key's default in the schema's terms, from fj_config_default (or the row, for a host key)."""
    if key.type == _lib.KEY_HOST_DOUBLE:
        return float(key.host_default)
    if key.type == _lib.KEY_HOST_INT:
        return int(key.host_default)
    v = c[key.path]
    if key.type == _lib.KEY_OPTIONAL:
        return None if math.isinf(v) else v
    if key.type == _lib.KEY_PAIRS:
        return None if all(lo == -math.inf and hi == math.inf for lo, hi in v) else v
    if key.type == _lib.KEY_RANGES:
        return None if all(math.isnan(x) for pair in v for x in pair) else dict(zip(("I", "J", "K", "Mgl"), v))
    return v


def _schema() -> dict:
    """Schema: each leaf is (default, kind) with kind one of "float", "int", "str:<choices>",
    ("floats", n) (n = None: any length 0..MAX_SINE_TERMS), "float?" (None = none), "bounds?",
    "ranges?"; the nesting is the TOML tables'. Every key, default and choice is the library's key
    table (flexjoint.h: fj_key_at, fj_config_default), in its order; plant_change is handled on its own."""
    defaults_struct = _lib.ConfigStruct()
    out: dict = {}
    for key in _lib.KEYS:
        if key.internal or key.type == _lib.KEY_CHANGES:
            continue
        *sections, leaf = key.path.split(".")
        node = out
        for name in sections:
            node = node.setdefault(name, {})
        node[leaf] = (_default(key, defaults_struct), _kind(key))
    return out


SCHEMA: dict[str, dict[str, tuple[Any, Any]]] = _schema()
INT_RANGES = {k.path: (_UINT64 if k.type == _lib.KEY_UINT64 else _HOST_INT_RANGES.get(k.path, _INT32))
              for k in _lib.KEYS if k.type in (_lib.KEY_INT32, _lib.KEY_UINT64, _lib.KEY_HOST_INT)}
# Bytes of one logged row of a run (api.RUN_FIELDS): the library's output signals of fj_sim_run.
ROW_BYTES = sum(o.cols * o.itemsize for o in _lib.SIM_OUTPUTS)


class ConfigError(FlexjointError, ValueError):
    """Invalid configuration: unknown key, wrong type or invalid value."""

    def __init__(self, message: str, status: int = _lib.ERR_OUT_OF_RANGE):
        super().__init__(message, status)


class ConfigWarning(UserWarning):
    """A valid but probably unintended configuration (e.g. a plant change after the run's end)."""


def _defaults(schema) -> dict:
    out = {}
    for key, spec in schema.items():
        out[key] = _defaults(spec) if isinstance(spec, dict) else copy.deepcopy(spec[0])
    return out


def defaults() -> dict:
    """The paper's scenario (printed ADSC gains, eta = 0, theta_hat(0) = 0)."""
    d = _defaults(SCHEMA)
    d["plant_change"] = []
    return d


def _is_number(v) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, (bool, np.bool_))


def _plain(v):
    """NumPy scalars and arrays (and tuples) as plain Python numbers and lists."""
    if isinstance(v, np.ndarray):
        return _plain(v.tolist())
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    return v


def _float(key: str, value) -> float:
    try:
        return float(value)
    except OverflowError:
        raise ConfigError(f"{key}: {value} is too large for a double", _lib.ERR_OUT_OF_RANGE) from None


def _coerce(key: str, value, kind):
    value = _plain(value)
    if kind == "float":
        if not _is_number(value):
            raise ConfigError(f"{key}: expected a number, got {value!r}", _lib.ERR_NOT_FINITE
                              if isinstance(value, str) and value.lower() in ("nan", "inf") else
                              _lib.ERR_OUT_OF_RANGE)
        return _float(key, value)
    if kind == "int":
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        if not isinstance(value, numbers.Integral) or isinstance(value, bool):
            raise ConfigError(f"{key}: expected an integer, got {value!r}")
        value = int(value)
        lo, hi, what = INT_RANGES.get(key, _INT32)
        if not lo <= value <= hi:
            raise ConfigError(f"{key} = {value} is outside the range of {what} ({lo} .. {hi}); "
                              "it would not be used as given", _lib.ERR_OUT_OF_RANGE)
        return value
    if kind == "float?":
        return None if value is None else _coerce(key, value, "float")
    if kind == "bounds?":
        if value is None:
            return None
        if (not isinstance(value, (list, tuple)) or len(value) != 4 or
                not all(isinstance(p, (list, tuple)) and len(p) == 2 and all(_is_number(v) for v in p)
                        for p in value)):
            raise ConfigError(f"{key}: expected 4 pairs [[lo, hi], [lo, hi], [lo, hi], [lo, hi]], got {value!r}",
                              _lib.ERR_BAD_LENGTH)
        return [[_float(key, lo), _float(key, hi)] for lo, hi in value]
    if kind == "ranges?":
        if value is None:
            return None
        if not isinstance(value, Mapping):
            raise ConfigError(f"{key}: expected a table {{I=[lo, hi], J=[lo, hi], K=[lo, hi], Mgl=[lo, hi]}}")
        out = {}
        for name in ("I", "J", "K", "Mgl"):
            if name not in value:
                raise ConfigError(f"{key}.{name}: missing (a [lo, hi] range)")
            pair = _plain(value[name])
            if not (isinstance(pair, (list, tuple)) and len(pair) == 2 and all(_is_number(v) for v in pair)):
                raise ConfigError(f"{key}.{name}: expected [lo, hi], got {pair!r}")
            out[name] = [_float(f"{key}.{name}", pair[0]), _float(f"{key}.{name}", pair[1])]  # 0 < lo <= hi: C
        unknown = [k for k in value if k not in ("I", "J", "K", "Mgl")]
        if unknown:
            raise ConfigError(f"unknown key {key}.{unknown[0]!r} (known: I, J, K, Mgl)")
        return out
    if isinstance(kind, str) and kind.startswith("str:"):
        choices = kind[4:].split(",")
        if not isinstance(value, str) or value not in choices:
            raise ConfigError(f"{key}: expected one of {', '.join(choices)}, got {value!r}",
                              _lib.ERR_BAD_KIND)
        return value
    if isinstance(kind, tuple) and kind[0] == "floats":
        n = kind[1]
        if _is_number(value) and n is None:
            value = [value]
        if not isinstance(value, (list, tuple)) or not all(_is_number(v) for v in value):
            raise ConfigError(f"{key}: expected a list of numbers, got {value!r}")
        if n is not None and len(value) != n:
            raise ConfigError(f"{key}: expected {n} numbers, got {len(value)}", _lib.ERR_BAD_LENGTH)
        if n is None and not 0 <= len(value) <= _lib.MAX_SINE_TERMS:
            raise ConfigError(f"{key}: at most {_lib.MAX_SINE_TERMS} terms, got {len(value)}",
                              _lib.ERR_BAD_LENGTH)
        return [_float(key, v) for v in value]
    raise AssertionError(kind)  # pragma: no cover


def _merge(prefix: str, schema: dict, target: dict, source: Mapping):
    if not isinstance(source, Mapping):
        raise ConfigError(f"{prefix or 'configuration'}: expected a table, got {source!r}")
    for key, value in source.items():
        full = f"{prefix}.{key}" if prefix else key
        if key not in schema:
            known = ", ".join(sorted(schema))
            raise ConfigError(f"unknown key {full!r} (known keys here: {known})")
        spec = schema[key]
        if isinstance(spec, dict):
            _merge(full, spec, target[key], value)
        else:
            target[key] = _coerce(full, value, spec[1])


def _plant_changes(value) -> list[dict]:
    value = _plain(value)
    if isinstance(value, Mapping):
        value = [value]
    if not isinstance(value, (list, tuple)):
        raise ConfigError(f"plant_change: expected a list of tables like {{t=10.0, Mgl=7.5}}, got {value!r}")
    if len(value) > _lib.MAX_PLANT_CHANGES:
        raise ConfigError(f"plant_change: at most {_lib.MAX_PLANT_CHANGES} changes, got {len(value)}")
    out = []
    for i, change in enumerate(value):
        key = f"plant_change[{i}]"
        if not isinstance(change, Mapping):
            raise ConfigError(f"{key}: expected a table like {{t=10.0, Mgl=7.5}}, got {change!r}")
        unknown = [k for k in change if k not in PLANT_CHANGE_KEYS]
        if unknown:
            raise ConfigError(f"unknown key {key}.{unknown[0]!r} (known: {', '.join(PLANT_CHANGE_KEYS)})")
        if "t" not in change:
            raise ConfigError(f"{key}.t: missing (the time of the change, s)")
        if len(change) < 2:
            raise ConfigError(f"{key}: names no parameter to change (I, J, K or Mgl)")
        out.append({k: _coerce(f"{key}.{k}", v, "float") for k, v in change.items()})
    return out


def resolve(config: Mapping | None = None) -> dict:
    """Defaults overlaid with `config` (a nested mapping), type-checked."""
    if isinstance(config, Config):
        return copy.deepcopy(config.data)
    out = defaults()
    if config is None:
        return out
    if not isinstance(config, Mapping):
        raise ConfigError(f"configuration: expected a mapping of sections, got {type(config).__name__}")
    rest = {k: v for k, v in config.items() if k != "plant_change"}
    _merge("", SCHEMA, out, rest)
    if "plant_change" in config:
        out["plant_change"] = _plant_changes(config["plant_change"])
    for section in ("reference",):
        _check_sine_lengths(section, out[section])
    _check_sine_lengths("controller.open_loop_input", out["controller"]["open_loop_input"])
    duration = out["simulation"]["duration"]
    if not math.isfinite(duration) or duration < 0:
        raise ConfigError(f"simulation.duration must be finite and >= 0 (got {duration})",
                          _lib.ERR_NON_POSITIVE)
    sample_count(out)
    for i, change in enumerate(out["plant_change"]):
        # A change after the end never happens in a run of `duration`: said, not
        # rejected (a shortened run of a longer scenario is legitimate; a
        # Simulation can also be stepped past the duration). t < 0 is rejected by C.
        if math.isfinite(change["t"]) and change["t"] > duration:
            warnings.warn(f"plant_change[{i}].t = {change['t']:g} s is after the end of the run "
                          f"(simulation.duration = {duration:g} s): it does not happen in simulate()",
                          ConfigWarning, stacklevel=2)
    return out


def sample_count(data: dict) -> int:
    """Samples of a run from t = 0 to simulation.duration (both ends)."""
    sim = data["simulation"]
    duration, dt = sim["duration"], sim["dt"]
    if not (math.isfinite(dt) and dt > 0):
        raise ConfigError(f"simulation.dt must be finite and > 0 (got {dt})",
                          _lib.ERR_NOT_FINITE if not math.isfinite(dt) else _lib.ERR_NON_POSITIVE)
    n = duration / dt
    if not math.isfinite(n) or n > 2 ** 53:
        raise ConfigError(f"simulation.duration / simulation.dt = {duration:g} s / {dt:g} s is too many "
                          "samples to count (more than 2^53)", _lib.ERR_OUT_OF_RANGE)
    return int(round(n)) + 1


def _human_bytes(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n < 1024 or unit == "PiB":
            return f"{n:.3g} {unit}" if unit != "B" else f"{int(n)} B"
        n /= 1024
    return f"{n} B"  # pragma: no cover


def output_rows(n_steps: int, log_every: int) -> int:
    """Rows kept of n_steps samples when every log_every-th is kept (the first always)."""
    return -(-n_steps // log_every)


def check_output_size(data: dict, n_steps: int) -> int:
    """Bytes the output arrays of n_steps samples take; ConfigError above
    simulation.max_output_bytes (before anything is allocated)."""
    sim = data["simulation"]
    rows = output_rows(n_steps, sim["log_every"])
    need = rows * ROW_BYTES
    if need > sim["max_output_bytes"]:
        shrink = -(-need // max(sim["max_output_bytes"], 1))
        raise ConfigError(
            f"the run's output would take {_human_bytes(need)} ({rows} rows of {ROW_BYTES} B; "
            f"simulation.max_output_bytes = {_human_bytes(sim['max_output_bytes'])}): keep fewer samples with "
            f"simulation.log_every = {sim['log_every'] * shrink} or more, shorten simulation.duration, "
            "or raise simulation.max_output_bytes", _lib.ERR_OUT_OF_RANGE)
    return need


def _check_sine_lengths(section: str, table: dict):
    n = {len(table[k]) for k in ("amplitudes", "frequencies", "phases")}
    if len(n) != 1:
        raise ConfigError(f"{section}: amplitudes, frequencies and phases must have the same length "
                          f"(got {len(table['amplitudes'])}, {len(table['frequencies'])}, "
                          f"{len(table['phases'])})", _lib.ERR_BAD_LENGTH)


def parse_value(text: str):
    """A --set value: any TOML value (number, string, list, inline table);
    a bare word that is not valid TOML is taken as a string."""
    if "\n" in text or "\r" in text:
        raise ConfigError(f"--set value {text!r}: must be on one line")
    try:
        doc = tomllib.loads(f"v = {text}")
    except tomllib.TOMLDecodeError:
        return text
    except RecursionError:
        raise ConfigError(f"--set value {text[:40]!r}...: nested too deeply") from None
    if set(doc) != {"v"}:  # pragma: no cover - a single line cannot define another key
        raise ConfigError(f"--set value {text!r}: not one TOML value")
    return doc["v"]


def apply_override(data: dict, assignment: str) -> None:
    """Apply one ``section.key=value`` (key paths may be deeper, e.g.
    ``controller.open_loop_input.amplitudes=[2.0]``; ``plant_change=[...]``)."""
    if "=" not in assignment:
        raise ConfigError(f"--set {assignment!r}: expected section.key=value")
    path, text = assignment.split("=", 1)
    path = path.strip()
    value = parse_value(text.strip())
    keys = path.split(".")
    if keys == ["plant_change"]:
        data["plant_change"] = value
        return
    node = data
    for i, key in enumerate(keys[:-1]):
        child = node.get(key)
        if not isinstance(child, dict):
            child = {}
            node[key] = child
        node = child
    node[keys[-1]] = value


class Config:
    """A resolved configuration (defaults filled in, types checked)."""

    def __init__(self, data: Mapping | None = None):
        self.data = resolve(data)
        validate_c(self.data)

    @classmethod
    def load(cls, path: str | Path | None = None, overrides: Iterable[str] = ()) -> "Config":
        """From a TOML file (or the defaults, path None, or a shipped name like
        "paper"), then ``--set`` overrides, applied in order."""
        raw: dict = {}
        if path is not None:
            raw = load_toml(path)
        for assignment in overrides:
            apply_override(raw, assignment)
        return cls(raw)

    @classmethod
    def preset(cls, name: str) -> "Config":
        """The C library's preset `name` (fj_config_preset; the names: flexjoint._lib.PRESETS): the
        fj_config keys of the shipped file of that name as the library holds them (presets.def,
        generated from the file), the host-only keys (simulation.duration, ...) at their defaults.
        Equal to Config.load(name) while presets.def is fresh (pytest test_presets)."""
        return cls(from_c_struct(_lib.preset_struct(name)))

    def to_dict(self) -> dict:
        return copy.deepcopy(self.data)

    def to_json(self) -> str:
        # cached while data is unchanged (an equality check is a fraction of json.dumps; simulate calls it per run)
        cached = self.__dict__.get("_json")
        if cached is not None and cached[0] == self.data:
            return cached[1]
        text = json.dumps(self.data, sort_keys=True)
        self._json = (copy.deepcopy(self.data), text)
        return text

    @property
    def n_samples(self) -> int:
        return sample_count(self.data)

    def to_c(self) -> _lib.ConfigStruct:
        """The C fj_config (a ConfigStruct: read and write it by key, ``c["plant.K"]``)."""
        # a copy of the struct cached while data is unchanged (simulate builds it per call)
        cached = self.__dict__.get("_c")
        if cached is not None and cached[0] == self.data:
            return cached[1].copy()
        c = to_c_struct(self.data)
        self._c = (copy.deepcopy(self.data), c.copy())
        return c

    def __repr__(self) -> str:
        return f"Config({self.data!r})"


SHIPPED = Path(__file__).resolve().parent / "configs"


def shipped_names() -> list[str]:
    """Names of the configurations shipped with the package (--config NAME)."""
    return sorted(q.stem for q in SHIPPED.glob("*.toml"))


def load_toml(path: str | Path) -> dict:
    p = Path(path)
    if not p.exists() and (SHIPPED / f"{path}.toml").exists():
        p = SHIPPED / f"{path}.toml"
    if not p.exists() and not p.is_symlink():
        shipped = ", ".join(shipped_names())
        raise ConfigError(f"configuration file {str(path)!r} not found (shipped: {shipped})")
    try:
        # _io.read_text: a FIFO with no writer, a device or a huge file is an error, not a hang
        return tomllib.loads(read_text(p, "configuration file", ConfigError))
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: invalid TOML: {exc}") from None
    except RecursionError:
        raise ConfigError(f"{path}: invalid TOML: nested too deeply") from None
    except OSError as exc:
        raise ConfigError(f"configuration file {str(path)!r}: {exc.strerror or exc}") from None


def theta_bounds_from_ranges(ranges: dict) -> list[list[float]]:
    """The theta box of controller.parameter_ranges, as the library maps it (fj_theta_box):
    theta = [I + J, Mgl J / K, Mgl, I J / K] (theta = [a1, a2, a3, 1]/b0 in the physical
    parameters), so its box follows from boxes of I, J, K, Mgl."""
    r = np.ascontiguousarray([x for n in ("I", "J", "K", "Mgl") for x in ranges[n]], dtype=np.float64)
    box = np.empty(8)
    status = _lib.fj_theta_box(_lib.array_ptr(r), 8, _lib.array_ptr(box), 8)
    if status != _lib.OK:
        raise ConfigError(f"controller.parameter_ranges: need 0 < lo <= hi for each of I, J, K (Mgl: 0 <= lo), got "
                          f"{ranges}", status)
    return [[float(box[2 * i]), float(box[2 * i + 1])] for i in range(4)]


def effective_theta_bounds(ctrl: dict):
    if ctrl.get("theta_bounds") is not None:
        return ctrl["theta_bounds"]
    if ctrl.get("parameter_ranges") is not None:
        return theta_bounds_from_ranges(ctrl["parameter_ranges"])
    return None


def validate_c(data: dict) -> None:
    """The C library's validation of a resolved configuration (create a
    handle, destroy it): ConfigError with the C message and status."""
    cfg = to_c_struct(data)
    status, handle, message = _lib.create(_lib.fj_sim_create, cfg.buffer, _lib.SimHandle)
    if status != _lib.OK:
        raise ConfigError(message, status)
    _lib.fj_sim_destroy(handle)


def _lookup(data: dict, path: str):
    node = data
    for name in path.split("."):
        node = node[name]
    return node


def _pack_int(c: _lib.ConfigStruct, path: str, value: int) -> None:
    lo, hi, what = INT_RANGES.get(path, _INT32)
    if not lo <= value <= hi:  # belt and braces: resolve checked INT_RANGES already
        raise ConfigError(f"{path} = {value} does not fit its C field ({what})", _lib.ERR_OUT_OF_RANGE)
    c[path] = value


def from_c_struct(c: _lib.ConfigStruct) -> dict:
    """A configuration (nested mapping, schema terms) from a C fj_config: the inverse of to_c_struct for
    every key in fj_config; the host-only keys take their defaults."""
    out = defaults()
    for key in _lib.KEYS:
        if key.internal:
            continue
        if key.type == _lib.KEY_CHANGES:
            out["plant_change"] = [{"t": ch[0], **{n: ch[2 + i] for i, n in enumerate(("I", "J", "K", "Mgl"))
                                                   if ch[1] & _PARAM_BITS[n]}} for ch in c[key.path]]
            continue
        if key.host_only:
            continue
        *sections, leaf = key.path.split(".")
        node = out
        for name in sections:
            node = node[name]
        node[leaf] = _default(key, c)
    return out


def to_c_struct(data: dict) -> _lib.ConfigStruct:
    """The C fj_config for a resolved configuration: fj_config_default, then every key of the
    library's table from `data` (the conversion is the table's: no field list here)."""
    c = _lib.ConfigStruct()
    for key in _lib.KEYS:
        if key.offset is None or key.internal:
            continue
        path, t = key.path, key.type
        if t == _lib.KEY_CHANGES:
            changes = []
            for ch in data["plant_change"]:
                p = {n: ch.get(n, 0.0) for n in ("I", "J", "K", "Mgl")}
                mask = sum(_PARAM_BITS[n] for n in ("I", "J", "K", "Mgl") if n in ch)
                changes.append((ch["t"], mask, p["I"], p["J"], p["K"], p["Mgl"]))
            c[path] = changes
            continue
        value = _lookup(data, path)
        if t in (_lib.KEY_INT32, _lib.KEY_UINT64):
            _pack_int(c, path, value)
        elif t == _lib.KEY_OPTIONAL:
            c[path] = math.inf if value is None else value
        elif t == _lib.KEY_PAIRS:
            c[path] = [[-math.inf, math.inf]] * key.count if value is None else value
        elif t == _lib.KEY_RANGES:
            c[path] = [[math.nan, math.nan]] * 4 if value is None else [value[n] for n in ("I", "J", "K", "Mgl")]
        else:  # DOUBLE, ENUM (by name), LIST (values and count)
            c[path] = value
    return c
