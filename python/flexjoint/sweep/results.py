"""A sweep's output directory.

    DIR/sweep.json            what the sweep is (spec, fingerprint, columns, runs), written first
    DIR/chunks/part-*.parquet rows as runs finish (each file written to a temporary name, then renamed)
    DIR/results.parquet       every row sorted by run (written when the sweep completes; the chunks go)
    DIR/trajectories/run-NNNNNNN.npz   with keep_trajectories

After an interrupt the chunks hold every finished run; ``resume`` reads them
(and results.parquet) and runs only the rest. Rows are deduplicated by run.
"""
from __future__ import annotations

import json
import math
import os
import re
import shutil
import time
from pathlib import Path

import numpy as np

from ..config import ConfigError
from .spec import SweepSpec

STATUS_COLUMNS = ("status", "diverged_at", "wall_time", "message")
FOLDER_PARTS = ("sweep.json", "chunks", "results.parquet")   # what a sweep folder holds (trajectories/ optional)
_CHUNK_RE = re.compile(r"^part-(\d{6,})\.parquet$")


def _pa():
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise ConfigError("sweep results need pyarrow: pip install 'flexjoint[sweep]'") from None
    return pa, pq


def _key_type(pa, kind, values):
    if kind == "int":
        return pa.int64()
    if isinstance(kind, str) and kind.startswith("str:"):
        return pa.string()
    if values and all(isinstance(v, str) for v in values):
        return pa.string()
    return pa.float64()


def schema(spec: SweepSpec):
    pa, _ = _pa()
    fields = [pa.field("run", pa.int64())]
    for k, vals in spec.grid + spec.zipped:
        fields.append(pa.field(k.text, _key_type(pa, k.kind, vals)))
    for d in spec.random:
        if d.kind == "integers":   # uint64 when the range is beyond int64 (plant.noise_seed over 0 .. 2^64 - 1)
            t = pa.uint64() if d.params[1] > 2 ** 63 - 1 else pa.int64()
        else:
            t = _key_type(pa, d.key.kind, list(d.params) if d.kind == "choice" else [])
        fields.append(pa.field(d.key.text, t))
    for m in spec.metrics:
        fields.append(pa.field(m.column, pa.float64()))
    fields += [pa.field("status", pa.string()), pa.field("diverged_at", pa.float64()),
               pa.field("wall_time", pa.float64()), pa.field("message", pa.string())]
    return pa.schema(fields)


def rows_to_table(spec: SweepSpec, rows: list[dict]):
    pa, _ = _pa()
    sch = schema(spec)
    cols = {}
    for f in sch:
        vals = [r.get(f.name) for r in rows]
        if pa.types.is_floating(f.type):
            vals = [math.nan if v is None else float(v) for v in vals]
        cols[f.name] = pa.array(vals, type=f.type)
    return pa.table(cols, schema=sch)


