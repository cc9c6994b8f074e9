"""The C presets (fj_config_preset, presets.def) are the shipped configuration files: the checked-in
presets.def is what scripts/update_presets.py writes from them now, every shipped file has a preset,
the fj_config of each preset equals, key by key and byte by byte, the one the Python package builds
from the file, and a closed-loop run from the C preset is the run of flexjoint.simulate bit for bit."""
import ctypes
import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

import flexjoint
from flexjoint import _lib, config

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "update_presets.py"
HOW = ("stale: regenerate with `PYTHONPATH=python FLEXJOINT_LIBRARY=<build>/libflexjoint.so "
       "python scripts/update_presets.py`, rebuild")


def _script():
    spec = importlib.util.spec_from_file_location("flexjoint_update_presets", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _c_get(c: _lib.ConfigStruct, key: _lib.Key):
    """A key's value read by the C library's getters (fj_config_get_*), not by Python's offsets."""
    p, size = key.path.encode(), _lib.CONFIG_SIZE
    if key.type == _lib.KEY_CHANGES:
        return c[key.path]
    if key.type in (_lib.KEY_DOUBLE, _lib.KEY_OPTIONAL) and key.count == 1:
        v = ctypes.c_double()
        assert _lib.fj_config_get_double(c.buffer, size, p, ctypes.byref(v)) == _lib.OK, key.path
        return v.value
    if key.type in (_lib.KEY_DOUBLE, _lib.KEY_LIST, _lib.KEY_PAIRS, _lib.KEY_RANGES):
        buf, n = (ctypes.c_double * 64)(), ctypes.c_size_t()
        assert _lib.fj_config_get_doubles(c.buffer, size, p, buf, 64, ctypes.byref(n)) == _lib.OK, key.path
        return list(buf[:n.value])
    if key.type == _lib.KEY_ENUM:
        s = ctypes.c_char_p()
        assert _lib.fj_config_get_string(c.buffer, size, p, ctypes.byref(s)) == _lib.OK, key.path
        return s.value.decode()
    if key.type == _lib.KEY_UINT64:
        v = ctypes.c_uint64()
        assert _lib.fj_config_get_uint64(c.buffer, size, p, ctypes.byref(v)) == _lib.OK, key.path
        return v.value
    v = ctypes.c_int64()
    assert _lib.fj_config_get_int(c.buffer, size, p, ctypes.byref(v)) == _lib.OK, key.path
    return v.value


def _bits(v):
    """Exact comparison, NaN equal to NaN: the bit patterns of the doubles."""
    if isinstance(v, (list, tuple)):
        return [_bits(x) for x in v]
    if isinstance(v, float):
        return np.float64(v).view(np.uint64).item()
    return v


def _python_struct(name: str) -> _lib.ConfigStruct:
    if name == "default":
        return config.to_c_struct(config.resolve(None))
    return config.to_c_struct(config.resolve(config.load_toml(name)))


def test_presets_def_is_fresh():
    text = (ROOT / "cpp" / "include" / "flexjoint" / "presets.def").read_text(encoding="utf-8")
    assert _script().render() == text, f"cpp/include/flexjoint/presets.def: {HOW}"


def test_every_shipped_configuration_is_a_preset():
    assert set(_lib.PRESETS) == {"default", *config.shipped_names()}
    assert sorted(_lib.PRESETS.values()) == list(range(len(_lib.PRESETS)))
    assert _lib.PRESETS["default"] == 0 and _lib.PRESETS["hardware"] == 1
    for name, value in _lib.PRESETS.items():
        found = ctypes.c_int32()
        assert _lib.fj_preset_find(name.encode(), ctypes.byref(found)) == _lib.OK and found.value == value
    assert "aof" in _lib.PRESET_DOCS["hardware"] and "simulation.duration" in _lib.PRESET_DOCS["hardware"]
    assert _lib.fj_preset_find(b"paper", ctypes.byref(ctypes.c_int32())) == _lib.ERR_BAD_KIND


@pytest.mark.parametrize("name", sorted(_lib.PRESETS))
def test_c_preset_is_the_python_configuration_key_by_key(name):
    c, py = _lib.preset_struct(name), _python_struct(name)
    checked = 0
    for key in _lib.KEYS:
        if key.offset is None:
            continue
        assert _bits(_c_get(c, key)) == _bits(_c_get(py, key)), f"{name}: {key.path}"
        checked += 1
    assert checked == sum(1 for k in _lib.KEYS if k.offset is not None)
    assert c.raw() == py.raw(), f"{name}: the bytes differ (padding or a member outside the key table)"
    if name != "default":
        assert c.raw() != _lib.ConfigStruct().raw()
    # the conversion back to the package's terms (Config.preset) is Config.load of the file
    assert config.Config.preset(name).data == (config.Config(None) if name == "default" else
                                               config.Config.load(name)).data


def test_hardware_preset_is_the_hardware_controller():
    c = _lib.preset_struct("hardware")
    assert c["controller.kind"] == "aof" and c["controller.torque_limit"] == 20.0
    assert c["controller.aof.observer_bandwidth"] == 16.5 and c["controller.aof.dead_zone"] == 0.00175
    assert c["controller.parameter_ranges"][2] == [26.0, 54.0]
    # parameter_ranges stays the ranges in the struct; the library maps them to the theta box (fj_theta_box)
    assert all(math.isinf(x) for pair in c["controller.theta_bounds"] for x in pair)


def test_bad_preset_is_refused_and_nothing_written():
    c = _lib.ConfigStruct()
    before = c.raw()
    for bad in (-1, len(_lib.PRESETS), 2 ** 31 - 1):
        assert _lib.fj_config_preset(c.buffer, _lib.CONFIG_SIZE, bad) == _lib.ERR_BAD_KIND
        assert c.raw() == before
    assert _lib.fj_config_preset(c.buffer, _lib.CONFIG_SIZE + 8, 1) == _lib.ERR_ABI_MISMATCH
    assert c.raw() == before
    with pytest.raises(flexjoint.FlexjointError, match="no preset 'paper'"):
        config.Config.preset("paper")


@pytest.mark.parametrize("name", sorted(n for n in _lib.PRESETS if n != "default"))
def test_closed_loop_from_the_c_preset_is_simulate_of_the_toml(name):
    duration = 1.0
    ref = flexjoint.simulate(config.Config.load(name, [f"simulation.duration={duration}"]))
    n = ref["t"].size
    c = _lib.preset_struct(name)  # the C preset's struct, into an fj_sim (fj_sim_configure) and run
    with flexjoint.Simulation(config.Config.load(name, [f"simulation.duration={duration}"])) as sim:
        _lib.check(_lib.fj_sim_configure(sim.handle, c.buffer, _lib.CONFIG_SIZE), sim.handle, "configure")
        run = sim.run(n)
    for field in flexjoint.api.RUN_FIELDS:
        a, b = np.asarray(run[field]), np.asarray(ref[field])
        assert a.shape == b.shape, field
        assert a.tobytes() == b.tobytes(), f"{name}: {field} differs"
    assert np.all(np.isfinite(run["u"])) and run["n_valid"] == n
