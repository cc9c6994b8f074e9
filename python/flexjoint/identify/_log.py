"""Reading and checking an identification log: t, u and the measured angle(s).

Every problem of the data is either a stated correction (``Log.notes``) or a LogError (a ConfigError:
exit 2 and one line on the command line) that names the file and what is wrong, never a silent
wrong answer:

- NaN / inf samples (drop-outs): the log is cut into the finite segments; a segment shorter than
  the identification filter's settling is not used; more than half of the log missing is an error.
- an uneven time base: a missing sample (a step that is a whole multiple of dt) is a drop-out;
  other jitter above 1 % of dt is refused unless ``resample=True`` (linear interpolation onto the
  uniform grid of the median step, stated with the largest jitter).
- quantization: the encoder's step is measured (smallest nonzero change of the angle) and stated.
- clipping: u sitting at its extreme value (within 1e-9 relative) for >= 0.5 % of the samples is the
  torque limit; those samples are excluded from the fit (the logged command may not be the torque
  the motor gave); more than 20 % clipped is an error.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..config import ConfigError

CHUNK_ROWS = 1 << 16


class LogError(ConfigError):
    """A log that cannot be identified from (bad file, bad data, no excitation)."""


@dataclass
class Log:
    t: np.ndarray
    u: np.ndarray
    q1: np.ndarray | None
    q2: np.ndarray | None
    dt: float
    source: str = ""
    notes: list[str] = field(default_factory=list)
    clipped: np.ndarray | None = None   # bool per sample
    quantum: dict = field(default_factory=dict)

    @property
    def n(self) -> int:
        return len(self.t)


def _columns(columns) -> dict:
    names = {"t": "t", "u": "u", "q1": "q1", "q2": "q2"}
    if columns is None:
        return names
    if isinstance(columns, str):
        items = [c for c in columns.split(",") if c.strip()]
        parsed = {}
        for item in items:
            role, sep, name = item.partition("=")
            if not sep or role.strip() not in names or not name.strip():
                raise LogError(f"--columns {columns!r}: expected ROLE=NAME,... with ROLE one of t, u, q1, q2")
            parsed[role.strip()] = name.strip()
        columns = parsed
    for role in columns:
        if role not in names:
            raise LogError(f"columns: unknown role {role!r} (one of t, u, q1, q2)")
    names.update(columns)
    return names


def _read_csv(path: Path, names: dict) -> dict:
    try:
        fh = open(path, newline="", encoding="utf-8")
    except OSError as exc:
        raise LogError(f"log {str(path)!r}: {exc.strerror or exc}") from None
    with fh:
        try:
            reader = csv.reader(fh)
            header = next(reader, None)
        except (UnicodeDecodeError, csv.Error) as exc:
            raise LogError(f"log {str(path)!r}: not a CSV text file ({exc})") from None
        if not header:
            raise LogError(f"log {str(path)!r}: empty (expected a header row t,u,q1[,q2])")
        header = [h.strip() for h in header]
        idx = {role: header.index(name) for role, name in names.items() if name in header}
        _require(idx, names, header, path)
        cols = {role: [] for role in idx}
        block = []
        line = 1
        try:
            for row in reader:
                line += 1
                if not row:
                    continue
                if len(row) != len(header):
                    raise LogError(f"log {str(path)!r} line {line}: {len(row)} fields, the header has {len(header)}")
                block.append(row)
                if len(block) >= CHUNK_ROWS:   # bounded memory: numbers, not strings, are kept
                    _flush(block, idx, cols, path, line)
                    block = []
        except (UnicodeDecodeError, csv.Error) as exc:
            raise LogError(f"log {str(path)!r} line {line}: {exc}") from None
        _flush(block, idx, cols, path, line)
    return {role: np.concatenate(v) if v else np.empty(0) for role, v in cols.items()}


def _flush(block, idx, cols, path, line):
    if not block:
        return
    for role, i in idx.items():
        try:
            cols[role].append(np.array([r[i].strip() or "nan" for r in block], dtype=np.float64))
        except ValueError as exc:
            raise LogError(f"log {str(path)!r} (before line {line}): column {role}: not a number ({exc})") from None


def _require(have, names, available, path):
    for role in ("t", "u"):
        if role not in have:
            raise LogError(f"log {str(path)!r}: no column {names[role]!r} ({role}); it has {', '.join(map(str, available))}"
                           f" (name the columns with --columns {role}=NAME,...)")
    if "q1" not in have and "q2" not in have:
        raise LogError(f"log {str(path)!r}: no measured angle (column {names['q1']!r} or {names['q2']!r}); it has "
                       f"{', '.join(map(str, available))}")


def read(path, columns=None) -> dict:
    names = _columns(columns)
    p = Path(path)
    if p.is_dir():
        raise LogError(f"log {str(p)!r} is a directory")
    suffix = p.suffix.lower()
    if suffix == ".npz":
        try:
            with np.load(p, allow_pickle=False) as z:
                have = {role: np.asarray(z[name], dtype=np.float64).ravel() for role, name in names.items()
                        if name in z.files}
                _require(have, names, z.files, p)
        except (OSError, ValueError) as exc:
            raise LogError(f"log {str(p)!r}: cannot read it as .npz ({exc})") from None
        return have
    if suffix in (".parquet", ".pq"):
        try:
            import pyarrow.parquet as pq
        except ImportError:
            raise LogError(f"log {str(p)!r}: reading Parquet needs pyarrow (pip install pyarrow)") from None
        try:
            pf = pq.ParquetFile(p)
            avail = pf.schema_arrow.names
            want = {role: name for role, name in names.items() if name in avail}
            _require(want, names, avail, p)
            parts = {role: [] for role in want}
            for batch in pf.iter_batches(columns=list(want.values()), batch_size=CHUNK_ROWS):
                for role, name in want.items():
                    parts[role].append(batch.column(name).to_numpy(zero_copy_only=False).astype(np.float64))
        except LogError:
            raise
        except Exception as exc:  # noqa: BLE001 - pyarrow's errors: one line naming the file
            raise LogError(f"log {str(p)!r}: cannot read it as Parquet ({exc})") from None
        return {role: np.concatenate(v) for role, v in parts.items()}
    return _read_csv(p, names)


def prepare(cols: dict, *, source: str = "", resample: bool = False, min_samples: int = 200) -> Log:
    t, u = cols["t"], cols["u"]
    q1, q2 = cols.get("q1"), cols.get("q2")
    notes = []
    n = len(t)
    if n < min_samples:
        raise LogError(f"log {source!r}: {n} samples; at least {min_samples} are needed")
    if not np.all(np.isfinite(t)):
        raise LogError(f"log {source!r}: the time column t has {int((~np.isfinite(t)).sum())} non-finite values")
    d = np.diff(t)
    if np.any(d <= 0):
        k = int(np.argmax(d <= 0))
        raise LogError(f"log {source!r}: t is not increasing at sample {k + 1} (t = {t[k]:.9g} then {t[k + 1]:.9g})")
    dt = float(np.median(d))
    ratio = d / dt
    whole = np.rint(ratio)
    jitter = np.abs(ratio - whole)
    gaps = whole > 1
    if float(jitter.max()) > 0.01:
        if not resample:
            k = int(np.argmax(jitter))
            raise LogError(f"log {source!r}: uneven time base (step {d[k]:.6g} s at t = {t[k]:.6g} s against the median "
                           f"{dt:.6g} s, jitter {100 * jitter.max():.3g} % of dt); resample it (--resample) or log "
                           "at a fixed rate")
        tt = t[0] + dt * np.arange(int(math.floor((t[-1] - t[0]) / dt + 1e-9)) + 1)
        notes.append(f"resampled onto a uniform {dt:.6g} s grid by linear interpolation (largest jitter "
                     f"{100 * jitter.max():.3g} % of dt; the interpolation delays content at f by at most "
                     f"{100 * jitter.max():.3g} % of dt)")
        interp = (lambda y: None if y is None else np.interp(tt, t, y))
        t, u, q1, q2 = tt, interp(u), interp(q1), interp(q2)
    elif np.any(gaps):
        # missing samples: put NaN rows in, they are drop-outs
        idx = np.concatenate([[0], np.cumsum(whole).astype(np.int64)])
        m = int(idx[-1]) + 1
        notes.append(f"{int((whole[gaps] - 1).sum())} missing samples (time steps of a whole multiple of dt) "
                     "treated as drop-outs")

        def spread(y):
            if y is None:
                return None
            out = np.full(m, np.nan)
            out[idx] = y
            return out
        t = t[0] + dt * np.arange(m)
        u, q1, q2 = spread(u), spread(q1), spread(q2)
    if not 1e-6 <= dt <= 1.0:
        raise LogError(f"log {source!r}: sample time {dt:.6g} s is outside 1e-6 .. 1 s")
    bad = ~np.isfinite(u)
    for q in (q1, q2):
        if q is not None:
            bad |= ~np.isfinite(q)
    if bad.mean() > 0.5:
        raise LogError(f"log {source!r}: {100 * bad.mean():.3g} % of the samples are NaN or inf (drop-outs); "
                       "at most half can be missing")
    if bad.any():
        notes.append(f"{int(bad.sum())} samples ({100 * bad.mean():.3g} %) are drop-outs (NaN/inf): the log is cut "
                     "into its finite segments")
    uf = u[np.isfinite(u)]
    umax = float(np.max(np.abs(uf))) if len(uf) else 0.0
    clipped = np.zeros(len(t), bool)
    if umax > 0 and float(np.ptp(uf)) > 1e-12 * umax:
        at = np.isfinite(u) & (np.abs(np.abs(u) - umax) <= 1e-9 * umax)
        if at.mean() >= 0.005:
            if at.mean() > 0.2:
                raise LogError(f"log {source!r}: u is at its limit +-{umax:.6g} N m for {100 * at.mean():.3g} % of "
                               "the samples (clipped); lower the excitation amplitude (at most 20 % may be clipped)")
            clipped = at
            notes.append(f"u clipped at +-{umax:.6g} N m for {100 * at.mean():.3g} % of the samples: those samples "
                         "and their neighbourhood are not used in the fit")
    quantum = {}
    for name, q in (("q1", q1), ("q2", q2)):
        if q is None:
            continue
        dq = np.abs(np.diff(q[np.isfinite(q)]))
        dq = dq[dq > 1e-15]
        if len(dq):
            step = float(dq.min())
            # on a grid: every change is a whole multiple of the smallest
            r = dq[: 100000] / step
            if step > 1e-9 and np.max(np.abs(r - np.rint(r))) < 1e-3:
                quantum[name] = step
                notes.append(f"{name} is quantized to {step:.4g} rad ({2 * math.pi / step:.0f} counts/rev): "
                             "its variance step^2/12 is part of the noise")
    return Log(t=t, u=u, q1=q1, q2=q2, dt=dt, source=source, notes=notes, clipped=clipped, quantum=quantum)
