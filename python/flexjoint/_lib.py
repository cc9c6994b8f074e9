"""Loader of the flexjoint shared library and every ctypes prototype.

This is the only module that touches ctypes. Each C function is declared
here with argtypes and restype; `check` turns every non-zero status into a
`FlexjointError` carrying the C message.

The library is ``$FLEXJOINT_LIBRARY`` when that is set (a path to a development
build, e.g. ``build/libflexjoint.so``; a path that cannot be used is an
ImportError naming it and the reason, never a silent fall-back to the installed
copy), else the one beside this file (where ``pip install .`` puts it). That it
is flexjoint's library (``fj_abi_version``), its ABI version and every symbol
declared here are checked at import: an ImportError whose one
line the command line prints with exit status 2 (`LibraryError`).
"""
from __future__ import annotations

import ctypes
import os
from ctypes import POINTER, c_char_p, c_double, c_int32, c_size_t, c_uint32, c_void_p
from pathlib import Path

ABI_VERSION = 7
MAX_SINE_TERMS = 8
MAX_PLANT_CHANGES = 16

# Status codes (flexjoint.h, enum fj_status).
OK = 0
DIVERGED = 1
CONTROLLER_FAULT = 2
MEASUREMENT_REJECTED = 3
ERR_NULL_POINTER = -1
ERR_BAD_LENGTH = -2
ERR_NOT_FINITE = -3
ERR_NON_POSITIVE = -4
ERR_NOT_HURWITZ = -5
ERR_TAU_BELOW_DT = -6
ERR_NEGATIVE = -7
ERR_BAD_KIND = -8
ERR_OUT_OF_RANGE = -9
ERR_ALLOCATION = -10
ERR_INTERNAL = -11
ERR_ABI_MISMATCH = -12
ERR_STOPPED = -13

STATUS_NAMES = {
    OK: "ok", DIVERGED: "diverged", CONTROLLER_FAULT: "controller_fault",
    MEASUREMENT_REJECTED: "measurement_rejected",
    ERR_NULL_POINTER: "null_pointer", ERR_BAD_LENGTH: "bad_length", ERR_NOT_FINITE: "not_finite",
    ERR_NON_POSITIVE: "non_positive", ERR_NOT_HURWITZ: "not_hurwitz", ERR_TAU_BELOW_DT: "tau_below_dt",
    ERR_NEGATIVE: "negative", ERR_BAD_KIND: "bad_kind", ERR_OUT_OF_RANGE: "out_of_range",
    ERR_ALLOCATION: "allocation", ERR_INTERNAL: "internal", ERR_ABI_MISMATCH: "abi_mismatch",
    ERR_STOPPED: "stopped",
}

CONTROLLER_KINDS = {"open-loop": 0, "backstepping": 1, "dsc": 2, "adsc": 3, "lqg": 4, "aof": 5}
KFILTER_INITS = {"zero": 0, "rest": 1}
FLAG_SATURATED = 1
FLAG_PROJECTION = 2
FLAG_REJECTED = 4
FLAG_REACQUIRED = 8
FLAG_FROZEN = 16
FLAG_RESTARTED = 32
FLAG_REDUCED_BANDWIDTH = 64  # lqg: the saturation supervisor runs a lower rung; aof: the limit-cycle supervisor does
DISTURBANCE_KINDS = {"none": 0, "sine": 1, "step": 2}


class FlexjointError(Exception):
    """A flexjoint call failed. `status` is the C status code (see STATUS_NAMES)."""

    def __init__(self, message: str, status: int = ERR_INTERNAL):
        super().__init__(message)
        self.status = status

    @property
    def status_name(self) -> str:
        return STATUS_NAMES.get(self.status, "unknown")


# ---- struct mirrors of flexjoint.h -------------------------------------------
class PlantParams(ctypes.Structure):
    _fields_ = [("link_inertia", c_double), ("motor_inertia", c_double),
                ("stiffness", c_double), ("gravity_torque", c_double)]


class SineSum(ctypes.Structure):
    _fields_ = [("n_terms", c_int32), ("amplitude", c_double * MAX_SINE_TERMS),
                ("frequency", c_double * MAX_SINE_TERMS), ("phase", c_double * MAX_SINE_TERMS)]


class Disturbance(ctypes.Structure):
    _fields_ = [("kind", c_int32), ("amplitude", c_double), ("frequency", c_double),
                ("step_time", c_double)]


class PlantChange(ctypes.Structure):
    _fields_ = [("time", c_double), ("mask", c_uint32), ("params", PlantParams)]


