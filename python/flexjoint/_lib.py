"""Loader of the flexjoint shared library and every ctypes prototype.

This is the only module that touches ctypes (the others call it through
the helpers at its end: array_ptr, struct_args, create, call_out). Each C function is declared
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

ABI_VERSION = 8  # the major ABI this module speaks (flexjoint.h FJ_ABI_VERSION); every table below is
# read from the library at import: statuses, flags, the configuration keys, the output signals, the sizes.

# Placeholders until the library is loaded (the real values are set below, from the library's lists).
OK = 0
ERR_INTERNAL = -11
STATUS_NAMES: dict[int, str] = {}


class FlexjointError(Exception):
    """A flexjoint call failed. `status` is the C status code (see STATUS_NAMES)."""

    def __init__(self, message: str, status: int = ERR_INTERNAL):
        super().__init__(message)
        self.status = status

    @property
    def status_name(self) -> str:
        return STATUS_NAMES.get(self.status, "unknown")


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



_DP = POINTER(c_double)
_IP = POINTER(c_int32)
_BP = POINTER(ctypes.c_ubyte)  # an fj_config: bytes laid out as the library's key table says
SimHandle = c_void_p
CtrlHandle = c_void_p
PlantHandle = c_void_p

fj_abi_version = _proto("fj_abi_version", c_int32)
if fj_abi_version() != ABI_VERSION:  # checked by _open already; kept beside the layout checks
    raise LibraryError(f"flexjoint: {_LABEL}: has C ABI {fj_abi_version()}, this package needs {ABI_VERSION}; "
                       "rebuild it or reinstall the package")
fj_abi_minor = _proto("fj_abi_minor", c_int32)
fj_version = _proto("fj_version", c_char_p)
fj_status_string = _proto("fj_status_string", c_char_p, c_int32)
fj_status_name = _proto("fj_status_name", c_char_p, c_int32)
fj_status_count = _proto("fj_status_count", c_int32, POINTER(c_size_t))
fj_status_at = _proto("fj_status_at", c_int32, c_size_t, _IP)
fj_flag_count = _proto("fj_flag_count", c_int32, POINTER(c_size_t))
fj_flag_at = _proto("fj_flag_at", c_int32, c_size_t, _IP, POINTER(c_char_p), POINTER(c_char_p))
fj_struct_size = _proto("fj_struct_size", c_int32, c_int32, c_int32, POINTER(c_size_t))
fj_key_count = _proto("fj_key_count", c_int32, POINTER(c_size_t))
fj_key_find = _proto("fj_key_find", c_int32, c_char_p, POINTER(c_size_t))
fj_output_count = _proto("fj_output_count", c_int32, c_int32, POINTER(c_size_t))
fj_config_default = _proto("fj_config_default", c_int32, _BP, c_size_t)
fj_config_set_double = _proto("fj_config_set_double", c_int32, _BP, c_size_t, c_char_p, c_double)
fj_config_get_double = _proto("fj_config_get_double", c_int32, _BP, c_size_t, c_char_p, _DP)
fj_config_set_int = _proto("fj_config_set_int", c_int32, _BP, c_size_t, c_char_p, ctypes.c_int64)
fj_config_get_int = _proto("fj_config_get_int", c_int32, _BP, c_size_t, c_char_p, POINTER(ctypes.c_int64))
fj_config_set_uint64 = _proto("fj_config_set_uint64", c_int32, _BP, c_size_t, c_char_p, ctypes.c_uint64)
fj_config_get_uint64 = _proto("fj_config_get_uint64", c_int32, _BP, c_size_t, c_char_p, POINTER(ctypes.c_uint64))
fj_config_set_string = _proto("fj_config_set_string", c_int32, _BP, c_size_t, c_char_p, c_char_p)
fj_config_get_string = _proto("fj_config_get_string", c_int32, _BP, c_size_t, c_char_p, POINTER(c_char_p))
fj_config_set_doubles = _proto("fj_config_set_doubles", c_int32, _BP, c_size_t, c_char_p, _DP, c_size_t)
fj_config_get_doubles = _proto("fj_config_get_doubles", c_int32, _BP, c_size_t, c_char_p, _DP, c_size_t,
                               POINTER(c_size_t))
fj_theta_box = _proto("fj_theta_box", c_int32, _DP, c_size_t, _DP, c_size_t)
fj_canonical_params = _proto("fj_canonical_params", c_int32, _DP, c_size_t, _DP, c_size_t)
fj_x_to_z = _proto("fj_x_to_z", c_int32, _DP, c_size_t, _DP, c_size_t, _DP, c_size_t)
fj_z_to_x = _proto("fj_z_to_x", c_int32, _DP, c_size_t, _DP, c_size_t, _DP, c_size_t)


def _count(fn, *args) -> int:
    n = c_size_t()
    if fn(*args, ctypes.byref(n)) != 0:  # pragma: no cover - a library without its tables
        raise LibraryError(f"flexjoint: {_LABEL}: {fn.__name__} failed")
    return n.value


# ---- statuses and flags: names and values from the library's lists ------------------------------
def _statuses() -> dict[int, str]:
    out = {}
    for i in range(_count(fj_status_count)):
        code = c_int32()
        fj_status_at(i, ctypes.byref(code))
        out[code.value] = fj_status_name(code.value).decode()
    return out


STATUS_NAMES = _statuses()
# OK, DIVERGED, ..., ERR_NULL_POINTER, ..., ERR_UNKNOWN_KEY: the C identifiers without FJ_ (ERR_ exactly
# for the negative codes, as the C list guarantees).
for _code, _name in STATUS_NAMES.items():
    globals()[("ERR_" if _code < 0 else "") + _name.upper()] = _code


class HandleOwner:
    """A Python object that owns one library handle (Simulation, Controller, Plant, Trajectory):
    close() (idempotent; also run when the object is garbage collected), use as a context manager, and
    .handle, which refuses a closed object. A subclass sets self._handle, self._finalizer =
    weakref.finalize(self, fj_X_destroy, handle) and the class attribute _closed_message."""

    _closed_message = "the object is closed"

    def close(self) -> None:
        self._finalizer()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    @property
    def handle(self):
        if not self._finalizer.alive:
            raise FlexjointError(self._closed_message, ERR_NULL_POINTER)
        return self._handle


def _flags() -> dict[str, int]:
    out = {}
    for i in range(_count(fj_flag_count)):
        bit, name = c_int32(), c_char_p()
        fj_flag_at(i, ctypes.byref(bit), ctypes.byref(name), None)
        out[name.value.decode()] = bit.value
    return out


FLAGS = _flags()  # {"saturated": 1, "projection": 2, ...}
for _name, _bit in FLAGS.items():
    globals()["FLAG_" + _name.upper()] = _bit  # FLAG_SATURATED, FLAG_REJECTED, ...
del _code, _name, _bit

# Struct ids of fj_struct_size (enum fj_struct).
STRUCT_CONFIG, STRUCT_SAMPLE, STRUCT_RUN_BUFFERS, STRUCT_CTRL_INPUT, STRUCT_CTRL_OUTPUT, STRUCT_CTRL_RUN_BUFFERS, \
    STRUCT_KEY_INFO, STRUCT_OUTPUT_INFO, STRUCT_TRAJ_SPEC = range(9)


def struct_size(which: int, minor: int = -1) -> int:
    """sizeof struct `which` (STRUCT_*) in the library's ABI (minor -1: its own)."""
    n = c_size_t()
    if fj_struct_size(which, minor, ctypes.byref(n)) != 0:
        raise FlexjointError(f"fj_struct_size({which}, {minor}): no such struct or minor", ERR_OUT_OF_RANGE)
    return n.value


