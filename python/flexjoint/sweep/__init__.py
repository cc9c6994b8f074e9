"""Sweeps and Monte Carlo: grids and seeded random samples of any
configuration key, run on every core (threads) or a Dask cluster, with
resumable Parquet results and pictures.

>>> import flexjoint
>>> res = flexjoint.sweep({"base": "recommended", "set": {"simulation.duration": 2.0},
...                        "grid": {"plant.K": [30.0, 50.0]},
...                        "metrics": {"max_abs_error": {"after": 1.0}}}, quiet=True)
>>> res.table.num_rows
2

`flexjoint.sweep` is this module and is callable: ``flexjoint.sweep(spec, ...)``
is `flexjoint.sweep.sweep` (see there for the options); the spec format is in
`flexjoint.sweep.spec`.
"""
from __future__ import annotations

import sys
import types

from .core import SCHEDULERS, SweepInterrupted, SweepResult, default_workers, run_rows, sweep
from .metrics import METRICS
from .results import read_meta, read_results
from .spec import SHIPPED_SPECS, SpecError, SweepSpec, parse_spec, shipped_specs


def spec_path(name: str):
    """Path of a shipped spec (e.g. "corners_recommended")."""
    p = SHIPPED_SPECS / f"{name}.toml"
    if not p.exists():
        raise SpecError(f"no shipped sweep spec {name!r} (shipped: {', '.join(shipped_specs())})")
    return p


def spec_data(name: str) -> dict:
    """A shipped spec as a dict, to change before running (e.g. a shorter duration or fewer samples
    for a quick reproduction): ``d = spec_data("corners_recommended"); d["random"]["n"] = 1``."""
    import tomllib
    with open(spec_path(name), "rb") as fh:
        return tomllib.load(fh)


class _CallableModule(types.ModuleType):
    def __call__(self, spec, out=None, **options) -> SweepResult:
        return sweep(spec, out, **options)


sys.modules[__name__].__class__ = _CallableModule

__all__ = ["METRICS", "SCHEDULERS", "SpecError", "SweepInterrupted", "SweepResult", "SweepSpec", "default_workers",
           "run_rows", "parse_spec", "read_meta", "read_results", "shipped_specs", "spec_data", "spec_path", "sweep"]