class ResultDir:
    def __init__(self, path: str | Path, spec: SweepSpec):
        self.path = Path(path)
        self.spec = spec
        self.chunks = self.path / "chunks"
        self.traj = self.path / "trajectories"
        self._seq = 0

    # -- set-up ------------------------------------------------------------------------------
    def prepare(self, resume: bool, overwrite: bool) -> set[int]:
        """Create or check DIR; the runs already done (resume) or an empty set. Every check (a damaged
        sweep.json, chunk or results file, a foreign file in chunks/) is made before anything is changed,
        and `created` records what this call made, so that `discard` can remove it again."""
        meta_path = self.path / "sweep.json"
        self.created = []
        if self.path.exists() and not self.path.is_dir():
            raise ConfigError(f"--out {self.path}: exists and is not a directory")
        if meta_path.exists() or meta_path.is_symlink():
            meta = None
            try:
                meta = json.loads(meta_path.read_text())
            except (OSError, ValueError) as exc:
                if not overwrite:
                    raise ConfigError(f"--out {self.path}: unreadable sweep.json ({' '.join(str(exc).split())}); "
                                      "--overwrite replaces the sweep") from None
            if not isinstance(meta, dict) and not overwrite:
                raise ConfigError(f"--out {self.path}: unreadable sweep.json (expected a JSON object, got "
                                  f"{type(meta).__name__}); --overwrite replaces the sweep")
            if overwrite:
                self.clear()
            elif not resume:
                raise ConfigError(f"--out {self.path}: already holds a sweep (use --resume to continue it, "
                                  f"--overwrite to replace it)")
            elif meta.get("fingerprint") != self.spec.fingerprint():
                raise ConfigError(f"--resume: {self.path} holds a different sweep (fingerprint "
                                  f"{meta.get('fingerprint')} vs {self.spec.fingerprint()}); use another "
                                  f"--out or --overwrite")
            else:
                done = self._check_files()
        elif self.path.is_dir() and any(self.path.iterdir()) and not overwrite:
            raise ConfigError(f"--out {self.path}: not empty and holds no sweep (choose an empty or new directory)")
        elif self.path.is_dir() and any(self.path.iterdir()):
            raise ConfigError(f"--out {self.path}: not empty and holds no sweep; --overwrite replaces a sweep, "
                              "not other files (choose an empty or new directory)")
        if not self.path.exists():
            self.path.mkdir(parents=True)
            self.created.append(self.path)
        if not self.chunks.exists():
            self.chunks.mkdir()
            self.created.append(self.chunks)
        if not meta_path.exists():
            meta = {"fingerprint": self.spec.fingerprint(), "n_runs": self.spec.n_runs,
                    "keys": self.spec.keys, "grid": [k.text for k, _ in self.spec.grid],
                    "zip": [k.text for k, _ in self.spec.zipped],
                    "random": [d.key.text for d in self.spec.random], "n_samples": self.spec.n_samples,
                    "metrics": {m.column: {"metric": m.metric, **m.args} for m in self.spec.metrics},
                    "spec": self.spec.source, "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
            tmp = meta_path.with_suffix(".json.tmp")
            tmp.write_text(json.dumps(meta, indent=2, default=str))
            os.replace(tmp, meta_path)
            self.created.append(meta_path)
            done = set()
        existing = self._chunk_files()
        self._seq = 1 + max((int(_CHUNK_RE.match(p.name).group(1)) for p in existing), default=-1)
        self.wrote = 0
        return done if resume else set()

    def discard(self) -> None:
        """Remove what prepare() created when no run was written since (a sweep that failed or was
        interrupted before its first chunk): the same command can then run again."""
        if getattr(self, "wrote", 0) or not getattr(self, "created", None):
            return
        for p in reversed(self.created):
            try:
                if p.is_dir():
                    for tmp in p.glob("*.tmp"):
                        tmp.unlink()
                    p.rmdir()
                else:
                    p.unlink()
            except OSError:
                pass
        self.created = []

    def _chunk_files(self) -> list[Path]:
        if not self.chunks.is_dir():
            return []
        return sorted(p for p in self.chunks.iterdir() if _CHUNK_RE.match(p.name))

    def _check_files(self) -> set[int]:
        """For --resume: every file of the folder readable and of this sweep; the runs it holds."""
        _, pq = _pa()
        if self.chunks.exists() and not self.chunks.is_dir():
            raise ConfigError(f"--out {self.path}: chunks: exists and is not a directory; --overwrite replaces "
                              "the sweep")
        if self.chunks.is_dir():
            for p in sorted(self.chunks.iterdir()):
                if not _CHUNK_RE.match(p.name) and not p.name.endswith(".tmp"):
                    raise ConfigError(f"--out {self.path}: chunks/{p.name}: not a chunk this sweep wrote "
                                      "(remove it, or --overwrite)")
        expect = schema(self.spec)
        done: set[int] = set()
        for p in self._files():
            where = f"--out {self.path}: {p.relative_to(self.path)}"
            try:
                sch = pq.read_schema(p)
                runs = pq.read_table(p, columns=["run"]).column("run").to_pylist() if "run" in sch.names else None
            except Exception as exc:  # noqa: BLE001 - pyarrow raises several kinds for a damaged file
                raise ConfigError(f"{where}: not a readable Parquet file ({_one_line(exc)}); delete it (its runs "
                                  "are run again) or --overwrite") from None
            if sch.names != expect.names:
                raise ConfigError(f"{where}: not a chunk of this sweep (columns {sch.names[:6]}"
                                  f"{'...' if len(sch.names) > 6 else ''}, expected {expect.names[:6]}...); delete "
                                  "it or --overwrite")
            bad = [r for r in runs if not (isinstance(r, int) and 0 <= r < self.spec.n_runs)]
            if bad:
                raise ConfigError(f"{where}: run {bad[0]} out of range 0 .. {self.spec.n_runs - 1}; delete it "
                                  "or --overwrite")
            done.update(runs)
        return done

    def clear(self) -> None:
        for name in ("results.parquet", "sweep.json"):
            (self.path / name).unlink(missing_ok=True)
        for d in (self.chunks, self.traj):
            if d.is_dir():
                shutil.rmtree(d)

    def done_runs(self) -> set[int]:
        return self._check_files()

    def _files(self) -> list[Path]:
        final = self.path / "results.parquet"
        return ([final] if final.exists() else []) + self._chunk_files()

    # -- writing -------------------------------------------------------------------------------
    def write_chunk(self, rows: list[dict]) -> None:
        if not rows:
            return
        _, pq = _pa()
        name = self.chunks / f"part-{self._seq:06d}.parquet"
        self._seq += 1
        tmp = name.with_suffix(".tmp")
        try:
            pq.write_table(rows_to_table(self.spec, rows), tmp)
            os.replace(tmp, name)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        self.wrote = getattr(self, "wrote", 0) + len(rows)

    def write_trajectory(self, run: int, traj: dict, values: dict) -> None:
        self.traj.mkdir(exist_ok=True)
        name = self.traj / f"run-{run:07d}.npz"
        tmp = self.traj / f"run-{run:07d}.tmp.npz"
        try:
            np.savez(tmp, values=json.dumps(values, default=str), **traj)
            os.replace(tmp, name)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise

    def finalize(self):
        """Merge everything into results.parquet (sorted by run, one row per run); the table."""
        pa, pq = _pa()
        tables = [pq.read_table(p) for p in self._files()]
        sch = schema(self.spec)
        table = pa.concat_tables([t.select(sch.names).cast(sch) for t in tables]) if tables else \
            rows_to_table(self.spec, [])
        runs = table.column("run").to_numpy()
        order = np.argsort(runs, kind="stable")
        keep = order[np.concatenate([[True], np.diff(runs[order]) != 0])] if len(order) else order
        table = table.take(pa.array(keep))
        final = self.path / "results.parquet"
        tmp = self.path / "results.parquet.tmp"
        try:
            pq.write_table(table, tmp)
            os.replace(tmp, final)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        for p in self._chunk_files():
            p.unlink()
        return table


def _one_line(exc) -> str:
    return " ".join(str(exc).split())[:200]


def read_results(path: str | Path):
    """The table of a sweep directory: results.parquet, plus chunks of an unfinished sweep (one row per run).
    A file that is not readable Parquet, or a folder without results, is a ConfigError naming it."""
    pa, pq = _pa()
    path = Path(path)
    chunks = sorted(p for p in (path / "chunks").iterdir() if _CHUNK_RE.match(p.name)) \
        if (path / "chunks").is_dir() else []
    files = ([path / "results.parquet"] if (path / "results.parquet").exists() else []) + chunks
    if not files:
        raise ConfigError(f"{path}: no sweep results (results.parquet or chunks/) found")
    tables = []
    for p in files:
        try:
            tables.append(pq.read_table(p))
        except Exception as exc:  # noqa: BLE001 - pyarrow raises several kinds for a damaged file
            raise ConfigError(f"{p}: not a readable Parquet file ({_one_line(exc)})") from None
    try:
        table = pa.concat_tables(tables, promote_options="default") if len(tables) > 1 else tables[0]
    except Exception as exc:  # noqa: BLE001 - chunks of different sweeps
        raise ConfigError(f"{path}: its results files do not belong together ({_one_line(exc)})") from None
    if "run" not in table.column_names:
        raise ConfigError(f"{path}: its results have no column 'run' (not a sweep's results)")
    runs = table.column("run").to_numpy()
    order = np.argsort(runs, kind="stable")
    keep = order[np.concatenate([[True], np.diff(runs[order]) != 0])] if len(order) else order
    return table.take(pa.array(keep))


def read_meta(path: str | Path) -> dict:
    """DIR/sweep.json as a dict; ConfigError (naming the file) when it is missing, unreadable or not an object."""
    p = Path(path) / "sweep.json"
    try:
        meta = json.loads(p.read_text())
    except FileNotFoundError:
        raise ConfigError(f"{path}: not a sweep directory (no sweep.json)") from None
    except NotADirectoryError:
        raise ConfigError(f"{path}: not a sweep directory (not a directory)") from None
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{p}: unreadable sweep.json ({_one_line(exc)})") from None
    if not isinstance(meta, dict):
        raise ConfigError(f"{p}: unreadable sweep.json (expected a JSON object, got {type(meta).__name__})")
    return meta
