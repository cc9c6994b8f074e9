"""Sweep specifications: parsing, validation and the expansion into runs.

A spec (TOML file or mapping) has

- ``base``: a shipped configuration name (as ``--config``) or a TOML path
  (relative paths are taken from the spec file's folder first);
- ``[set]``: overrides of the base, ``"section.key" = value`` (list items by
  index: ``"controller.surface_gains[0]" = 2.0``; ``[*]`` sets every item to the value:
  ``"controller.filter_time_constants[*]" = 0.02``);
- ``[grid]``: ``"key" = [v0, v1, ...]``, every combination of these values;
  ``"key" = { scale = [f0, f1, ...] }`` gives the values ``f * base value`` (the shipped
  gains x 0.5..2, whatever they are; resolved when the spec is read, so the table holds the
  absolute values); also in ``[zip]``;
- the true plant off the controller's nominal model: ``"plant_change[i].K"`` (``t``, ``I``,
  ``J``, ``K``, ``Mgl``) sets a field of the i-th plant change (``i`` up to the number the
  base has; a new change starts at ``t = 0`` with the plant's values, a change that changes
  nothing until its swept fields are set), so ``"plant_change[0].K" = { scale = [0.7, 1.3] }`` is K +-30 % from t = 0 while
  the controller keeps its nominal model, as `flexjoint reproduce` runs its corners);
- ``[zip]``: ``"key" = [v0, v1, ...]`` lists of one common length that vary
  together as ONE axis (e.g. all three filter constants scaled by one knob),
  crossed with the grid;
- ``[random]``: ``n`` samples drawn with ``seed``, crossed with the grid:
  ``"key" = { uniform = [lo, hi] }``, ``{ log_uniform = [lo, hi] }``,
  ``{ normal = [mean, std] }`` (optionally ``bounds = [lo, hi]``: truncated by
  redrawing), ``{ integers = [lo, hi] }`` (inclusive, e.g. noise seeds),
  ``{ choice = [a, b, ...] }``;
- ``[metrics]``: ``name = { argument = value, ... }`` (or ``name = true``) of the
  functions in `flexjoint.sweep.metrics.METRICS`; an entry with
  ``metric = "max_abs_error"`` is that metric under its own column name, so
  the same metric can be recorded with several arguments;
- ``[reference_samples]`` (optional): ``file = "traj.csv"`` (CSV with a header row or .npz; a relative
  path from the spec file's folder first), ``t = "t"``, ``y = "y_d"`` (the column names): every run's
  reference is y_d(t) from these samples (reference.kind = samples: `flexjoint.ReferenceSamples.from_file`,
  a quintic spline, refused where y_d^(0..4) would jump; the base keeps reference.kind = "sines", which
  the samples replace, and cannot be "moves"); the samples must end at rest if a run's
  simulation.duration goes past their last time (checked for the base and every swept duration). The
  fingerprint holds the samples themselves, so --resume refuses a changed file;
- ``[options]`` (optional): ``batch_size`` (runs per task), ``chunk_rows``
  (rows per Parquet chunk file), ``max_memory_bytes`` (the sweep-level memory budget,
  default 2 GiB: a sweep whose table, run buffers and bookkeeping would need more is
  refused before anything runs or is written).

Sizes: every run honours ``simulation.log_every`` and ``simulation.max_output_bytes`` as
`flexjoint.simulate` does (the base, each grid / zip value and each distribution's extremes
are checked when the spec is read); ``integers`` draws within int64, or within uint64 when
``hi`` is beyond it (``plant.noise_seed``).

Run ``r`` is grid point ``r // n`` and sample ``r % n``. Sample ``j``'s values
come from ``numpy.random.default_rng([seed, j])`` (a key's draws in the order
of the spec), so a run's values depend only on the spec and its index, never
on the scheduler or the worker count, and every grid point sees the same
samples (common random numbers: differences between grid points are not
sampling noise).
"""
from __future__ import annotations

import copy
import hashlib
import json
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .. import _lib
from .._io import read_text
from .._lib import FlexjointError
from ..config import SCHEMA, SHIPPED, Config, ConfigError, _coerce, check_output_size, load_toml

