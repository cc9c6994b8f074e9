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
import ctypes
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

# Schema: each leaf is (default, kind) with kind one of
#   "float", "int", "str:<choices>", ("floats", n) (n = None: any length 1..8)
SCHEMA: dict[str, dict[str, tuple[Any, Any]]] = {
    "simulation": {
        "duration": (20.0, "float"),          # s
        "dt": (1e-3, "float"),                # sample period [s]
        "plant_substeps": (1, "int"),         # RK4 sub-steps per sample
        "divergence_bound": (1e3, "float"),   # stop when max|x_i| exceeds it
        "log_every": (1, "int"),              # keep every n-th sample in the output (bounded memory)
        "max_output_bytes": (2 ** 31, "int"), # refuse a run whose output arrays would exceed this
    },
    "plant": {
        "I": (1.0, "float"),                  # link inertia [kg m^2]
        "J": (1.0, "float"),                  # motor inertia [kg m^2]
        "K": (40.0, "float"),                 # joint stiffness [N m/rad]
        "Mgl": (5.0, "float"),                # gravity torque [N m]
        "x0": ([0.5, 0.0, 0.0, 0.0], ("floats", 4)),  # [q1, q1', q2, q2'] at t = 0
        "encoder_counts_per_rev": (0, "int"),          # quantization of the measured q1; 0: none
        "measurement_noise_std": (0.0, "float"),       # Gaussian noise on the measured q1 [rad]
        "noise_seed": (1, "int"),                      # seed of the deterministic noise
        "measurement_delay": (0, "int"),               # 0 or 1 sample
    },
    "reference": {                            # y_d = sum A_j sin(w_j t + p_j) [rad]
        "amplitudes": ([1.0], ("floats", None)),
        "frequencies": ([1.0], ("floats", None)),   # rad/s
        "phases": ([0.0], ("floats", None)),        # rad
        "transition_time": (0.0, "float"),          # start-up transition from the measured q1(0) [s]
    },
    "disturbance": {                          # d(t) on the motor [N m]
        "kind": ("none", "str:none,sine,step"),
        "amplitude": (0.0, "float"),
        "frequency": (1.0, "float"),          # rad/s
        "step_time": (0.0, "float"),          # s
    },
    "controller": {
        "kind": ("adsc", "str:open-loop,backstepping,dsc,adsc,lqg,aof"),
        "observer_gains": ([10.0, 50.0, 110.0, 80.0], ("floats", 4)),     # k
        "surface_gains": ([10.0, 9.0, 6.0, 4.0], ("floats", 4)),          # l (ADSC) / c (baselines)
        "filter_time_constants": ([0.2, 0.2, 0.2], ("floats", 3)),        # tau2..tau4 [s]
        "adaptation_gains": ([950.0, 60.0, 830.0, 0.3], ("floats", 4)),   # diag(Lambda)
        "leakage": (0.0, "float"),                                        # eta
        "theta0": ([0.0, 0.0, 0.0, 0.0], ("floats", 4)),                  # theta_hat(0)
        "robust_term": (0.0, "float"),                                    # Delta [N m]
        "open_loop_input": {                                              # u(t) for open-loop [N m]
            "amplitudes": ([1.0], ("floats", None)),
            "frequencies": ([1.0], ("floats", None)),
            "phases": ([0.0], ("floats", None)),
        },
        "torque_limit": (None, "float?"),                                 # abs(u) <= limit [N m]; none
        "theta_bounds": (None, "bounds?"),                                # [[lo, hi] x 4]; none
        "parameter_ranges": (None, "ranges?"),                            # {I=[lo,hi], J, K, Mgl} -> bounds
        "kfilter_init": ("zero", "str:zero,rest"),                        # K-filters' initial state
        "aof": {                                                          # adaptive output feedback (aof.hpp)
            "bandwidth": (5.0, "float"),                                  # w_c [rad/s]: (s + w_c)^4
            "observer_bandwidth": (16.5, "float"),                        # w_o [rad/s]: (s + w_o)^5
            "regressor_bandwidth": (5.0, "float"),                        # lambda [rad/s]
            "forgetting_time": (20.0, "float"),                           # T_f [s] of the drift (inf: none)
            "dead_zone": (0.0, "float"),                                  # [N m]
            "covariance": ([1000.0, 10.0, 4000.0, 0.1], ("floats", 4)),   # diag P0
            "identified_bandwidth": (0.0, "float"),                       # w_ic [rad/s]: Butterworth after identification; 0: off
            "identified_observer_bandwidth": (0.0, "float"),              # w_io [rad/s]: Butterworth after identification; 0: off
            "activity_low": (0.08, "float"),                              # [N m]: rejecting gains start (aof.hpp 8.)
            "activity_high": (0.2, "float"),                              # [N m]: rejecting gains fully in
            "rejection_boost": (1.2, "float"),                            # rejecting / identified radius, >= 1; 1: off
            "rejection_observer_bandwidth": (0.0, "float"),               # w_ro [rad/s]: rejecting observer; 0: boost x w_io
        },
        "max_velocity": (100.0, "float"),                                 # measured-position speed bound [rad/s]
        "max_measurement_step": (0.0, "float"),                           # jump bound per sample [rad]; 0: max_velocity dt
        "max_rejections": (100, "int"),                                   # re-acquire after this many rejections
        "frozen_samples": (50, "int"),                                    # frozen-sensor run length; 0: off
        "frozen_reference_change": (0.01, "float"),                       # ... while y_d moved more [rad]
        "bandwidth": (12.0, "float"),                                     # lqg: closed-loop bandwidth [rad/s]
        "observer_bandwidth": (14.0, "float"),                            # lqg: Kalman filter bandwidth [rad/s]
    },
}
PLANT_CHANGE_KEYS = ("t", "I", "J", "K", "Mgl")