def _checked(struct, which: int, what: str):
    if ctypes.sizeof(struct) != struct_size(which):
        raise LibraryError(f"flexjoint: {_LABEL}: the layout of {what} differs between the library and the Python side")
    return struct


# ---- the key table (fj_key_at) -----------------------------------------------------------------------
class _KeyInfo(ctypes.Structure):  # fj_key_info, the table's row: read-only, written by the library
    _fields_ = [("path", c_char_p), ("member", c_char_p), ("type", c_int32), ("use", c_uint32),
                ("count", c_size_t), ("offset", c_size_t), ("size", c_size_t), ("count_offset", c_size_t),
                ("choices", POINTER(c_char_p)), ("n_choices", c_size_t), ("unit", c_char_p),
                ("range", c_char_p), ("doc", c_char_p), ("host_default", c_double), ("abi_minor", c_int32)]


_checked(_KeyInfo, STRUCT_KEY_INFO, "fj_key_info")
fj_key_at = _proto("fj_key_at", c_int32, c_size_t, POINTER(_KeyInfo), c_size_t)

# enum fj_key_type and the FJ_KEY_USE_* / FJ_KEY_INTERNAL bits of flexjoint.h
KEY_DOUBLE, KEY_OPTIONAL, KEY_INT32, KEY_UINT64, KEY_ENUM, KEY_COUNT, KEY_LIST, KEY_PAIRS, KEY_RANGES, \
    KEY_CHANGES, KEY_HOST_DOUBLE, KEY_HOST_INT = range(12)