SPEC_KEYS = ("base", "set", "grid", "zip", "random", "metrics", "options", "reference_samples", "description", "name")
DISTRIBUTIONS = ("uniform", "log_uniform", "normal", "integers", "choice")
_KEY_RE = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*)*)(?:\[(\d+|\*)\])?$")
_CHANGE_RE = re.compile(r"^plant_change\[(\d+)\]\.([A-Za-z_][A-Za-z0-9_]*)$")
CHANGE_FIELDS = ("t", "I", "J", "K", "Mgl")
ALL = -1   # KeyPath.index of key[*]: every item
_RESERVED_COLUMNS = ("run", "status", "diverged_at", "wall_time", "message")
INT64_MIN, INT64_MAX, UINT64_MAX = -2 ** 63, 2 ** 63 - 1, 2 ** 64 - 1
OPTION_KEYS = ("batch_size", "chunk_rows", "max_memory_bytes")


class SpecError(ConfigError):
    """Invalid sweep spec; the message names the key."""


@dataclass(frozen=True)
class KeyPath:
    """A configuration key: dotted path, optional list index."""
    text: str
    path: tuple[str, ...]
    index: int | None
    kind: Any   # the schema kind of the leaf
    change: tuple[int, str] | None = None   # plant_change[i].field: (i, field)

    def get(self, data: Mapping):
        if self.change is not None:
            i, name = self.change
            changes = data.get("plant_change") or []
            if i < len(changes) and name in changes[i]:
                return changes[i][name]
            return 0.0 if name == "t" else data["plant"][name]
        node = data
        for k in self.path:
            node = node[k]
        if self.index == ALL:
            return node[0]
        return node if self.index is None else node[self.index]

    def set(self, data: dict, value) -> None:
        if self.change is not None:
            i, name = self.change
            changes = [dict(c) for c in (data.get("plant_change") or [])]   # copies: the base is shared
            plant = data.get("plant") or {}
            while len(changes) <= i:   # a new change changes nothing until its fields are set
                changes.append({"t": 0.0, **{k: plant[k] for k in CHANGE_FIELDS[1:] if k in plant}})
            changes[i][name] = value
            data["plant_change"] = changes
            return
        node = data
        for k in self.path[:-1]:
            node = node.setdefault(k, {})
        if self.index is None:
            node[self.path[-1]] = value
        elif self.index == ALL:
            node[self.path[-1]] = [value] * len(node[self.path[-1]])
        else:
            lst = node[self.path[-1]]
            lst[self.index] = value


def parse_key(text: str, where: str, resolved_base: Mapping) -> KeyPath:
    """Check `text` names a leaf of the configuration schema (an index only on a
    list-valued key, within its length)."""
    if not isinstance(text, str):
        raise SpecError(f"{where}: key {text!r} is not a string")
    c = _CHANGE_RE.match(text.strip())
    if c:
        i, name = int(c.group(1)), c.group(2)
        if name not in CHANGE_FIELDS:
            raise SpecError(f"{where}: {text!r}: a plant change has the fields {', '.join(CHANGE_FIELDS)}")
        have = len(resolved_base.get("plant_change") or [])
        if i > have or i >= _lib.MAX_PLANT_CHANGES:
            raise SpecError(f"{where}: {text!r}: index {i} out of range (the base has {have} plant "
                            f"change(s); a new one is index {have}, at most {_lib.MAX_PLANT_CHANGES} in all)")
        return KeyPath(text.strip(), ("plant_change", str(i), name), None, "float", (i, name))
    m = _KEY_RE.match(text.strip())
    if not m:
        raise SpecError(f"{where}: {text!r} is not a configuration key (expected section.key or "
                        f"section.key[i])")
    path = tuple(m.group(1).split("."))
    index = None if m.group(2) is None else ALL if m.group(2) == "*" else int(m.group(2))
    node: Any = SCHEMA
    for i, k in enumerate(path):
        if not isinstance(node, dict) or k not in node:
            here = ".".join(path[:i]) or "the configuration"
            known = ", ".join(sorted(node)) if isinstance(node, dict) else "none (a leaf)"
            raise SpecError(f"{where}: unknown key {text!r} ({here} has: {known})")
        node = node[k]
    if isinstance(node, dict):
        raise SpecError(f"{where}: {text!r} is a table, not a value (its keys: {', '.join(sorted(node))})")
    kind = node[1]
    if index is not None:
        if not (isinstance(kind, tuple) and kind[0] == "floats"):
            raise SpecError(f"{where}: {text!r}: {'.'.join(path)} is not a list, it has no index")
        length = len(KeyPath(text, path, None, kind).get(resolved_base))
        if index >= length:
            raise SpecError(f"{where}: {text!r}: index {index} out of range ({'.'.join(path)} has {length} "
                            f"values in the base configuration)")
    return KeyPath(text.strip(), path, index, kind)


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


