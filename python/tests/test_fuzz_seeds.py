"""The fuzzers' seed corpora (fuzz/seeds/) are what fuzz/make_seeds.py writes for this library: the C API
fuzzer lays its input over an fj_config, and libFuzzer keeps inputs no longer than its longest seed
unless told, so seeds of an older, smaller fj_config would leave the newer members (and the tail the
harness reads after the struct) unfuzzed. Regenerate with `PYTHONPATH=python python fuzz/make_seeds.py`."""
import importlib.util
from pathlib import Path

from flexjoint import _lib

ROOT = Path(__file__).resolve().parents[2]


def test_seeds_are_fresh(tmp_path):
    spec = importlib.util.spec_from_file_location("make_seeds", ROOT / "fuzz" / "make_seeds.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mod.main(tmp_path)
    written = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*") if p.is_file())
    assert len(written) >= 14
    stale = [str(p) for p in written if (ROOT / "fuzz" / "seeds" / p).read_bytes() != (tmp_path / p).read_bytes()]
    assert not stale, f"fuzz/seeds: stale (run fuzz/make_seeds.py): {stale}"
    # a full seed covers the whole struct after its header, and the harness's tail
    full = (ROOT / "fuzz" / "seeds" / "c_api" / "hardware_aof.bin").stat().st_size
    assert full > _lib.struct_size(_lib.STRUCT_CONFIG) - 8 + 64