USE_SIM, USE_CTRL, USE_HOST, KEY_INTERNAL = 1, 2, 4, 8
_NONE = ctypes.c_size_t(-1).value  # SIZE_MAX


class Key:
    """One configuration key of the library's table (fj_key_info)."""

    __slots__ = ("path", "member", "type", "use", "count", "offset", "size", "count_offset", "choices", "unit",
                 "range", "doc", "host_default", "abi_minor")

    def __init__(self, k: _KeyInfo):
        self.path = k.path.decode()
        self.member = k.member.decode() if k.member else None
        self.type, self.use, self.count = k.type, k.use, k.count
        self.offset = None if k.offset == _NONE else k.offset
        self.size = k.size
        self.count_offset = None if k.count_offset == _NONE else k.count_offset
        self.choices = tuple(k.choices[i].decode() for i in range(k.n_choices))
        self.unit, self.range, self.doc = k.unit.decode(), k.range.decode(), k.doc.decode()
        self.host_default = k.host_default
        self.abi_minor = k.abi_minor

    @property
    def host_only(self) -> bool:
        return self.type in (KEY_HOST_DOUBLE, KEY_HOST_INT)

    @property
    def internal(self) -> bool:
        return bool(self.use & KEY_INTERNAL)

    def __repr__(self) -> str:
        return f"<flexjoint key {self.path}>"


def _keys() -> tuple[Key, ...]:
    out = []
    for i in range(_count(fj_key_count)):
        k = _KeyInfo()
        fj_key_at(i, ctypes.byref(k), ctypes.sizeof(k))
        out.append(Key(k))
    return tuple(out)


KEYS = _keys()  # the rows of config_keys.def, in order
KEY_BY_PATH = {k.path: k for k in KEYS}
MAX_SINE_TERMS = KEY_BY_PATH["reference.amplitudes"].count
MAX_PLANT_CHANGES = KEY_BY_PATH["plant_change"].count
CONTROLLER_KINDS = {name: i for i, name in enumerate(KEY_BY_PATH["controller.kind"].choices)}
DISTURBANCE_KINDS = {name: i for i, name in enumerate(KEY_BY_PATH["disturbance.kind"].choices)}
KFILTER_INITS = {name: i for i, name in enumerate(KEY_BY_PATH["controller.kfilter_init"].choices)}
CONFIG_SIZE = struct_size(STRUCT_CONFIG)