@dataclass(frozen=True)
class Distribution:
    key: KeyPath
    kind: str
    params: tuple
    bounds: tuple | None = None

    def draw(self, rng: np.random.Generator):
        if self.kind == "uniform":
            return float(rng.uniform(self.params[0], self.params[1]))
        if self.kind == "log_uniform":
            lo, hi = math.log(self.params[0]), math.log(self.params[1])
            return float(math.exp(rng.uniform(lo, hi)))
        if self.kind == "normal":
            mean, std = self.params
            for _ in range(10000):
                v = float(rng.normal(mean, std))
                if self.bounds is None or self.bounds[0] <= v <= self.bounds[1]:
                    return v
            raise SpecError(f"random.{self.key.text!r}: no normal draw inside bounds {list(self.bounds)} "
                            f"in 10000 tries")
        if self.kind == "integers":
            lo, hi = self.params
            if hi > INT64_MAX:   # the uint64 range (plant.noise_seed): the same generator, its uint64 draw
                return int(rng.integers(lo, hi, endpoint=True, dtype=np.uint64))
            return int(rng.integers(lo, hi, endpoint=True))
        if self.kind == "choice":
            return self.params[int(rng.integers(0, len(self.params)))]
        raise AssertionError(self.kind)  # pragma: no cover

    def extremes(self) -> list:
        if self.kind in ("uniform", "log_uniform", "integers"):
            return list(self.params)
        if self.kind == "normal":
            return list(self.bounds) if self.bounds else [self.params[0]]
        return list(self.params)


def _distribution(key: KeyPath, value) -> Distribution:
    where = f"random.{key.text!r}"
    if not isinstance(value, Mapping):
        raise SpecError(f"{where}: expected a table like {{ uniform = [lo, hi] }}, got {value!r}")
    kinds = [k for k in value if k in DISTRIBUTIONS]
    unknown = [k for k in value if k not in DISTRIBUTIONS and k != "bounds"]
    if unknown:
        raise SpecError(f"{where}: unknown entry {unknown[0]!r} (distributions: {', '.join(DISTRIBUTIONS)}; "
                        f"and bounds for normal)")
    if len(kinds) != 1:
        raise SpecError(f"{where}: give exactly one distribution of {', '.join(DISTRIBUTIONS)}")
    kind = kinds[0]
    p = value[kind]
    if kind == "choice":
        if not isinstance(p, list) or not p:
            raise SpecError(f"{where}: choice needs a non-empty list of values")
        params = tuple(p)
    else:
        if not (isinstance(p, list) and len(p) == 2 and all(_is_number(v) for v in p)):
            raise SpecError(f"{where}: {kind} needs two numbers, got {p!r}")
        params = tuple(float(v) for v in p) if kind != "integers" else tuple(p)
        if kind == "integers" and not all(isinstance(v, int) for v in p):
            raise SpecError(f"{where}: integers needs two integers [lo, hi], got {p!r}")
        if kind == "integers" and not (INT64_MIN <= p[0] and p[1] <= INT64_MAX or 0 <= p[0] and p[1] <= UINT64_MAX):
            raise SpecError(f"{where}: integers needs lo and hi within -2^63 .. 2^63 - 1, or within 0 .. 2^64 - 1, "
                            f"got {p!r}")
        if not all(math.isfinite(v) for v in params):
            raise SpecError(f"{where}: {kind} parameters must be finite, got {p!r}")
        if kind in ("uniform", "log_uniform", "integers") and not params[0] <= params[1]:
            raise SpecError(f"{where}: {kind} needs lo <= hi, got {p!r}")
        if kind == "log_uniform" and params[0] <= 0:
            raise SpecError(f"{where}: log_uniform needs 0 < lo, got {p!r}")
        if kind == "normal" and params[1] < 0:
            raise SpecError(f"{where}: normal needs std >= 0, got {p!r}")
    bounds = None
    if "bounds" in value:
        b = value["bounds"]
        if kind != "normal":
            raise SpecError(f"{where}: bounds apply to normal only (the {kind} range is its bounds)")
        if not (isinstance(b, list) and len(b) == 2 and all(_is_number(v) for v in b) and b[0] <= b[1]):
            raise SpecError(f"{where}: bounds needs [lo, hi] with lo <= hi, got {b!r}")
        bounds = (float(b[0]), float(b[1]))
    return Distribution(key, kind, params, bounds)


