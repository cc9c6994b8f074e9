"""The key table from Python: the schema, its defaults and the conversion to the C struct all come
from the library's table (fj_key_at), so they are checked here against the library's own key-value
access (fj_config_get_* / set_*, a second path to the same bytes); the docs tables are the table's
output; the status codes, kinds and flags are the library's lists."""
import ctypes
import math
import subprocess
import sys
from pathlib import Path

import pytest

import flexjoint
from flexjoint import _lib, keys
from flexjoint.config import SCHEMA, Config, to_c_struct

ROOT = Path(__file__).resolve().parents[2]


def _c_get(c: _lib.ConfigStruct, key: _lib.Key):
    """A key's value read by the C library's getters (not by Python's offsets)."""
    p, size = key.path.encode(), _lib.CONFIG_SIZE
    if key.type in (_lib.KEY_DOUBLE, _lib.KEY_OPTIONAL) and key.count == 1:
        v = ctypes.c_double()
        assert _lib.fj_config_get_double(c.buffer, size, p, ctypes.byref(v)) == _lib.OK
        return v.value
    if key.type in (_lib.KEY_DOUBLE, _lib.KEY_LIST, _lib.KEY_PAIRS, _lib.KEY_RANGES):
        buf, n = (ctypes.c_double * 16)(), ctypes.c_size_t()
        assert _lib.fj_config_get_doubles(c.buffer, size, p, buf, 16, ctypes.byref(n)) == _lib.OK
        return list(buf[:n.value])
    if key.type == _lib.KEY_ENUM:
        s = ctypes.c_char_p()
        assert _lib.fj_config_get_string(c.buffer, size, p, ctypes.byref(s)) == _lib.OK
        return s.value.decode()
    if key.type == _lib.KEY_UINT64:
        v = ctypes.c_uint64()
        assert _lib.fj_config_get_uint64(c.buffer, size, p, ctypes.byref(v)) == _lib.OK
        return v.value
    v = ctypes.c_int64()
    assert _lib.fj_config_get_int(c.buffer, size, p, ctypes.byref(v)) == _lib.OK
    return v.value


def _schema_value(data: dict, key: _lib.Key):
    """What the C member of a key holds for a resolved configuration, in _c_get's terms."""
    node = data
    for name in key.path.split("."):
        node = node[name]
    if key.type == _lib.KEY_OPTIONAL:
        return math.inf if node is None else node
    if key.type == _lib.KEY_PAIRS:
        pairs = [[-math.inf, math.inf]] * key.count if node is None else node
        return [x for pair in pairs for x in pair]
    if key.type == _lib.KEY_RANGES:
        return [math.nan] * 8 if node is None else [x for n in ("I", "J", "K", "Mgl") for x in node[n]]
    return node


def _same(a, b) -> bool:
    if isinstance(a, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b))


CUSTOM = {"simulation": {"dt": 5e-4, "plant_substeps": 3, "divergence_bound": 50.0},
          "plant": {"K": 31.0, "x0": [0.1, 0.2, 0.3, 0.4], "noise_seed": 2 ** 64 - 1, "measurement_delay": 1,
                    "encoder_counts_per_rev": 4096, "measurement_noise_std": 1e-4},
          "reference": {"amplitudes": [0.5, 0.25], "frequencies": [1.0, 2.0], "phases": [0.0, 0.3],
                        "transition_time": 0.2},
          "disturbance": {"kind": "step", "amplitude": 0.5, "step_time": 1.0},
          "plant_change": [{"t": 1.0, "Mgl": 7.5}, {"t": 2.0, "K": 35.0, "I": 1.1}],
          "controller": {"kind": "aof", "torque_limit": 20.0, "theta0": [2.0, 0.12, 5.0, 0.025],
                         "parameter_ranges": {"I": [0.5, 2.0], "J": [0.5, 2.0], "K": [30.0, 50.0], "Mgl": [2.0, 8.0]},
                         "kfilter_init": "rest", "max_rejections": 7, "aof": {"bandwidth": 6.0, "covariance": [1, 2, 3, 4]},
                         "open_loop_input": {"amplitudes": [2.0], "frequencies": [0.5], "phases": [1.0]}}}