class ConfigStruct:
    """An fj_config: the library's bytes (CONFIG_SIZE of them, fj_config_default first), read and
    written by key through the table's offsets: ``c["plant.K"]``, ``c["plant.x0"]`` (a list),
    ``c["controller.kind"]`` (the choice's name). No mirror of the layout: the library says where
    each key lives. `buffer` is what the C calls take."""

    __slots__ = ("buffer",)

    def __init__(self, buffer=None):
        self.buffer = (ctypes.c_ubyte * CONFIG_SIZE)() if buffer is None else buffer
        if buffer is None:
            check(fj_config_default(self.buffer, CONFIG_SIZE), what="fj_config_default")

    def copy(self) -> "ConfigStruct":
        return ConfigStruct(type(self.buffer).from_buffer_copy(self.buffer))

    def raw(self) -> bytes:
        return bytes(self.buffer)

    def _view(self, fmt: str, offset: int, n: int = 1):
        import struct
        return struct.unpack_from(f"={n}{fmt}", self.buffer, offset)

    def __getitem__(self, path: str):
        k = KEY_BY_PATH[path]
        if k.offset is None:
            raise KeyError(f"{path} is a host-only key (not in fj_config)")
        t = k.type
        if t in (KEY_DOUBLE, KEY_OPTIONAL):
            v = list(self._view("d", k.offset, k.count))
            return v[0] if k.count == 1 else v
        if t in (KEY_INT32, KEY_COUNT):
            return self._view("i", k.offset)[0]
        if t == KEY_UINT64:
            return self._view("Q", k.offset)[0]
        if t == KEY_ENUM:
            v = self._view("i", k.offset)[0]
            return k.choices[v] if 0 <= v < len(k.choices) else v
        if t == KEY_LIST:
            n = self._view("i", k.count_offset)[0]
            return list(self._view("d", k.offset, max(0, min(n, k.count))))
        if t in (KEY_PAIRS, KEY_RANGES):
            v = self._view("d", k.offset, 2 * k.count)
            return [list(v[2 * i:2 * i + 2]) for i in range(k.count)]
        if t == KEY_CHANGES:
            n = self._view("i", k.count_offset)[0]
            return [_CHANGE.unpack_from(self.buffer, k.offset + i * _CHANGE.size) for i in range(max(0, n))]
        raise KeyError(path)  # pragma: no cover

    def __setitem__(self, path: str, value) -> None:
        import struct
        k = KEY_BY_PATH[path]
        if k.offset is None:
            raise KeyError(f"{path} is a host-only key (not in fj_config)")
        t = k.type
        if t in (KEY_DOUBLE, KEY_OPTIONAL):
            values = [value] if k.count == 1 else list(value)
            struct.pack_into(f"={k.count}d", self.buffer, k.offset, *values)
        elif t in (KEY_INT32, KEY_COUNT):
            struct.pack_into("=i", self.buffer, k.offset, value)
        elif t == KEY_UINT64:
            struct.pack_into("=Q", self.buffer, k.offset, value)
        elif t == KEY_ENUM:
            struct.pack_into("=i", self.buffer, k.offset, k.choices.index(value) if isinstance(value, str) else value)
        elif t == KEY_LIST:
            values = list(value)
            struct.pack_into(f"={len(values)}d", self.buffer, k.offset, *values)
            struct.pack_into("=i", self.buffer, k.count_offset, len(values))
        elif t in (KEY_PAIRS, KEY_RANGES):
            struct.pack_into(f"={2 * k.count}d", self.buffer, k.offset, *[x for pair in value for x in pair])
        elif t == KEY_CHANGES:
            for i, change in enumerate(value):  # (t, mask, I, J, K, Mgl)
                _CHANGE.pack_into(self.buffer, k.offset + i * _CHANGE.size, *change)
            struct.pack_into("=i", self.buffer, k.count_offset, len(value))
        else:  # pragma: no cover
            raise KeyError(path)


def _change_layout():
    import struct
    fmt = struct.Struct("=dI4xdddd")  # fj_plant_change: t, mask, I, J, K, Mgl
    if fmt.size != KEY_BY_PATH["plant_change"].size // MAX_PLANT_CHANGES:
        raise LibraryError(f"flexjoint: {_LABEL}: the layout of fj_plant_change differs between the library and Python")
    return fmt


_CHANGE = _change_layout()


# ---- the presets (fj_config_preset, fj_preset_at: presets.def, the shipped TOML files in C) ------------
fj_config_preset = _proto("fj_config_preset", c_int32, _BP, c_size_t, c_int32)
fj_preset_count = _proto("fj_preset_count", c_int32, POINTER(c_size_t))
fj_preset_at = _proto("fj_preset_at", c_int32, c_size_t, _IP, POINTER(c_char_p), POINTER(c_char_p))
fj_preset_find = _proto("fj_preset_find", c_int32, c_char_p, _IP)


def _presets() -> dict[str, tuple[int, str]]:
    out = {}
    for i in range(_count(fj_preset_count)):
        value, name, doc = c_int32(), c_char_p(), c_char_p()
        fj_preset_at(i, ctypes.byref(value), ctypes.byref(name), ctypes.byref(doc))
        out[name.value.decode()] = (value.value, doc.value.decode())
    return out


PRESETS = {name: value for name, (value, _) in _presets().items()}  # {"default": 0, "hardware": 1, ...}
PRESET_DOCS = {name: doc for name, (_, doc) in _presets().items()}


def preset_struct(name: str) -> ConfigStruct:
    """The library's preset `name` (fj_config_preset) as a ConfigStruct."""
    if name not in PRESETS:
        raise FlexjointError(f"no preset {name!r} (the library's: {', '.join(PRESETS)})", ERR_BAD_KIND)
    c = ConfigStruct()
    check(fj_config_preset(c.buffer, CONFIG_SIZE, PRESETS[name]), what=f"fj_config_preset({name})")
    return c