# Integer keys: the range of the C field they are packed into (fj_config), or
# for the Python-only keys their own range. Checked before packing: a value is
# never truncated to the field's width. The meaning (e.g. plant_substeps
# 1..1000) is the C validation's.
_INT32 = (-2 ** 31, 2 ** 31 - 1, "the int32 C field")
INT_RANGES = {
    "simulation.plant_substeps": _INT32,
    "plant.encoder_counts_per_rev": _INT32,
    "plant.measurement_delay": _INT32,
    "plant.noise_seed": (0, 2 ** 64 - 1, "the uint64 C field"),
    "simulation.log_every": (1, 2 ** 62, "a sample stride"),
    "simulation.max_output_bytes": (0, 2 ** 62, "a byte count"),
}
# Bytes of one logged row of a run (api.RUN_FIELDS): t, x(4), u, y_ref, z_hat(4),
# z_hat_true_params(4), theta_hat(4), y_meas as float64; status, flags as int32.
ROW_BYTES = 8 * (1 + 4 + 1 + 1 + 4 + 4 + 4 + 1) + 4 * 2
_PARAM_BITS = {"I": 1, "J": 2, "K": 4, "Mgl": 8}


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
            lo, hi = _float(f"{key}.{name}", pair[0]), _float(f"{key}.{name}", pair[1])
            if not (0 < lo <= hi) and not (name == "Mgl" and 0 <= lo <= hi):
                raise ConfigError(f"{key}.{name}: need 0 < lo <= hi, got [{lo}, {hi}]", _lib.ERR_OUT_OF_RANGE)
            out[name] = [lo, hi]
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
    ctrl = out["controller"]
    if ctrl["theta_bounds"] is not None and ctrl["parameter_ranges"] is not None:
        raise ConfigError("controller.theta_bounds and controller.parameter_ranges: give one, not both")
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

    def to_c(self) -> _lib.Config:
        # a copy of the struct cached while data is unchanged (simulate builds it per call)
        cached = self.__dict__.get("_c")
        if cached is not None and cached[0] == self.data:
            return type(cached[1]).from_buffer_copy(cached[1])
        c = to_c_struct(self.data)
        self._c = (copy.deepcopy(self.data), type(c).from_buffer_copy(c))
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


def _fill_sine(dst: _lib.SineSum, table: dict):
    dst.n_terms = len(table["amplitudes"])
    for j, (a, w, p) in enumerate(zip(table["amplitudes"], table["frequencies"], table["phases"])):
        dst.amplitude[j], dst.frequency[j], dst.phase[j] = a, w, p


def theta_bounds_from_ranges(ranges: dict) -> list[list[float]]:
    """theta = [I + J, Mgl J / K, Mgl, I J / K] (theta = [a1, a2, a3, 1]/b0 in the
    physical parameters), so its box follows from boxes of I, J, K, Mgl."""
    (i0, i1), (j0, j1), (k0, k1), (m0, m1) = (ranges[n] for n in ("I", "J", "K", "Mgl"))
    return [[i0 + j0, i1 + j1], [m0 * j0 / k1, m1 * j1 / k0], [m0, m1], [i0 * j0 / k1, i1 * j1 / k0]]


def effective_theta_bounds(ctrl: dict):
    if ctrl.get("theta_bounds") is not None:
        return ctrl["theta_bounds"]
    if ctrl.get("parameter_ranges") is not None:
        return theta_bounds_from_ranges(ctrl["parameter_ranges"])
    return None