@dataclass(frozen=True)
class MetricSpec:
    column: str
    metric: str
    args: dict


@dataclass
class SweepSpec:
    """A parsed, validated sweep (see the module doc for the format)."""
    base: str | None
    base_data: dict                      # the raw base configuration with [set] applied
    grid: list[tuple[KeyPath, list]]
    zipped: list[tuple[KeyPath, list]]
    random: list[Distribution]
    n_samples: int                       # 1 if there is no [random]
    seed: int
    metrics: list[MetricSpec]
    batch_size: int | None = None
    chunk_rows: int | None = None
    max_memory_bytes: int | None = None
    source: dict = field(default_factory=dict)   # the spec as given (for DIR/spec.json)
    reference_samples: Any = None                # flexjoint.ReferenceSamples of [reference_samples], or None

    # -- the runs -------------------------------------------------------------------------
    @property
    def axes(self) -> list[tuple[KeyPath, list]]:
        """Grid axes in order (the zip group counts as one axis, listed by its first key)."""
        return list(self.grid)

    @property
    def n_grid(self) -> int:
        n = 1
        for _, vals in self.grid:
            n *= len(vals)
        if self.zipped:
            n *= len(self.zipped[0][1])
        return n

    @property
    def n_runs(self) -> int:
        return self.n_grid * self.n_samples

    def max_kept_rows(self) -> tuple[int, int]:
        """(an upper bound of the rows a run keeps, the smallest simulation.log_every), from the base and
        every swept value of simulation.duration, .dt and .log_every (the longest, finest run that keeps
        the most samples): what the sweep-level memory budget counts per worker."""
        sim = self._resolved_base["simulation"]
        cands = {k: [sim[k]] for k in ("duration", "dt", "log_every")}
        for key, vals in self.grid + self.zipped:
            if key.path[:1] == ("simulation",) and key.path[-1] in cands and key.index is None:
                cands[key.path[-1]] += [v for v in vals if _is_number(v)]
        for d in self.random:
            if d.key.path[:1] == ("simulation",) and d.key.path[-1] in cands:
                cands[d.key.path[-1]] += [v for v in d.extremes() if _is_number(v)]
        duration, dt = max(cands["duration"]), min(v for v in cands["dt"] if v > 0)
        every = max(1, int(min(cands["log_every"])))
        n = duration / dt
        n = int(min(n, 2 ** 53)) + 1 if math.isfinite(n) else 2 ** 53
        return -(-n // every), every

    @property
    def keys(self) -> list[str]:
        """The swept keys (the Parquet columns), in spec order."""
        return [k.text for k, _ in self.grid] + [k.text for k, _ in self.zipped] + [d.key.text for d in self.random]

    def grid_point(self, g: int) -> dict[str, Any]:
        values: dict[str, Any] = {}
        sizes = [len(v) for _, v in self.grid] + ([len(self.zipped[0][1])] if self.zipped else [])
        idx = []
        for s in reversed(sizes):
            idx.append(g % s)
            g //= s
        idx.reverse()
        for (k, vals), i in zip(self.grid, idx):
            values[k.text] = vals[i]
        if self.zipped:
            for k, vals in self.zipped:
                values[k.text] = vals[idx[-1]]
        return values

    def sample(self, j: int) -> dict[str, Any]:
        if not self.random:
            return {}
        rng = np.random.default_rng([self.seed, j])
        return {d.key.text: d.draw(rng) for d in self.random}

    def values(self, run: int) -> dict[str, Any]:
        """The swept values of run `run` (0 <= run < n_runs)."""
        if not 0 <= run < self.n_runs:
            raise IndexError(f"run {run} out of range 0..{self.n_runs - 1}")
        g, j = divmod(run, self.n_samples)
        v = self.grid_point(g)
        v.update(self.sample(j))
        return v

    def config_data(self, values: Mapping[str, Any]) -> dict:
        """The raw configuration of a run (base + [set] + the run's values)."""
        data = copy.deepcopy(self.base_data)
        for key in self._keypaths():
            if key.text in values:
                _apply(data, key, values[key.text], self._resolved_base)
        return data

    def config(self, run: int) -> Config:
        return Config(self.config_data(self.values(run)))

    def resolved(self, values: Mapping[str, Any]) -> dict:
        """The resolved configuration of a run, as `Config(config_data(values)).data` but without
        resolving the whole configuration again: the resolved base with only the swept leaves
        replaced (each type-checked as `resolve` does; the sections on their paths copied). Keys
        of kinds that take part in cross-checks (bounds, ranges) go through the full resolve."""
        if not self._fast:
            return Config(self.config_data(values)).data
        data = dict(self._resolved_base)
        copied: set[tuple] = set()
        for key in self._keypaths():
            if key.text not in values:
                continue
            node = data
            for i, k in enumerate(key.path[:-1]):
                sub = key.path[:i + 1]
                if sub not in copied:
                    node[k] = dict(node[k])
                    copied.add(sub)
                node = node[k]
            leaf = key.path[-1]
            if key.index is None:
                node[leaf] = _coerce(key.text, values[key.text], key.kind)
            else:
                v = _coerce(key.text, values[key.text], "float")
                node[leaf] = [v] * len(node[leaf]) if key.index == ALL else \
                    node[leaf][:key.index] + [v] + node[leaf][key.index + 1:]
        return data

    @property
    def _fast(self) -> bool:
        simple = ("float", "int", "float?")
        if any(k.change is not None for k in self._keypaths()):
            return False   # a plant change is checked against the whole configuration
        return all(k.kind in simple or (isinstance(k.kind, str) and k.kind.startswith("str:")) or
                   (isinstance(k.kind, tuple) and k.kind[0] == "floats") for k in self._keypaths())

    def _keypaths(self) -> list[KeyPath]:
        return [k for k, _ in self.grid] + [k for k, _ in self.zipped] + [d.key for d in self.random]

    _resolved_base: dict = field(default_factory=dict, repr=False)

    def fingerprint(self) -> str:
        """Identity of what the runs are (not of batch/chunk sizes): resume checks it."""
        src = {k: v for k, v in self.source.items() if k != "options"}
        what = {"spec": src, "base": self.base_data}
        if self.reference_samples is not None:   # the samples themselves, not the file's name
            rs = self.reference_samples
            what["reference_samples"] = hashlib.sha256(rs.breaks.tobytes() + rs.coefs.tobytes() + repr(
                (rs.degree, rs.continuity_tolerance)).encode()).hexdigest()
        payload = json.dumps(what, sort_keys=True, default=str)
        return hashlib.sha256(payload.encode()).hexdigest()[:16]


def _apply(data: dict, key: KeyPath, value, resolved_base: Mapping) -> None:
    """Set key (with an index: the list is first filled from the resolved base, so
    the other items keep their base values)."""
    if key.change is not None:
        if "plant_change" not in data and resolved_base.get("plant_change"):
            data["plant_change"] = copy.deepcopy(resolved_base["plant_change"])
        if len(data.get("plant_change") or []) <= key.change[0]:
            # a new change starts from the resolved plant (the raw data may not spell it out)
            plant = resolved_base["plant"]
            data["plant_change"] = list(data.get("plant_change") or []) + [
                {"t": 0.0, **{k: plant[k] for k in CHANGE_FIELDS[1:]}}]
        key.set(data, value)
        return
    if key.index is not None:
        node = data
        for k in key.path[:-1]:
            node = node.setdefault(k, {})
        if not isinstance(node.get(key.path[-1]), list):
            node[key.path[-1]] = list(KeyPath(key.text, key.path, None, key.kind).get(resolved_base))
        else:
            node[key.path[-1]] = list(node[key.path[-1]])
    key.set(data, value)


def _load_base(base, spec_dir: Path | None) -> dict:
    if base is None:
        return {}
    if isinstance(base, Mapping):
        return copy.deepcopy(dict(base))
    if not isinstance(base, str):
        raise SpecError(f"base: expected a shipped configuration name or a TOML path, got {base!r}")
    if spec_dir is not None and not Path(base).is_absolute() and (spec_dir / base).exists():
        return load_toml(spec_dir / base)
    try:
        return load_toml(base)
    except ConfigError as exc:
        raise SpecError(f"base: {exc}") from None


def _table(spec: Mapping, name: str) -> dict:
    v = spec.get(name, {})
    if not isinstance(v, Mapping):
        raise SpecError(f"{name}: expected a table, got {v!r}")
    return dict(v)


def _check_value(data: dict, key: KeyPath, value, where: str, resolved_base: Mapping) -> None:
    """The base with this one value must be a valid configuration: types here, values (positivity,
    Hurwitz, tau >= dt, ...) by the C library (a handle is created and freed)."""
    from ..api import Simulation

    d = copy.deepcopy(data)
    _apply(d, key, value, resolved_base)
    try:
        cfg = Config(d)
        check_output_size(cfg.data, cfg.n_samples)   # simulation.max_output_bytes, as simulate checks it
        Simulation(cfg).close()
    except FlexjointError as exc:
        raise SpecError(f"{where}: value {value!r}: {exc}") from None


def parse_spec(spec: Mapping | str | Path, spec_dir: Path | None = None) -> SweepSpec:
    """A SweepSpec from a mapping (as the TOML) or a path to a TOML file.
    Raises SpecError (a ConfigError) naming the key on any problem."""
    if isinstance(spec, (str, Path)):
        p = Path(spec)
        if not p.exists() and not p.is_symlink():
            if (SHIPPED_SPECS / f"{spec}.toml").exists():
                p = SHIPPED_SPECS / f"{spec}.toml"
            else:
                names = ", ".join(shipped_specs())
                raise SpecError(f"sweep spec {str(spec)!r} not found (shipped: {names})")
        # _io.read_text: not UTF-8, a FIFO with no writer, a device, a directory: one error naming the file
        text = read_text(p, "sweep spec", SpecError)
        try:
            raw = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise SpecError(f"{spec}: invalid TOML: {exc}") from None
        except RecursionError:
            raise SpecError(f"{spec}: invalid TOML: nested too deeply") from None
        return parse_spec(raw, p.resolve().parent)
    if isinstance(spec, SweepSpec):
        return spec
    if not isinstance(spec, Mapping):
        raise SpecError(f"sweep spec: expected a table, got {type(spec).__name__}")
    unknown = [k for k in spec if k not in SPEC_KEYS]
    if unknown:
        raise SpecError(f"unknown key {unknown[0]!r} in the sweep spec (known: {', '.join(SPEC_KEYS)})")
    base = spec.get("base")
    base_data = _load_base(base, spec_dir)
    try:
        resolved = Config(base_data).data
    except ConfigError as exc:
        raise SpecError(f"base: {exc}") from None

    # [set]
    data = copy.deepcopy(base_data)
    for text, value in _table(spec, "set").items():
        key = parse_key(text, "set", resolved)
        _apply(data, key, value, resolved)
        try:
            resolved = Config(data).data
        except ConfigError as exc:
            raise SpecError(f"set.{text!r}: {exc}") from None
    try:   # the base's own run must fit simulation.max_output_bytes (the sweep honours it as simulate does)
        check_output_size(resolved, Config(resolved).n_samples)
    except ConfigError as exc:
        raise SpecError(f"{'set' if spec.get('set') else 'base'}: {exc}") from None

    seen: dict[KeyPath, str] = {}

    def claim(key: KeyPath, section: str):
        for other, where in seen.items():
            if other.path == key.path and (other.index in (None, ALL) or key.index in (None, ALL) or
                                           other.index == key.index):
                raise SpecError(f"{section}.{key.text!r}: also swept in {where} (as {other.text!r})")
        if key.text in _RESERVED_COLUMNS:
            raise SpecError(f"{section}.{key.text!r}: name clashes with a result column")
        seen[key] = section

    def scaled(section: str, text: str, key: KeyPath, values):
        """{ scale = [f, ...] }: the base value times each f."""
        if not isinstance(values, Mapping):
            return values
        if set(values) != {"scale"}:
            raise SpecError(f"{section}.{text!r}: expected a list of values or {{ scale = [f0, f1, ...] }}, "
                            f"got {values!r}")
        factors = values["scale"]
        if not (isinstance(factors, list) and factors and all(_is_number(f) and math.isfinite(f) for f in factors)):
            raise SpecError(f"{section}.{text!r}: scale needs a non-empty list of finite numbers, got {factors!r}")
        if key.index == ALL:
            raise SpecError(f"{section}.{text!r}: scale applies to one value; give each item its own key "
                            f"({text[:-3]}[0], [1], ...) in [zip]")
        base_value = key.get(resolved)
        if not _is_number(base_value):
            raise SpecError(f"{section}.{text!r}: scale needs a numeric base value, the base has {base_value!r}")
        out = [float(f) * float(base_value) for f in factors]
        return [int(round(v)) for v in out] if key.kind == "int" else out

    grid = []
    for text, values in _table(spec, "grid").items():
        key = parse_key(text, "grid", resolved)
        claim(key, "grid")
        values = scaled("grid", text, key, values)
        if not isinstance(values, list) or not values:
            raise SpecError(f"grid.{text!r}: expected a non-empty list of values, got {values!r}")
        for v in values:
            _check_value(data, key, v, f"grid.{text!r}", resolved)
        grid.append((key, list(values)))

    zipped = []
    for text, values in _table(spec, "zip").items():
        key = parse_key(text, "zip", resolved)
        claim(key, "zip")
        values = scaled("zip", text, key, values)
        if not isinstance(values, list) or not values:
            raise SpecError(f"zip.{text!r}: expected a non-empty list of values, got {values!r}")
        if zipped and len(values) != len(zipped[0][1]):
            raise SpecError(f"zip.{text!r}: {len(values)} values, but zip.{zipped[0][0].text!r} has "
                            f"{len(zipped[0][1])} (zipped keys vary together: same length)")
        for v in values:
            _check_value(data, key, v, f"zip.{text!r}", resolved)
        zipped.append((key, list(values)))

    rnd = _table(spec, "random")
    n_samples, seed, dists = 1, 0, []
    if rnd:
        if "n" not in rnd:
            raise SpecError("random.n: missing (the number of samples)")
        n = rnd["n"]
        if not isinstance(n, int) or isinstance(n, bool) or n < 1:
            raise SpecError(f"random.n: expected an integer >= 1, got {n!r}")
        seed = rnd.get("seed", 0)
        if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
            raise SpecError(f"random.seed: expected an integer >= 0, got {seed!r}")
        n_samples = n
        for text, value in rnd.items():
            if text in ("n", "seed"):
                continue
            key = parse_key(text, "random", resolved)
            claim(key, "random")
            d = _distribution(key, value)
            for v in d.extremes():
                _check_value(data, key, v, f"random.{text!r}", resolved)
            dists.append(d)

    metrics = _parse_metrics(_table(spec, "metrics"), {k.text for k in seen})

    opts = _table(spec, "options")
    bad = [k for k in opts if k not in OPTION_KEYS]
    if bad:
        raise SpecError(f"unknown key options.{bad[0]!r} (known: {', '.join(OPTION_KEYS)})")
    for k in opts:
        if not isinstance(opts[k], int) or isinstance(opts[k], bool) or opts[k] < 1:
            raise SpecError(f"options.{k}: expected an integer >= 1, got {opts[k]!r}")

    samples = _reference_samples(_table(spec, "reference_samples"), spec_dir, resolved, grid + zipped, dists)

    s = SweepSpec(base=base if isinstance(base, str) else None, base_data=data, grid=grid, zipped=zipped,
                  random=dists, n_samples=n_samples, seed=seed, metrics=metrics,
                  batch_size=opts.get("batch_size"), chunk_rows=opts.get("chunk_rows"),
                  max_memory_bytes=opts.get("max_memory_bytes"),
                  source=json.loads(json.dumps(dict(spec), default=str)), reference_samples=samples)
    s._resolved_base = resolved
    return s


def _reference_samples(table: dict, spec_dir: Path | None, resolved: Mapping, axes, dists):
    """[reference_samples]: the ReferenceSamples of its file (None without the table)."""
    if not table:
        return None
    from ..trajectory import ReferenceSamples
    bad = [k for k in table if k not in ("file", "t", "y")]
    if bad:
        raise SpecError(f"unknown key reference_samples.{bad[0]!r} (known: file, t, y)")
    path = table.get("file")
    if not isinstance(path, str) or not path:
        raise SpecError(f"reference_samples.file: expected the path of a CSV or .npz file, got {path!r}")
    names = {}
    for k, default in (("t", "t"), ("y", "y_d")):
        v = table.get(k, default)
        if not isinstance(v, str) or not v:
            raise SpecError(f"reference_samples.{k}: expected a column name, got {v!r}")
        names[k] = v
    p = Path(path)
    if spec_dir is not None and not p.is_absolute() and (spec_dir / p).exists():
        p = spec_dir / p
    kinds = {resolved["reference"]["kind"]} | {v for key, vals in axes if key.path == ("reference", "kind") for v in vals}
    if "moves" in kinds:
        raise SpecError("reference_samples: the base (and every swept reference.kind) must keep reference.kind = "
                        "\"sines\", which the samples replace (got \"moves\")")
    try:
        samples = ReferenceSamples.from_file(p, t=names["t"], y=names["y"])
        durations = [resolved["simulation"]["duration"]]
        for key, vals in axes:
            if key.path == ("simulation", "duration"):
                durations += [v for v in vals if _is_number(v)]
        for d in dists:
            if d.key.path == ("simulation", "duration"):
                durations += [v for v in d.extremes() if _is_number(v)]
        samples.check_end(max(durations))
    except ConfigError as exc:
        raise SpecError(f"reference_samples: {exc}") from None
    return samples


def _parse_metrics(table: dict, swept: set[str]) -> list[MetricSpec]:
    from .metrics import METRICS, check_args
    if not table:
        raise SpecError("metrics: the spec records no metric (add a [metrics] table, e.g. "
                        "max_abs_error = { after = 2.5 })")
    out = []
    for column, value in table.items():
        where = f"metrics.{column}"
        if value is True:
            value = {}
        if not isinstance(value, Mapping):
            raise SpecError(f"{where}: expected a table of arguments (or true), got {value!r}")
        args = dict(value)
        metric = args.pop("metric", column)
        if not isinstance(metric, str):
            raise SpecError(f"{where}: metric: expected the name of a metric (a string; known: "
                            f"{', '.join(sorted(METRICS))}), got {metric!r}")
        if metric not in METRICS:
            raise SpecError(f"{where}: unknown metric {metric!r} (known: {', '.join(sorted(METRICS))})")
        if column in _RESERVED_COLUMNS or column in swept:
            raise SpecError(f"{where}: column name clashes with {'a result column' if column in _RESERVED_COLUMNS else 'a swept key'}")
        try:
            check_args(metric, args, where)
        except ConfigError as exc:
            raise SpecError(str(exc)) from None
        out.append(MetricSpec(column, metric, args))
    return out


SHIPPED_SPECS = Path(__file__).resolve().parent / "specs"


def shipped_specs() -> list[str]:
    return sorted(p.stem for p in SHIPPED_SPECS.glob("*.toml"))


def iter_runs(spec: SweepSpec):
    """(run, values) for every run, in index order."""
    for r in range(spec.n_runs):
        yield r, spec.values(r)


__all__ = ["SpecError", "SweepSpec", "KeyPath", "parse_spec", "shipped_specs", "iter_runs", "SHIPPED_SPECS"]
