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
import shutil
import time
from pathlib import Path

import numpy as np

from ..config import ConfigError
from .spec import SweepSpec

STATUS_COLUMNS = ("status", "diverged_at", "wall_time", "message")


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
        t = pa.int64() if d.kind == "integers" else _key_type(pa, d.key.kind, list(d.params) if d.kind == "choice"
                                                                else [])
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
        """Create or check DIR; the runs already done (resume) or an empty set."""
        meta_path = self.path / "sweep.json"
        if self.path.exists() and not self.path.is_dir():
            raise ConfigError(f"--out {self.path}: exists and is not a directory")
        if meta_path.exists():
            try:
                meta = json.loads(meta_path.read_text())
            except (OSError, ValueError) as exc:
                raise ConfigError(f"--out {self.path}: unreadable sweep.json ({exc})") from None
            if overwrite:
                self.clear()
            elif not resume:
                raise ConfigError(f"--out {self.path}: already holds a sweep (use --resume to continue it, "
                                  f"--overwrite to replace it)")
            elif meta.get("fingerprint") != self.spec.fingerprint():
                raise ConfigError(f"--resume: {self.path} holds a different sweep (fingerprint "
                                  f"{meta.get('fingerprint')} vs {self.spec.fingerprint()}); use another "
                                  f"--out or --overwrite")
        elif self.path.is_dir() and any(self.path.iterdir()) and not overwrite:
            raise ConfigError(f"--out {self.path}: not empty and holds no sweep (choose an empty or new directory)")
        self.path.mkdir(parents=True, exist_ok=True)
        self.chunks.mkdir(exist_ok=True)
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
        existing = sorted(self.chunks.glob("part-*.parquet"))
        self._seq = 1 + max((int(p.stem.split("-")[1]) for p in existing), default=-1)
        return self.done_runs() if resume else set()

    def clear(self) -> None:
        for name in ("results.parquet", "sweep.json"):
            (self.path / name).unlink(missing_ok=True)
        for d in (self.chunks, self.traj):
            if d.is_dir():
                shutil.rmtree(d)

    def done_runs(self) -> set[int]:
        _, pq = _pa()
        done: set[int] = set()
        for p in self._files():
            done.update(pq.read_table(p, columns=["run"]).column("run").to_pylist())
        return done

    def _files(self) -> list[Path]:
        files = sorted(self.chunks.glob("part-*.parquet")) if self.chunks.is_dir() else []
        final = self.path / "results.parquet"
        return ([final] if final.exists() else []) + files

    # -- writing -------------------------------------------------------------------------------
    def write_chunk(self, rows: list[dict]) -> None:
        if not rows:
            return
        _, pq = _pa()
        name = self.chunks / f"part-{self._seq:06d}.parquet"
        self._seq += 1
        tmp = name.with_suffix(".tmp")
        pq.write_table(rows_to_table(self.spec, rows), tmp)
        os.replace(tmp, name)

    def write_trajectory(self, run: int, traj: dict, values: dict) -> None:
        self.traj.mkdir(exist_ok=True)
        name = self.traj / f"run-{run:07d}.npz"
        tmp = self.traj / f"run-{run:07d}.tmp.npz"
        np.savez(tmp, values=json.dumps(values, default=str), **traj)
        os.replace(tmp, name)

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
        pq.write_table(table, tmp)
        os.replace(tmp, final)
        for p in sorted(self.chunks.glob("part-*.parquet")):
            p.unlink()
        return table


def read_results(path: str | Path):
    """The table of a sweep directory: results.parquet, plus chunks of an unfinished sweep (one row per run)."""
    pa, pq = _pa()
    path = Path(path)
    files = ([path / "results.parquet"] if (path / "results.parquet").exists() else []) + \
        sorted((path / "chunks").glob("part-*.parquet"))
    if not files:
        raise ConfigError(f"{path}: no sweep results (results.parquet or chunks/) found")
    tables = [pq.read_table(p) for p in files]
    table = pa.concat_tables(tables, promote_options="default") if len(tables) > 1 else tables[0]
    runs = table.column("run").to_numpy()
    order = np.argsort(runs, kind="stable")
    keep = order[np.concatenate([[True], np.diff(runs[order]) != 0])] if len(order) else order
    return table.take(pa.array(keep))


def read_meta(path: str | Path) -> dict:
    p = Path(path) / "sweep.json"
    try:
        return json.loads(p.read_text())
    except FileNotFoundError:
        raise ConfigError(f"{path}: not a sweep directory (no sweep.json)") from None
    except ValueError as exc:
        raise ConfigError(f"{p}: unreadable ({exc})") from None
