"""Set-up steps of corpus cases (``#! setup: NAME ARG ...`` in a case file): each builds, in the
case's fresh directory `tmp`, the state the command then meets (a sweep folder, damaged or not; a
FIFO; a package copy with its library beside it). Names are the functions of SETUPS."""
from __future__ import annotations

import ctypes.util
import json
import os
import shutil
import sys
from pathlib import Path

TINY_SPEC = {"base": "recommended", "set": {"simulation.duration": 0.3},
             "grid": {"plant.K": [30.0, 50.0]}, "random": {"n": 2, "seed": 3, "plant.Mgl": {"uniform": [4.0, 6.0]}},
             "metrics": {"max_abs_error": {"after": 0.1}, "max_abs_u": {}},
             "options": {"chunk_rows": 1, "batch_size": 1}}
STRING_SPEC = {"base": "recommended", "set": {"simulation.duration": 0.3},
               "grid": {"controller.kind": ["dsc", "adsc"], "plant.K": [30.0, 50.0]},
               "metrics": {"max_abs_error": {"after": 0.1}}}
STRING_LINE_SPEC = {"base": "recommended", "set": {"simulation.duration": 0.3},
                    "grid": {"controller.kind": ["dsc", "adsc", "lqg"]}, "metrics": {"max_abs_error": {"after": 0.1}}}
STRING_RANDOM_SPEC = {"base": "recommended", "set": {"simulation.duration": 0.3},
                      "grid": {"plant.K": [30.0, 50.0]},
                      "random": {"n": 3, "seed": 1, "controller.kind": {"choice": ["dsc", "adsc"]}},
                      "metrics": {"max_abs_error": {"after": 0.1}}}
SLOW_SPEC = {"base": "recommended", "set": {"simulation.duration": 20.0}, "grid": {"plant.K": [30.0, 50.0]},
             "random": {"n": 200, "seed": 5, "plant.Mgl": {"uniform": [4.0, 6.0]}},
             "metrics": {"max_abs_error": {"after": 1.0}}, "options": {"chunk_rows": 2, "batch_size": 1}}
SPECS = {"tiny": TINY_SPEC, "slow": SLOW_SPEC, "string": STRING_SPEC, "string_line": STRING_LINE_SPEC,
         "string_random": STRING_RANDOM_SPEC}
_BUILT: dict[str, Path] = {}
_CACHE = Path(os.environ.get("TMPDIR", "/tmp")) / f"flexjoint-corpus-{os.getpid()}"


def _built(name: str, unfinished: bool = False) -> Path:
    """A finished (or, unfinished: chunks only, as after a kill) sweep of SPECS[name], built once per session."""
    key = name + ("-unfinished" if unfinished else "")
    if key not in _BUILT:
        import flexjoint
        out = _CACHE / key
        if out.exists():
            shutil.rmtree(out)
        flexjoint.sweep(SPECS[name], out, workers=1, quiet=True)
        if unfinished:   # results.parquet split back into one chunk per row, the last two runs missing
            import pyarrow.parquet as pq
            table = pq.read_table(out / "results.parquet")
            (out / "results.parquet").unlink()
            for i in range(table.num_rows - 2):
                pq.write_table(table.slice(i, 1), out / "chunks" / f"part-{i:06d}.parquet")
        _BUILT[key] = out
    return _BUILT[key]


def spec_file(tmp: Path, name: str, file: str = "spec.toml") -> None:
    """SPECS[name] as a TOML file."""
    (tmp / file).write_text(_toml(SPECS[name]))


def _toml(d: dict, prefix: str = "") -> str:
    def val(v):
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, dict):
            return "{ " + ", ".join(f"{json.dumps(k)} = {val(x)}" for k, x in v.items()) + " }"
        if isinstance(v, list):
            return "[" + ", ".join(val(x) for x in v) + "]"
        return repr(v)
    lines = [f"{json.dumps(k) if '.' in k else k} = {val(v)}" for k, v in d.items() if not isinstance(v, dict)]
    for k, v in d.items():
        if isinstance(v, dict):
            lines.append(f"[{k}]")
            lines += [f"{json.dumps(kk)} = {val(vv)}" for kk, vv in v.items()]
    return "\n".join(lines) + "\n"


def sweep_dir(tmp: Path, name: str, dest: str = "out", state: str = "finished") -> None:
    """A copy of a sweep folder of SPECS[name] at tmp/dest, and the spec at tmp/spec.toml."""
    shutil.copytree(_built(name, state == "unfinished"), tmp / dest)
    spec_file(tmp, name)