# ---- the output signals (fj_output_at) -----------------------------------------------------------------
class _OutputInfo(ctypes.Structure):  # fj_output_info
    _fields_ = [("name", c_char_p), ("is_int", c_int32), ("cols", c_size_t), ("sample_offset", c_size_t),
                ("buffer_offset", c_size_t), ("unit", c_char_p), ("doc", c_char_p), ("abi_minor", c_int32)]


_checked(_OutputInfo, STRUCT_OUTPUT_INFO, "fj_output_info")
fj_output_at = _proto("fj_output_at", c_int32, c_int32, c_size_t, POINTER(_OutputInfo), c_size_t)
OUTPUTS_SIM_SET, OUTPUTS_CTRL_SET = 0, 1


class Output:
    """One output signal: name, is_int, cols (values per sample), unit, doc."""

    __slots__ = ("name", "is_int", "cols", "sample_offset", "buffer_offset", "unit", "doc")

    def __init__(self, o: _OutputInfo):
        self.name, self.is_int, self.cols = o.name.decode(), bool(o.is_int), o.cols
        self.sample_offset = None if o.sample_offset == _NONE else o.sample_offset
        self.buffer_offset = o.buffer_offset
        self.unit, self.doc = o.unit.decode(), o.doc.decode()

    @property
    def ctype(self):
        return c_int32 if self.is_int else c_double

    @property
    def itemsize(self) -> int:
        return 4 if self.is_int else 8


def _outputs(which: int) -> tuple[Output, ...]:
    out = []
    for i in range(_count(fj_output_count, which)):
        o = _OutputInfo()
        fj_output_at(which, i, ctypes.byref(o), ctypes.sizeof(o))
        out.append(Output(o))
    return tuple(out)


SIM_OUTPUTS = _outputs(OUTPUTS_SIM_SET)    # fj_sim_run's buffers, fj_sample's members (outputs.def)
CTRL_OUTPUTS = _outputs(OUTPUTS_CTRL_SET)  # fj_ctrl_run's output buffers, fj_ctrl_output's members


def _value_field(o: Output):
    return (o.name, o.ctype * o.cols if o.cols > 1 else o.ctype)


def _buffer_fields(outputs):
    return [f for o in outputs for f in ((o.name, POINTER(o.ctype)), (o.name + "_len", c_size_t))]


def _struct(name: str, fields, which: int, offsets: dict[str, int]):
    cls = type(name, (ctypes.Structure,), {"_fields_": fields})
    _checked(cls, which, name)
    for field, off in offsets.items():
        if getattr(cls, field).offset != off:
            raise LibraryError(f"flexjoint: {_LABEL}: {name}.{field} is at {getattr(cls, field).offset}, the library says {off}")
    return cls


# The structs of the output signals, built from the library's table (and checked against its offsets).
Sample = _struct("Sample", [_value_field(o) for o in SIM_OUTPUTS if o.sample_offset is not None], STRUCT_SAMPLE,
                 {o.name: o.sample_offset for o in SIM_OUTPUTS if o.sample_offset is not None})
RunBuffers = _struct("RunBuffers", _buffer_fields(SIM_OUTPUTS), STRUCT_RUN_BUFFERS,
                     {o.name: o.buffer_offset for o in SIM_OUTPUTS})
CtrlOutput = _struct("CtrlOutput", [_value_field(o) for o in CTRL_OUTPUTS], STRUCT_CTRL_OUTPUT,
                     {o.name: o.sample_offset for o in CTRL_OUTPUTS})


class CtrlInput(ctypes.Structure):  # fj_ctrl_input (hand-written in flexjoint.h: the controller's inputs)
    _fields_ = [("y", c_double), ("x", c_double * 4), ("y_ref", c_double * 5), ("y_motor", c_double)]


_checked(CtrlInput, STRUCT_CTRL_INPUT, "fj_ctrl_input")
CtrlRunBuffers = _struct("CtrlRunBuffers", [("y", _DP), ("y_len", c_size_t), ("x", _DP), ("x_len", c_size_t),
                                            ("y_ref", _DP), ("y_ref_len", c_size_t), ("y_ref_order", c_int32)]
                         + _buffer_fields(CTRL_OUTPUTS), STRUCT_CTRL_RUN_BUFFERS,
                         {o.name: o.buffer_offset for o in CTRL_OUTPUTS})