def test_schema_is_the_library_table_and_its_defaults_are_fj_config_default():
    flat = {}

    def walk(node, prefix=""):
        for k, v in node.items():
            if isinstance(v, dict):
                walk(v, prefix + k + ".")
            else:
                flat[prefix + k] = v
    walk(SCHEMA)
    table = [k.path for k in _lib.KEYS if not k.internal and k.type != _lib.KEY_CHANGES]
    # every key, nothing else; within a section in the table's order (a key appended to the table later
    # joins its section: plant.* rows of ABI 8.1 sit at the table's end, in the schema's plant section)
    assert sorted(flat) == sorted(table) and len(flat) == len(table)

    def prefixes(path):
        parts = path.split(".")
        return [".".join(parts[:i]) for i in range(1, len(parts) + 1)]
    first = {}
    for i, path in enumerate(table):
        for pre in prefixes(path):
            first.setdefault(pre, i)
    assert list(flat) == sorted(table, key=lambda p: [first[pre] for pre in prefixes(p)])
    d = _lib.ConfigStruct()
    defaults = flexjoint.config.defaults()
    for key in _lib.KEYS:
        if key.internal or key.type == _lib.KEY_CHANGES:
            continue
        if key.host_only:
            assert flat[key.path][0] == key.host_default, key.path
            continue
        assert _same(_c_get(d, key), _schema_value(defaults, key)), key.path
    assert defaults["plant_change"] == []
    assert d["plant_change.count"] == 0


def test_python_conversion_writes_every_key_where_the_library_reads_it():
    data = Config(CUSTOM).data
    c = to_c_struct(data)
    for key in _lib.KEYS:
        if key.offset is None or key.internal or key.type == _lib.KEY_CHANGES:
            continue
        assert _same(_c_get(c, key), _schema_value(data, key)), key.path
    size = _lib.CONFIG_SIZE
    v = ctypes.c_double()
    assert _lib.fj_config_get_double(c.buffer, size, b"plant_change[1].K", ctypes.byref(v)) == _lib.OK
    assert v.value == 35.0
    assert _lib.fj_config_get_double(c.buffer, size, b"plant_change[1].Mgl", ctypes.byref(v)) == _lib.OK
    assert math.isnan(v.value)  # not changed by that entry
    n = ctypes.c_int64()
    assert _lib.fj_config_get_int(c.buffer, size, b"plant_change.count", ctypes.byref(n)) == _lib.OK
    assert n.value == 2
    # The library runs it, and its C key API and Python's offsets agree on a value set through C.
    assert _lib.fj_config_set_double(c.buffer, size, b"controller.aof.bandwidth", 6.5) == _lib.OK
    assert c["controller.aof.bandwidth"] == 6.5
    with flexjoint.Simulation(Config(CUSTOM)) as sim:
        sim.run(10)


def test_key_api_statuses_from_python():
    c = _lib.ConfigStruct()
    size = _lib.CONFIG_SIZE
    assert _lib.fj_config_set_double(c.buffer, size, b"controller.nope", 1.0) == _lib.ERR_UNKNOWN_KEY
    assert _lib.fj_config_set_double(c.buffer, size, b"controller.kind", 1.0) == _lib.ERR_BAD_KIND
    assert _lib.fj_config_set_string(c.buffer, size, b"controller.kind", b"pid") == _lib.ERR_BAD_KIND
    assert _lib.fj_config_set_int(c.buffer, size, b"controller.max_rejections", 2 ** 31) == _lib.ERR_OUT_OF_RANGE
    three = (ctypes.c_double * 3)(1, 2, 3)
    assert _lib.fj_config_set_doubles(c.buffer, size, b"plant.x0", three, 3) == _lib.ERR_BAD_LENGTH
    assert _lib.fj_config_set_double(c.buffer, size + 8, b"plant.K", 1.0) == _lib.ERR_ABI_MISMATCH


def test_docs_tables_are_the_library_table():
    how = ("stale: regenerate with `PYTHONPATH=python FLEXJOINT_LIBRARY=<build>/libflexjoint.so "
           "python scripts/update_key_tables.py`")
    for path, begin, end, full in ((ROOT / "README.md", keys.README_BEGIN, keys.README_END, False),
                                   (ROOT / "docs" / "keys.md", keys.DOCS_BEGIN, keys.DOCS_END, True)):
        text = path.read_text(encoding="utf-8")
        assert text.count(begin) == 1 and text.count(end) == 1, f"{path.name}: the key table's markers are missing"
        assert keys.replace_between(text, begin, end, keys.markdown(full=full)) == text, f"{path.name}: key table {how}"
    table = keys.markdown(full=True)
    for key in _lib.KEYS:
        assert f"`{key.path}`" in table