class AofParams(ctypes.Structure):
    _fields_ = [("bandwidth", c_double), ("observer_bandwidth", c_double), ("regressor_bandwidth", c_double),
                ("forgetting_time", c_double), ("dead_zone", c_double), ("covariance", c_double * 4),
                ("identified_bandwidth", c_double), ("identified_observer_bandwidth", c_double),
                ("activity_low", c_double), ("activity_high", c_double), ("rejection_boost", c_double),
                ("rejection_observer_bandwidth", c_double)]


class ControllerConfig(ctypes.Structure):
    _fields_ = [("kind", c_int32), ("observer_gains", c_double * 4), ("surface_gains", c_double * 4),
                ("filter_time_constants", c_double * 3), ("adaptation_gains", c_double * 4),
                ("leakage", c_double), ("theta0", c_double * 4), ("robust_term", c_double),
                ("open_loop_input", SineSum), ("torque_limit", c_double), ("theta_min", c_double * 4),
                ("theta_max", c_double * 4), ("kfilter_init", c_int32),
                ("max_velocity", c_double), ("max_measurement_step", c_double), ("max_rejections", c_int32),
                ("frozen_samples", c_int32), ("frozen_reference_change", c_double),
                ("aof", AofParams),
                ("bandwidth", c_double), ("observer_bandwidth", c_double)]


class Config(ctypes.Structure):
    _fields_ = [("dt", c_double), ("plant_substeps", c_int32), ("divergence_bound", c_double),
                ("plant", PlantParams), ("x0", c_double * 4), ("reference", SineSum),
                ("reference_transition_time", c_double), ("encoder_counts_per_rev", c_int32),
                ("measurement_noise_std", c_double), ("noise_seed", ctypes.c_uint64),
                ("measurement_delay", c_int32), ("disturbance", Disturbance), ("n_plant_changes", c_int32),
                ("plant_changes", PlantChange * MAX_PLANT_CHANGES), ("controller", ControllerConfig)]


class Sample(ctypes.Structure):
    _fields_ = [("t", c_double), ("x", c_double * 4), ("u", c_double), ("y_ref", c_double),
                ("y_meas", c_double), ("flags", c_int32), ("z_hat", c_double * 4), ("z_hat_true_params", c_double * 4), ("theta_hat", c_double * 4)]


_DP = POINTER(c_double)


class RunBuffers(ctypes.Structure):
    _fields_ = [("t", _DP), ("t_len", c_size_t), ("x", _DP), ("x_len", c_size_t),
                ("u", _DP), ("u_len", c_size_t), ("y_ref", _DP), ("y_ref_len", c_size_t),
                ("z_hat", _DP), ("z_hat_len", c_size_t),
                ("z_hat_true_params", _DP), ("z_hat_true_params_len", c_size_t),
                ("theta_hat", _DP), ("theta_hat_len", c_size_t),
                ("status", POINTER(c_int32)), ("status_len", c_size_t),
                ("y_meas", _DP), ("y_meas_len", c_size_t),
                ("flags", POINTER(c_int32)), ("flags_len", c_size_t)]


class CtrlConfig(ctypes.Structure):
    _fields_ = [("dt", c_double), ("model", PlantParams), ("controller", ControllerConfig)]


class CtrlInput(ctypes.Structure):
    _fields_ = [("y", c_double), ("x", c_double * 4), ("y_ref", c_double * 5)]


class CtrlOutput(ctypes.Structure):
    _fields_ = [("u", c_double), ("flags", c_int32), ("status", c_int32), ("theta_hat", c_double * 4),
                ("z_hat", c_double * 4), ("surfaces", c_double * 4)]


class CtrlRunBuffers(ctypes.Structure):
    _fields_ = [("y", _DP), ("y_len", c_size_t), ("x", _DP), ("x_len", c_size_t),
                ("y_ref", _DP), ("y_ref_len", c_size_t), ("y_ref_order", c_int32),
                ("u", _DP), ("u_len", c_size_t), ("status", POINTER(c_int32)), ("status_len", c_size_t),
                ("flags", POINTER(c_int32)), ("flags_len", c_size_t),
                ("theta_hat", _DP), ("theta_hat_len", c_size_t), ("z_hat", _DP), ("z_hat_len", c_size_t),
                ("surfaces", _DP), ("surfaces_len", c_size_t)]


# ---- loading -------------------------------------------------------------------
LIBRARY_PATH: Path | None = None  # the file _load() opened (flexjoint.get_library())


def LibraryError(message: str, tried: list[str] | None = None) -> ImportError:
    """The ImportError of a shared library that cannot be used: the message names the file (and
    FLEXJOINT_LIBRARY when it came from there) and the reason; `tried`: the paths looked at, when none
    was found. A plain ImportError (as a traceback shows it), marked for the command line's one line."""
    exc = ImportError(message)
    exc.flexjoint_library = True
    if tried is not None:
        exc.tried = tried  # the command line's one-line message (flexjoint/__init__.py)
    return exc