def controller_to_c(ctrl: dict) -> _lib.ControllerConfig:
    c = _lib.ControllerConfig()
    c.kind = _lib.CONTROLLER_KINDS[ctrl["kind"]]
    c.observer_gains[:] = ctrl["observer_gains"]
    c.surface_gains[:] = ctrl["surface_gains"]
    c.filter_time_constants[:] = ctrl["filter_time_constants"]
    c.adaptation_gains[:] = ctrl["adaptation_gains"]
    c.leakage = ctrl["leakage"]
    c.theta0[:] = ctrl["theta0"]
    c.robust_term = ctrl["robust_term"]
    _fill_sine(c.open_loop_input, ctrl["open_loop_input"])
    c.torque_limit = math.inf if ctrl["torque_limit"] is None else ctrl["torque_limit"]
    bounds = effective_theta_bounds(ctrl)
    for i in range(4):
        c.theta_min[i] = -math.inf if bounds is None else bounds[i][0]
        c.theta_max[i] = math.inf if bounds is None else bounds[i][1]
    c.kfilter_init = _lib.KFILTER_INITS[ctrl["kfilter_init"]]
    aof = ctrl["aof"]
    for key in ("bandwidth", "observer_bandwidth", "regressor_bandwidth", "forgetting_time", "dead_zone",
                "identified_bandwidth", "identified_observer_bandwidth", "activity_low", "activity_high",
                "rejection_boost", "rejection_observer_bandwidth"):
        setattr(c.aof, key, aof[key])
    c.aof.covariance[:] = aof["covariance"]
    c.max_velocity = ctrl["max_velocity"]
    c.max_measurement_step = ctrl["max_measurement_step"]
    if not -2 ** 31 <= ctrl["max_rejections"] < 2 ** 31:
        raise ConfigError(f"controller.max_rejections must be >= 1 (got {ctrl['max_rejections']})")
    c.max_rejections = ctrl["max_rejections"]
    if not -2 ** 31 <= ctrl["frozen_samples"] < 2 ** 31:
        raise ConfigError(f"controller.frozen_samples must be >= 0 (got {ctrl['frozen_samples']})")
    c.frozen_samples = ctrl["frozen_samples"]
    c.frozen_reference_change = ctrl["frozen_reference_change"]
    c.bandwidth = ctrl["bandwidth"]
    c.observer_bandwidth = ctrl["observer_bandwidth"]
    return c


def validate_c(data: dict) -> None:
    """The C library's validation of a resolved configuration (create a
    handle, destroy it): ConfigError with the C message and status."""
    cfg = to_c_struct(data)
    handle = _lib.SimHandle()
    err = ctypes.create_string_buffer(512)
    status = _lib.fj_sim_create(ctypes.byref(cfg), ctypes.sizeof(cfg), ctypes.byref(handle), err, len(err))
    if status != _lib.OK:
        raise ConfigError(err.value.decode(errors="replace") or _lib.status_string(status), status)
    _lib.fj_sim_destroy(handle)


def _set_int(struct, field: str, value: int, key: str) -> None:
    setattr(struct, field, value)
    if getattr(struct, field) != value:  # belt and braces: INT_RANGES is checked first
        raise ConfigError(f"{key} = {value} does not fit its C field", _lib.ERR_OUT_OF_RANGE)


def to_c_struct(data: dict) -> _lib.Config:
    """The C fj_config for a resolved configuration."""
    cfg = _lib.Config()
    _lib.check(_lib.fj_config_default(ctypes.byref(cfg), ctypes.sizeof(cfg)), what="fj_config_default")
    sim, plant = data["simulation"], data["plant"]
    cfg.dt = sim["dt"]
    _set_int(cfg, "plant_substeps", sim["plant_substeps"], "simulation.plant_substeps")
    cfg.divergence_bound = sim["divergence_bound"]
    cfg.plant.link_inertia, cfg.plant.motor_inertia = plant["I"], plant["J"]
    cfg.plant.stiffness, cfg.plant.gravity_torque = plant["K"], plant["Mgl"]
    cfg.x0[:] = plant["x0"]
    _fill_sine(cfg.reference, data["reference"])
    cfg.reference_transition_time = data["reference"]["transition_time"]
    _set_int(cfg, "encoder_counts_per_rev", plant["encoder_counts_per_rev"], "plant.encoder_counts_per_rev")
    cfg.measurement_noise_std = plant["measurement_noise_std"]
    if not 0 <= plant["noise_seed"] < 2 ** 64:
        raise ConfigError(f"plant.noise_seed must be 0 .. 2^64 - 1 (got {plant['noise_seed']})")
    _set_int(cfg, "noise_seed", plant["noise_seed"], "plant.noise_seed")
    _set_int(cfg, "measurement_delay", plant["measurement_delay"], "plant.measurement_delay")
    dist = data["disturbance"]
    cfg.disturbance.kind = _lib.DISTURBANCE_KINDS[dist["kind"]]
    cfg.disturbance.amplitude = dist["amplitude"]
    cfg.disturbance.frequency = dist["frequency"]
    cfg.disturbance.step_time = dist["step_time"]
    changes = data["plant_change"]
    cfg.n_plant_changes = len(changes)
    for i, ch in enumerate(changes):
        dst = cfg.plant_changes[i]
        dst.time = ch["t"]
        dst.mask = 0
        for name, attr in (("I", "link_inertia"), ("J", "motor_inertia"), ("K", "stiffness"),
                           ("Mgl", "gravity_torque")):
            if name in ch:
                dst.mask |= _PARAM_BITS[name]
                setattr(dst.params, attr, ch[name])
    cfg.controller = controller_to_c(data["controller"])
    return cfg