# ---- the handles ---------------------------------------------------------------------------------------------
fj_sim_create = _proto("fj_sim_create", c_int32, _BP, c_size_t, POINTER(SimHandle), ctypes.c_char_p, c_size_t)
fj_sim_destroy = _proto("fj_sim_destroy", c_int32, SimHandle)
fj_sim_configure = _proto("fj_sim_configure", c_int32, SimHandle, _BP, c_size_t)
fj_sim_get_config = _proto("fj_sim_get_config", c_int32, SimHandle, _BP, c_size_t)
fj_sim_set_reference_samples = _proto("fj_sim_set_reference_samples", c_int32, SimHandle, _DP, c_size_t, _DP,
                                      c_size_t, c_int32, c_double)
fj_sim_reset = _proto("fj_sim_reset", c_int32, SimHandle)
fj_sim_set_plant_params = _proto("fj_sim_set_plant_params", c_int32, SimHandle, _DP, c_size_t)
fj_sim_set_controller = _proto("fj_sim_set_controller", c_int32, SimHandle, _BP, c_size_t)
fj_sim_step = _proto("fj_sim_step", c_int32, SimHandle, POINTER(Sample), c_size_t)
fj_sim_run = _proto("fj_sim_run", c_int32, SimHandle, c_size_t, POINTER(RunBuffers), c_size_t,
                    POINTER(c_size_t))
fj_sim_time = _proto("fj_sim_time", c_int32, SimHandle, _DP)
fj_sim_stopped_at = _proto("fj_sim_stopped_at", c_int32, SimHandle, _DP)
fj_sim_last_error = _proto("fj_sim_last_error", c_char_p, SimHandle)

fj_ctrl_size = _proto("fj_ctrl_size", c_int32, POINTER(c_size_t), POINTER(c_size_t))
fj_ctrl_init = _proto("fj_ctrl_init", c_int32, c_void_p, c_size_t, _BP, c_size_t, POINTER(CtrlHandle), c_char_p,
                      c_size_t)
fj_ctrl_create = _proto("fj_ctrl_create", c_int32, _BP, c_size_t, POINTER(CtrlHandle), c_char_p, c_size_t)
fj_ctrl_destroy = _proto("fj_ctrl_destroy", c_int32, CtrlHandle)
fj_ctrl_configure = _proto("fj_ctrl_configure", c_int32, CtrlHandle, _BP, c_size_t)
fj_ctrl_get_config = _proto("fj_ctrl_get_config", c_int32, CtrlHandle, _BP, c_size_t)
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
fj_ctrl_export_size = _proto("fj_ctrl_export_size", c_int32, CtrlHandle, POINTER(c_size_t), POINTER(c_size_t))
fj_ctrl_export = _proto("fj_ctrl_export", c_int32, CtrlHandle, _DP, c_size_t, POINTER(ctypes.c_int64), c_size_t)
fj_ctrl_init_exported = _proto("fj_ctrl_init_exported", c_int32, c_void_p, c_size_t, _BP, c_size_t, _DP, c_size_t,
                               POINTER(ctypes.c_int64), c_size_t, POINTER(CtrlHandle), c_char_p, c_size_t)


def ctrl_export(handle):
    """(status, data, ints) of fj_ctrl_export_size + fj_ctrl_export on a controller handle: data a float64
    and ints an int64 NumPy array (None on a failed status; the caller checks it)."""
    import numpy as np  # noqa: PLC0415
    nd, ni = c_size_t(), c_size_t()
    status = fj_ctrl_export_size(handle, ctypes.byref(nd), ctypes.byref(ni))
    if status != OK:
        return status, None, None
    data = np.empty(nd.value, dtype=np.float64)
    ints = np.empty(ni.value, dtype=np.int64)
    status = fj_ctrl_export(handle, data.ctypes.data_as(_DP), nd.value,
                            ints.ctypes.data_as(POINTER(ctypes.c_int64)), ni.value)
    return status, (data if status == OK else None), (ints if status == OK else None)

# ---- the trajectory generator (fj_traj_*) ------------------------------------------------------------
TrajHandle = c_void_p