def _candidates() -> list[Path]:
    """Where the library is looked for: $FLEXJOINT_LIBRARY (then only there), else beside this file."""
    env = os.environ.get("FLEXJOINT_LIBRARY")
    if env:
        return [Path(env)]
    here = Path(__file__).resolve().parent
    return [here / name for name in (f"libflexjoint.so.{ABI_VERSION}", "libflexjoint.so", "libflexjoint.dylib",
                                     "flexjoint.dll")]


def _open(path: Path, label: str) -> ctypes.CDLL:
    """Load `path` and check it is this package's library (fj_abi_version present and equal to
    ABI_VERSION); LibraryError "flexjoint: LABEL: reason" otherwise."""
    if not path.exists():
        raise LibraryError(f"flexjoint: {label}: not found")
    if path.is_dir():
        raise LibraryError(f"flexjoint: {label}: is a directory, not a shared library")
    try:
        lib = ctypes.CDLL(str(path))
    except OSError as exc:
        raise LibraryError(f"flexjoint: {label}: cannot be loaded ({' '.join(str(exc).split())})") from None
    if not hasattr(lib, "fj_abi_version"):
        raise LibraryError(f"flexjoint: {label}: is not the flexjoint library (no fj_abi_version); point "
                           "FLEXJOINT_LIBRARY at a built libflexjoint.so, or unset it")
    abi = lib.fj_abi_version
    abi.restype, abi.argtypes = c_int32, []
    if abi() != ABI_VERSION:
        raise LibraryError(f"flexjoint: {label}: has C ABI {abi()}, this package needs {ABI_VERSION}; rebuild it "
                           "or reinstall the package")
    return lib


def _load() -> ctypes.CDLL:
    """The library: $FLEXJOINT_LIBRARY if set (a path that cannot be used is an error naming it and why,
    never a silent fall-back to another copy), else the one beside this file."""
    global LIBRARY_PATH
    env = os.environ.get("FLEXJOINT_LIBRARY")
    if env:
        path = Path(env)
        lib = _open(path, f"FLEXJOINT_LIBRARY={env}")
        LIBRARY_PATH = path.resolve()
        return lib
    tried = []
    for path in _candidates():
        if path.is_file():
            lib = _open(path, str(path))
            LIBRARY_PATH = path.resolve()
            return lib
        tried.append(f"{path} (not found)")
    raise LibraryError("flexjoint: cannot load the shared library; tried:\n  " + "\n  ".join(tried) + "\n"
                       + _INSTALL_HINT, tried)


_INSTALL_HINT = "Install the package (pip install .) or set FLEXJOINT_LIBRARY to a built libflexjoint.so."


lib = _load()
_LABEL = f"FLEXJOINT_LIBRARY={os.environ['FLEXJOINT_LIBRARY']}" if os.environ.get("FLEXJOINT_LIBRARY") else \
    str(LIBRARY_PATH)


def _proto(name, restype, *argtypes):
    try:
        fn = getattr(lib, name)
    except AttributeError:
        raise LibraryError(f"flexjoint: {_LABEL}: lacks {name} (a build of another version of flexjoint?); "
                           "rebuild it or reinstall the package") from None
    fn.restype = restype
    fn.argtypes = list(argtypes)
    return fn


SimHandle = c_void_p
fj_status_string = _proto("fj_status_string", c_char_p, c_int32)
fj_version = _proto("fj_version", c_char_p)
fj_abi_version = _proto("fj_abi_version", c_int32)
fj_config_default = _proto("fj_config_default", c_int32, POINTER(Config), c_size_t)
fj_canonical_params = _proto("fj_canonical_params", c_int32, _DP, c_size_t, _DP, c_size_t)
fj_x_to_z = _proto("fj_x_to_z", c_int32, _DP, c_size_t, _DP, c_size_t, _DP, c_size_t)
fj_z_to_x = _proto("fj_z_to_x", c_int32, _DP, c_size_t, _DP, c_size_t, _DP, c_size_t)
fj_sim_create = _proto("fj_sim_create", c_int32, POINTER(Config), c_size_t, POINTER(SimHandle),
                       ctypes.c_char_p, c_size_t)
fj_sim_destroy = _proto("fj_sim_destroy", c_int32, SimHandle)
fj_sim_configure = _proto("fj_sim_configure", c_int32, SimHandle, POINTER(Config), c_size_t)
fj_sim_get_config = _proto("fj_sim_get_config", c_int32, SimHandle, POINTER(Config), c_size_t)
fj_sim_reset = _proto("fj_sim_reset", c_int32, SimHandle)
fj_sim_set_plant_params = _proto("fj_sim_set_plant_params", c_int32, SimHandle, _DP, c_size_t)
fj_sim_set_controller = _proto("fj_sim_set_controller", c_int32, SimHandle, POINTER(ControllerConfig),
                               c_size_t)
