"""flexjoint: real-time control core for flexible-joint robots.

The paper's plant (eq. 1), K-filters (eq. 12), adaptive dynamic surface
control (eq. 15-30) and the backstepping / DSC baselines, in a C++17 core with
a C API, driven from Python through ctypes.

>>> import flexjoint
>>> run = flexjoint.simulate({"controller": {"kind": "dsc", "filter_time_constants": [0.02] * 3}})
>>> run.x.shape
(20001, 4)
"""
from ._lib import FlexjointError, version as library_version
from .api import Run, Simulation, canonical_params, simulate, x_to_z, z_to_x
from .config import Config, ConfigError, defaults
from .controller import Controller
from .paths import get_include, get_library
from . import sweep  # noqa: E402  (callable: flexjoint.sweep(spec, out=...))

__version__ = "0.1.0"
__all__ = ["Config", "ConfigError", "Controller", "FlexjointError", "Run", "Simulation", "canonical_params", "defaults",
           "get_include", "get_library", "library_version", "simulate", "sweep", "x_to_z", "z_to_x", "__version__"]