class TrajSpec(ctypes.Structure):  # fj_traj_spec (hand-written in flexjoint.h; fj_traj_spec_default fills it)
    _fields_ = [("abi_version", c_uint32), ("struct_size", c_uint32), ("dt", c_double), ("start", c_double),
                ("initial_hold", c_double), ("max_velocity", c_double), ("max_acceleration", c_double),
                ("max_jerk", c_double), ("feasibility", c_int32), ("reserved", c_int32),
                ("torque_fraction", c_double), ("torque_limit", c_double), ("plant", c_double * 4)]


_checked(TrajSpec, STRUCT_TRAJ_SPEC, "fj_traj_spec")
# enum fj_traj_feasibility: the choices of reference.feasibility in the library's key table (kinds.def)
TRAJ_FEASIBILITY = {name: i for i, name in enumerate(KEY_BY_PATH["reference.feasibility"].choices)}
TRAJ_BOUNDS = ("none", "duration", "velocity", "acceleration", "jerk", "torque")  # enum fj_traj_bound
fj_traj_spec_default = _proto("fj_traj_spec_default", c_int32, POINTER(TrajSpec), c_size_t)
fj_traj_create = _proto("fj_traj_create", c_int32, POINTER(TrajSpec), c_size_t, _DP, c_size_t, _DP, c_size_t, _DP,
                        c_size_t, POINTER(TrajHandle), c_char_p, c_size_t)
fj_traj_destroy = _proto("fj_traj_destroy", c_int32, TrajHandle)
fj_traj_reset = _proto("fj_traj_reset", c_int32, TrajHandle)
fj_traj_step = _proto("fj_traj_step", c_int32, TrajHandle, _DP, c_size_t)
fj_traj_sample = _proto("fj_traj_sample", c_int32, TrajHandle, _DP, c_size_t, _DP, c_size_t)
fj_traj_duration = _proto("fj_traj_duration", c_int32, TrajHandle, _DP)
fj_traj_move_count = _proto("fj_traj_move_count", c_int32, TrajHandle, POINTER(c_size_t))
fj_traj_move_info = _proto("fj_traj_move_info", c_int32, TrajHandle, c_size_t, _DP, _DP, _DP, _DP, _IP)
fj_traj_last_error = _proto("fj_traj_last_error", c_char_p, TrajHandle)


def _darr(a):
    """A pointer to a float64 C-contiguous NumPy array's data (None: NULL)."""
    return None if a is None or a.size == 0 else a.ctypes.data_as(_DP)


def traj_spec_default() -> TrajSpec:
    spec = TrajSpec()
    check(fj_traj_spec_default(ctypes.byref(spec), ctypes.sizeof(spec)), what="fj_traj_spec_default")
    return spec


def traj_create(spec: TrajSpec, targets, dwell, durations):
    """A heap fj_traj of float64 contiguous arrays (one value per move each); ConfigError-style
    failures raise FlexjointError subclasses through the caller (flexjoint.trajectory)."""
    from .config import ConfigError  # noqa: PLC0415  (config imports this module)
    handle = TrajHandle()
    err = ctypes.create_string_buffer(512)
    n = targets.size
    status = fj_traj_create(ctypes.byref(spec), ctypes.sizeof(spec), _darr(targets), n, _darr(dwell),
                            dwell.size if n else 0, _darr(durations), durations.size if n else 0,
                            ctypes.byref(handle), err, len(err))
    if status != OK:
        raise ConfigError(err.value.decode() or status_string(status), status)
    return handle


def traj_sample(handle, t):
    import numpy as np  # noqa: PLC0415
    out = np.empty((t.size, 5))
    check(fj_traj_sample(handle, _darr(t), t.size, _darr(out), out.size), handle, "sample",
          last_error=fj_traj_last_error)
    return out


def traj_step(handle):
    import numpy as np  # noqa: PLC0415
    out = np.empty(5)
    check(fj_traj_step(handle, _darr(out), 5), handle, "step", last_error=fj_traj_last_error)
    return out


def traj_duration(handle) -> float:
    d = c_double()
    check(fj_traj_duration(handle, ctypes.byref(d)), handle, "duration", last_error=fj_traj_last_error)
    return d.value