fj_sim_step = _proto("fj_sim_step", c_int32, SimHandle, POINTER(Sample), c_size_t)
fj_sim_run = _proto("fj_sim_run", c_int32, SimHandle, c_size_t, POINTER(RunBuffers), c_size_t,
                    POINTER(c_size_t))
fj_sim_time = _proto("fj_sim_time", c_int32, SimHandle, _DP)
fj_sim_stopped_at = _proto("fj_sim_stopped_at", c_int32, SimHandle, _DP)
fj_sim_last_error = _proto("fj_sim_last_error", c_char_p, SimHandle)
fj_status_name = _proto("fj_status_name", c_char_p, c_int32)

CtrlHandle = c_void_p
fj_ctrl_config_default = _proto("fj_ctrl_config_default", c_int32, POINTER(CtrlConfig), c_size_t)
fj_ctrl_size = _proto("fj_ctrl_size", c_int32, POINTER(c_size_t), POINTER(c_size_t))
fj_ctrl_init = _proto("fj_ctrl_init", c_int32, c_void_p, c_size_t, POINTER(CtrlConfig), c_size_t,
                      POINTER(CtrlHandle), c_char_p, c_size_t)
fj_ctrl_create = _proto("fj_ctrl_create", c_int32, POINTER(CtrlConfig), c_size_t, POINTER(CtrlHandle),
                        c_char_p, c_size_t)
fj_ctrl_destroy = _proto("fj_ctrl_destroy", c_int32, CtrlHandle)
fj_ctrl_configure = _proto("fj_ctrl_configure", c_int32, CtrlHandle, POINTER(CtrlConfig), c_size_t)
fj_ctrl_get_config = _proto("fj_ctrl_get_config", c_int32, CtrlHandle, POINTER(CtrlConfig), c_size_t)
fj_ctrl_reset = _proto("fj_ctrl_reset", c_int32, CtrlHandle)
fj_ctrl_step = _proto("fj_ctrl_step", c_int32, CtrlHandle, POINTER(CtrlInput), c_size_t, POINTER(CtrlOutput),
                      c_size_t)
fj_ctrl_run = _proto("fj_ctrl_run", c_int32, CtrlHandle, c_size_t, POINTER(CtrlRunBuffers), c_size_t,
                     POINTER(c_size_t))
fj_ctrl_reference_order = _proto("fj_ctrl_reference_order", c_int32, CtrlHandle, POINTER(c_int32))
fj_ctrl_state_size = _proto("fj_ctrl_state_size", c_int32, CtrlHandle, POINTER(c_size_t))
fj_ctrl_get_state = _proto("fj_ctrl_get_state", c_int32, CtrlHandle, _DP, c_size_t)
fj_ctrl_set_state = _proto("fj_ctrl_set_state", c_int32, CtrlHandle, _DP, c_size_t)
fj_ctrl_last_error = _proto("fj_ctrl_last_error", c_char_p, CtrlHandle)

if fj_abi_version() != ABI_VERSION:  # checked by _open already; kept beside the layout checks
    raise LibraryError(f"flexjoint: {_LABEL}: has C ABI {fj_abi_version()}, this package needs {ABI_VERSION}; "
                       "rebuild it or reinstall the package")
_probe = Config()
if fj_config_default(ctypes.byref(_probe), ctypes.sizeof(Config)) != OK:
    raise LibraryError(f"flexjoint: {_LABEL}: struct layout of fj_config differs between C and Python")
_probe = CtrlConfig()
if fj_ctrl_config_default(ctypes.byref(_probe), ctypes.sizeof(CtrlConfig)) != OK:
    raise LibraryError(f"flexjoint: {_LABEL}: struct layout of fj_ctrl_config differs between C and Python")
del _probe


def status_string(status: int) -> str:
    return fj_status_string(status).decode()


def check(status: int, handle=None, what: str = "", last_error=None) -> int:
    """Raise FlexjointError for any non-zero status, with the handle's message
    (`last_error`: the handle's message function, default fj_sim_last_error)."""
    if status == OK:
        return status
    message = ""
    if handle is not None:
        message = ((last_error or fj_sim_last_error)(handle) or b"").decode()
    if not message:
        message = status_string(status)
    if what:
        message = f"{what}: {message}"
    raise FlexjointError(message, status)


def version() -> str:
    return fj_version().decode()
