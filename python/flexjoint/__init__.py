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

# The command line (python -m flexjoint[.module], the flexjoint script) gets one signal policy from here
# on (flexjoint/_interrupt.py: Ctrl-C is exit 130 and one line at any moment, never a traceback);
# imported as a library, flexjoint leaves the host program's signal handlers alone.
try:
    from . import _interrupt
except KeyboardInterrupt:   # while the policy's own (small) module loads
    from . import _interrupt
    if not _interrupt.command_line():
        raise
    _interrupt.interrupted_during_startup()
_CLI = _interrupt.command_line()
if _CLI:
    _interrupt.install()
try:
    from ._lib import FlexjointError, version as library_version
    from .api import Run, Simulation, canonical_params, simulate, x_to_z, z_to_x
    from .config import Config, ConfigError, defaults
    from .controller import Controller
    from .trajectory import ReferenceSamples, Trajectory
    from .plant import Plant, PlantRun, simulate_plant
    from .paths import get_include, get_library
    from . import sweep  # noqa: E402  (callable: flexjoint.sweep(spec, out=...))
    from .designer import Design, design
    from . import identify  # noqa: E402  (callable: flexjoint.identify(log, ...))
    from .identify.excite import Experiment, excite
    from .report.evaluate import evaluate
    from .integrations.export_c import export_c
    if _CLI:
        from . import cli as _cli  # noqa: F401  (loaded here, inside the guard, for the flexjoint script)
except KeyboardInterrupt:
    if not _CLI:
        raise
    _interrupt.interrupted_during_startup()   # one line, exit 130, at once (not through the interpreter's exit)
except ImportError as _exc:
    if _CLI and _interrupt.interrupted():   # a dependency turned the interrupt into an ImportError (NumPy does)
        _interrupt.interrupted_during_startup()
    # On the command line a library that cannot be used (not found, not flexjoint's, another ABI, a missing
    # symbol) is a usage error: one line and exit status 2, not a traceback. Imported as a library it stays
    # an ImportError with the same words (and the full list of paths tried).
    if not (_CLI and getattr(_exc, "flexjoint_library", False)):   # _lib.LibraryError
        raise
    _sys.stderr.write(_interrupt.library_error_line(_exc))
    raise SystemExit(2) from None
except Exception:
    # an error raised because of an interrupt (Python wraps a KeyboardInterrupt in __set_name__ into a
    # RuntimeError while a class is created) is the interrupt
    if _CLI and _interrupt.interrupted():
        _interrupt.interrupted_during_startup()
    raise

__version__ = "0.1.0"
__all__ = ["Config", "ConfigError", "Controller", "Design", "Experiment", "FlexjointError", "Plant", "PlantRun",
           "ReferenceSamples", "Run", "Simulation", "Trajectory", "canonical_params", "defaults", "design",
           "evaluate", "excite", "export_c", "get_include", "get_library", "identify", "library_version", "simulate",
           "simulate_plant", "sweep", "x_to_z", "z_to_x", "__version__"]
