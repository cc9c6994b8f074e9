"""flexjoint: real-time control core for flexible-joint robots.

The paper's plant (eq. 1), K-filters (eq. 12), adaptive dynamic surface
control (eq. 15-30) and the backstepping / DSC baselines, in a C++17 core with
a C API, driven from Python through ctypes.

>>> import flexjoint
>>> run = flexjoint.simulate({"controller": {"kind": "dsc", "filter_time_constants": [0.02] * 3}})
>>> run.x.shape
(20001, 4)
"""
import sys as _sys

try:
    from ._lib import FlexjointError, version as library_version
except ImportError as _exc:
    # On the command line (python -m flexjoint[.module], or the flexjoint script) a missing library
    # is a usage error: one line and exit status 2, not a traceback. Imported as a library it stays
    # an ImportError with the full list of paths tried.
    _argv0 = (getattr(_sys, "argv", None) or [""])[0]  # an embedded interpreter may have no argv
    if _argv0 == "-m" or _argv0.rsplit("/", 1)[-1] == "flexjoint":
        _tried = getattr(_exc, "tried", None)
        _sys.stderr.write((f"flexjoint: cannot load the shared library (tried {', '.join(_tried)}); install the "
                           "package (pip install .) or set FLEXJOINT_LIBRARY to a built libflexjoint.so\n")
                          if _tried else f"flexjoint: {_exc}\n")
        raise SystemExit(2) from None
    raise
from .api import Run, Simulation, canonical_params, simulate, x_to_z, z_to_x
from .config import Config, ConfigError, defaults
from .controller import Controller
from .paths import get_include, get_library
from . import sweep  # noqa: E402  (callable: flexjoint.sweep(spec, out=...))

__version__ = "0.1.0"
__all__ = ["Config", "ConfigError", "Controller", "FlexjointError", "Run", "Simulation", "canonical_params", "defaults",
           "get_include", "get_library", "library_version", "simulate", "sweep", "x_to_z", "z_to_x", "__version__"]