def damage(tmp: Path, how: str, dest: str = "out") -> None:
    """Damage the sweep folder tmp/dest."""
    d = tmp / dest
    chunks = sorted((d / "chunks").glob("part-*.parquet"))
    if how == "meta_list":
        (d / "sweep.json").write_text("[]")
    elif how == "meta_string":
        (d / "sweep.json").write_text('"abc"')
    elif how == "meta_garbage":
        (d / "sweep.json").write_bytes(b"\x00\xff{not json")
    elif how == "meta_no_metrics":
        meta = json.loads((d / "sweep.json").read_text())
        del meta["metrics"]
        (d / "sweep.json").write_text(json.dumps(meta))
    elif how == "meta_unknown_grid":
        meta = json.loads((d / "sweep.json").read_text())
        meta["grid"] = ["plant.nonsense"] + meta["grid"]
        (d / "sweep.json").write_text(json.dumps(meta))
    elif how == "meta_bad_types":
        meta = json.loads((d / "sweep.json").read_text())
        meta.update(grid="plant.K", metrics=["max_abs_error"], n_samples="two")
        (d / "sweep.json").write_text(json.dumps(meta))
    elif how == "results_garbage":
        (d / "results.parquet").write_bytes(b"PAR1 this is not a parquet file")
    elif how == "results_zero_rows":
        import pyarrow.parquet as pq
        t = pq.read_table(d / "results.parquet")
        pq.write_table(t.slice(0, 0), d / "results.parquet")
    elif how == "results_no_metric_column":
        import pyarrow.parquet as pq
        t = pq.read_table(d / "results.parquet")
        pq.write_table(t.drop_columns(["max_abs_error"]), d / "results.parquet")
    elif how == "chunk_garbage":
        chunks[0].write_bytes(b"garbage")
    elif how == "chunk_named_abc":
        shutil.copy(chunks[0], d / "chunks" / "part-abc.parquet")
    elif how == "chunk_other_schema":
        import pyarrow as pa
        import pyarrow.parquet as pq
        pq.write_table(pa.table({"run": [0], "something": ["else"]}), d / "chunks" / "part-999999.parquet")
    elif how == "chunk_run_out_of_range":
        import pyarrow.parquet as pq
        t = pq.read_table(chunks[0]).to_pylist()
        t[0]["run"] = 10 ** 6
        import pyarrow as pa
        pq.write_table(pa.Table.from_pylist(t, schema=pq.read_schema(chunks[0])), d / "chunks" / "part-999998.parquet")
    elif how == "chunks_is_a_file":
        shutil.rmtree(d / "chunks")
        (d / "chunks").write_text("not a folder")
    else:
        raise ValueError(how)


def fifo(tmp: Path, name: str) -> None:
    """A FIFO that no program writes to."""
    os.mkfifo(tmp / name)


def text_file(tmp: Path, name: str, text: str = "this is not a library\n") -> None:
    (tmp / name).write_text(text)


def directory(tmp: Path, name: str) -> None:
    (tmp / name).mkdir()


def ident_log(tmp: Path, name: str, kind: str = "good") -> None:
    """A small identification log (CSV t,u,q1,q2) of a made-up signal: good (varied), uneven (jittered
    time base), constant (no torque excitation), nan (mostly drop-outs)."""
    import numpy as np
    n = 2000
    t = np.arange(n) * 1e-3
    u = np.sin(2 * np.pi * 1.3 * t) + 0.5 * np.sin(2 * np.pi * 3.1 * t)
    q1, q2 = 0.1 * np.sin(2 * np.pi * 1.3 * t - 0.3), 0.12 * np.sin(2 * np.pi * 1.3 * t - 0.2)
    if kind == "uneven":
        t = t + 3e-4 * np.sin(np.arange(n))
    elif kind == "constant":
        u = np.full(n, 0.2)
    elif kind == "nan":
        q1[: n * 3 // 4] = np.nan
    rows = "\n".join(",".join(f"{v:.9g}" for v in r) for r in zip(t, u, q1, q2))
    (tmp / name).write_text("t,u,q1,q2\n" + rows + "\n")


def package_with_library(tmp: Path) -> None:
    """A copy of the package at tmp/pkg/flexjoint with the library beside it, as `pip install .` lays it out: an
    unusable FLEXJOINT_LIBRARY must not fall back to it silently."""
    import flexjoint
    from flexjoint import _lib
    src = Path(flexjoint.__file__).resolve().parent
    dst = tmp / "pkg" / "flexjoint"
    shutil.copytree(src, dst, ignore=shutil.ignore_patterns("*.so*", "__pycache__"))
    shutil.copy(_lib.LIBRARY_PATH, dst / f"libflexjoint.so.{_lib.ABI_VERSION}")


def fake_library(tmp: Path, name: str, abi: str) -> None:
    """A shared library that exports fj_abi_version (returning `abi`, or "current": the package's) and nothing
    else of the C API: another ABI's build, or a stub."""
    import subprocess
    from flexjoint import _lib
    value = _lib.ABI_VERSION if abi == "current" else int(abi)
    src = tmp / f"{name}.c"
    src.write_text(f"int fj_abi_version(void) {{ return {value}; }}\n")
    subprocess.run(["cc", "-shared", "-fPIC", "-o", str(tmp / name), str(src)], check=True)


SETUPS = {f.__name__: f for f in (spec_file, sweep_dir, damage, fifo, text_file, directory, package_with_library, ident_log,
                                  fake_library)}


def system_library(name: str) -> str:
    """The path of a system shared library (libz, libm, ...), for FLEXJOINT_LIBRARY cases."""
    soname = ctypes.util.find_library(name)
    for d in ("/lib/x86_64-linux-gnu", "/usr/lib/x86_64-linux-gnu", "/lib64", "/usr/lib64", "/lib", "/usr/lib"):
        for cand in ([soname] if soname else []) + [f"lib{name}.so"]:
            p = Path(d) / cand
            if p.exists():
                return str(p.resolve())
    return f"/nonexistent/lib{name}.so"


def fmu_binary() -> str:
    from flexjoint.integrations import fmi
    return str(fmi.binary_path())


def cleanup() -> None:
    shutil.rmtree(_CACHE, ignore_errors=True)
    _BUILT.clear()


if __name__ == "__main__":  # pragma: no cover - build the cached folders by hand
    for n in SPECS:
        print(_built(n))
    sys.exit(0)