def traj_moves(handle) -> list[dict]:
    n = c_size_t()
    check(fj_traj_move_count(handle, ctypes.byref(n)), handle, "moves", last_error=fj_traj_last_error)
    out = []
    for i in range(n.value):
        v = [c_double() for _ in range(4)]
        b = c_int32()
        check(fj_traj_move_info(handle, i, *(ctypes.byref(x) for x in v), ctypes.byref(b)), handle, "moves",
              last_error=fj_traj_last_error)
        out.append({"start_time": v[0].value, "duration": v[1].value, "peak_torque": v[2].value,
                    "peak_torque_time": v[3].value, "bound": TRAJ_BOUNDS[b.value]})
    return out


fj_plant_create = _proto("fj_plant_create", c_int32, _BP, c_size_t, POINTER(PlantHandle), c_char_p, c_size_t)
fj_plant_destroy = _proto("fj_plant_destroy", c_int32, PlantHandle)
fj_plant_reset = _proto("fj_plant_reset", c_int32, PlantHandle, _DP, c_size_t)
fj_plant_run = _proto("fj_plant_run", c_int32, PlantHandle, c_size_t, _DP, c_size_t, _DP, c_size_t, _DP, c_size_t,
                      _DP, c_size_t)
fj_plant_state = _proto("fj_plant_state", c_int32, PlantHandle, _DP, c_size_t, _DP)
fj_plant_last_error = _proto("fj_plant_last_error", c_char_p, PlantHandle)


def bind_plant_sample(handle, u, x, y, y_motor):
    """fj_plant_run with n = 1 into float64 arrays (u: 1, x: 4, y: 1, y_motor: 1), bound once: a
    no-argument call returning the status (the per-sample loops of report/evaluate.py)."""
    args = (handle, 1, u.ctypes.data_as(_DP), 1, x.ctypes.data_as(_DP), 4, y.ctypes.data_as(_DP), 1,
            y_motor.ctypes.data_as(_DP), 1)
    run = fj_plant_run
    return lambda: run(*args)


def bind_ctrl_step(handle, inp: "CtrlInput", out: "CtrlOutput"):
    """fj_ctrl_step(handle, &inp, &out), bound once: a no-argument call returning the status."""
    args = (handle, ctypes.byref(inp), ctypes.sizeof(inp), ctypes.byref(out), ctypes.sizeof(out))
    step = fj_ctrl_step
    return lambda: step(*args)


# -- calling helpers: what the other modules use instead of ctypes (this module owns it) ------------
_CTYPE_OF_DTYPE = {"float64": c_double, "int32": c_int32}


def array_ptr(a, ctype=None):
    """A pointer to a C-contiguous NumPy array's data, typed by its dtype (float64: double*, int32:
    int32_t*) or by `ctype`; None for None (NULL)."""
    if a is None:
        return None
    if ctype is None:
        ctype = _CTYPE_OF_DTYPE.get(a.dtype.name)
        if ctype is None:
            raise TypeError(f"array_ptr: no C type for dtype {a.dtype.name} (float64 or int32)")
    return a.ctypes.data_as(POINTER(ctype))


def struct_args(struct) -> tuple:
    """(&struct, sizeof struct): the pair every C function taking a struct with its size expects."""
    return ctypes.byref(struct), ctypes.sizeof(struct)


def create(fn, buffer, handle_type=c_void_p) -> tuple[int, object, str]:
    """fn(cfg, FJ_CONFIG_SIZE, &handle, err, len) of an fj_*_create: (status, handle, the library's
    message when status != OK, else "")."""
    handle = handle_type()
    err = ctypes.create_string_buffer(512)
    status = fn(buffer, CONFIG_SIZE, ctypes.byref(handle), err, len(err))
    message = "" if status == OK else (err.value.decode(errors="replace") or status_string(status))
    return status, handle, message


def call_out(fn, *args, ctype=c_double) -> tuple[int, object]:
    """fn(*args, &out) for a function with one scalar output of type `ctype`: (status, out)."""
    out = ctype()
    status = fn(*args, ctypes.byref(out))
    return status, out.value


def fmu_describe_function(path: str):
    """flexjoint_fmu_describe(int) -> const char* of the FMU binary at `path`, or None when the binary
    has no such symbol. OSError when it cannot be loaded."""
    lib = ctypes.CDLL(path)
    if not hasattr(lib, "flexjoint_fmu_describe"):
        return None
    fn = lib.flexjoint_fmu_describe
    fn.restype = c_char_p
    fn.argtypes = [ctypes.c_int]
    return fn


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