def test_flexjoint_keys_command():
    r = subprocess.run([sys.executable, "-m", "flexjoint", "keys"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "controller.aof.bandwidth" in r.stdout and "rad/s" in r.stdout
    r = subprocess.run([sys.executable, "-m", "flexjoint", "keys", "--markdown", "--all"], capture_output=True,
                       text=True)
    assert r.returncode == 0 and r.stdout == keys.markdown(full=True)
    r = subprocess.run([sys.executable, "-m", "flexjoint", "keys", "--bogus"], capture_output=True, text=True)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1


def test_statuses_kinds_flags_are_the_library_lists():
    n = ctypes.c_size_t()
    assert _lib.fj_status_count(ctypes.byref(n)) == _lib.OK
    codes = []
    for i in range(n.value):
        code = ctypes.c_int32()
        assert _lib.fj_status_at(i, ctypes.byref(code)) == _lib.OK
        codes.append(code.value)
    assert sorted(codes) == sorted(_lib.STATUS_NAMES)
    for code in codes:
        name = _lib.fj_status_name(code).decode()
        assert _lib.STATUS_NAMES[code] == name
        assert getattr(_lib, ("ERR_" if code < 0 else "") + name.upper()) == code
    assert _lib.ERR_UNKNOWN_KEY == -14 and _lib.ERR_BAD_HANDLE == -15 and _lib.MEASUREMENT_REJECTED == 3
    assert list(_lib.CONTROLLER_KINDS) == ["open-loop", "backstepping", "dsc", "adsc", "lqg", "aof", "dob"]
    assert list(_lib.CONTROLLER_KINDS.values()) == list(range(7))
    assert SCHEMA["controller"]["kind"][1] == "str:" + ",".join(_lib.CONTROLLER_KINDS)
    assert SCHEMA["disturbance"]["kind"][1] == "str:" + ",".join(_lib.DISTURBANCE_KINDS)
    assert _lib.FLAGS == {"saturated": 1, "projection": 2, "rejected": 4, "reacquired": 8, "frozen": 16,
                          "restarted": 32, "reduced_bandwidth": 64}
    assert _lib.FLAG_REJECTED == 4 and _lib.FLAG_REDUCED_BANDWIDTH == 64


def test_output_tables_drive_the_run_arrays():
    run = flexjoint.simulate({"simulation": {"duration": 0.01}})
    for o in _lib.SIM_OUTPUTS:
        a = run[o.name]
        assert a.dtype == ("int32" if o.is_int else "float64")
        assert a.shape == ((11, o.cols) if o.cols > 1 else (11,))
    assert flexjoint.config.ROW_BYTES == sum(run[o.name][0:1].nbytes for o in _lib.SIM_OUTPUTS)
    assert flexjoint.controller.REPLAY_FIELDS == tuple(o.name for o in _lib.CTRL_OUTPUTS)


@pytest.mark.parametrize("which", range(9))
def test_python_structs_have_the_library_sizes(which):
    structs = {_lib.STRUCT_SAMPLE: _lib.Sample, _lib.STRUCT_RUN_BUFFERS: _lib.RunBuffers,
               _lib.STRUCT_CTRL_INPUT: _lib.CtrlInput, _lib.STRUCT_CTRL_OUTPUT: _lib.CtrlOutput,
               _lib.STRUCT_CTRL_RUN_BUFFERS: _lib.CtrlRunBuffers, _lib.STRUCT_KEY_INFO: _lib._KeyInfo,
               _lib.STRUCT_OUTPUT_INFO: _lib._OutputInfo, _lib.STRUCT_TRAJ_SPEC: _lib.TrajSpec}
    if which == _lib.STRUCT_CONFIG:
        assert len(_lib.ConfigStruct().buffer) == _lib.struct_size(which)
    else:
        assert ctypes.sizeof(structs[which]) == _lib.struct_size(which)
    assert _lib.struct_size(which, 0) <= _lib.struct_size(which)
