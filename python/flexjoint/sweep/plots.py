"""``flexjoint sweep-plot DIR``: pictures of a sweep directory.

- heat map: a metric over two grid axes (the median over the random samples
  when there are any), stopped runs marked with a cross (with random samples:
  the fraction of stopped samples written in the cell);
- CDF and histogram of a metric over the Monte Carlo samples (one curve per
  grid point, up to 8);
- region: every run at (x key, y key), marked as meeting the threshold on the
  metric, missing it, or stopped (diverged): the stable / performing region
  of, e.g., a filter constant against a surface gain.

A swept key whose values are strings (``controller.kind``) is a categorical axis.
Exit status 2 (one line) for a directory without results, a damaged one (sweep.json
without metrics or of the wrong shape, results without rows or without a column it
names, a file that is not Parquet) or a bad option; nothing is drawn or created then.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from .._lib import FlexjointError
from ..config import ConfigError
from .results import read_meta, read_results

STOPPED = ("diverged", "controller_fault")


def _fmt(v) -> str:
    if isinstance(v, str):
        return v
    return f"{v:.3g}"


def _order(v):
    """Sort key of a column's values: numbers by value, then strings by name (a column holds one kind)."""
    return (1, str(v), 0.0) if isinstance(v, str) else (0, "", float(v))


def _cols(table, names):
    return {n: table.column(n).to_numpy(zero_copy_only=False) for n in names}


def _metric_names(meta: dict) -> list[str]:
    return list(meta["metrics"])


def _pick_metric(meta, metric):
    names = _metric_names(meta)
    if metric is None:
        return names[0]
    if metric not in names:
        raise ConfigError(f"--metric {metric!r}: not a metric of this sweep (metrics: {', '.join(names)})")
    return metric


def _save(fig, path: Path) -> None:
    """savefig atomically (a temporary file, then a rename): an interrupt leaves no partial picture."""
    import matplotlib.pyplot as plt
    from .._io import atomic_write
    try:
        atomic_write(path, lambda fh: fig.savefig(fh, dpi=130, format="png"))
    finally:
        plt.close(fig)


def heatmap(table, meta: dict, metric: str, x: str, y: str, path: Path, log: bool | None = None) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    c = _cols(table, [x, y, metric, "status"])
    xs = sorted(set(c[x].tolist()), key=_order)
    ys = sorted(set(c[y].tolist()), key=_order)
    med = np.full((len(ys), len(xs)), np.nan)
    stopped = np.zeros((len(ys), len(xs)))
    count = np.zeros((len(ys), len(xs)))
    xi = {v: i for i, v in enumerate(xs)}
    yi = {v: i for i, v in enumerate(ys)}
    cells: dict = {}
    for a, b, m, s in zip(c[x].tolist(), c[y].tolist(), c[metric], c["status"]):
        key = (yi[b], xi[a])
        cells.setdefault(key, []).append(m)
        count[key] += 1
        stopped[key] += s in STOPPED or s not in ("ok",)
    for key, vals in cells.items():
        v = np.asarray(vals, dtype=float)
        v = v[np.isfinite(v)]
        if v.size:
            med[key] = np.median(v)
    finite = med[np.isfinite(med)]
    if log is None:
        log = finite.size > 0 and finite.min() > 0 and finite.max() / finite.min() > 100
    fig, ax = plt.subplots(figsize=(max(5.5, 0.75 * len(xs) + 3), max(4.0, 0.5 * len(ys) + 2.2)),
                           constrained_layout=True)
    norm = LogNorm(finite.min(), finite.max()) if log and finite.size else None
    im = ax.imshow(np.ma.masked_invalid(med), origin="lower", aspect="auto", cmap="viridis", norm=norm)
    ax.set_facecolor("#dddddd")
    ax.set_xticks(range(len(xs)), [_fmt(v) for v in xs], rotation=45 if len(xs) > 8 else 0)
    ax.set_yticks(range(len(ys)), [_fmt(v) for v in ys])
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    several = count.max() > 1
    ann = len(xs) * len(ys) <= 150
    for (i, j), n in np.ndenumerate(count):
        if n == 0:
            continue
        frac = stopped[i, j] / n
        if frac == 1.0:
            ax.plot(j, i, marker="x", color="#c0392b", ms=14, mew=3)
        elif ann and np.isfinite(med[i, j]):
            txt = _fmt(med[i, j]) + (f"\n{100 * frac:.0f}% stop" if frac > 0 else "")
            lum = im.norm(med[i, j])
            ax.text(j, i, txt, ha="center", va="center", fontsize=7 if several else 8,
                    color="black" if lum > 0.55 else "white")
        elif frac > 0:
            ax.plot(j, i, marker="x", color="#c0392b", ms=6, mew=1.5)
    cb = fig.colorbar(im, ax=ax)
    cb.set_label(f"{metric}" + (" (median over samples)" if several else ""))
    n_stop = int(stopped.sum())
    ax.set_title(f"{metric} over {x} x {y}\n{table.num_rows} runs, {n_stop} stopped (red x: every run of the "
                 f"cell stopped: diverged)", fontsize=10)
    _save(fig, path)
    return path


def cdf(table, meta: dict, metric: str, path: Path, group: list[str]) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    c = _cols(table, [metric, "status"] + group)
    groups: dict = {}
    for i in range(table.num_rows):
        g = tuple(c[k][i] for k in group)
        groups.setdefault(g, []).append(i)
    keys = sorted(groups, key=lambda g: tuple(_order(v) for v in g))[:8]
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2 + 0.2 * min(len(keys), 8)), layout="constrained")
    all_v = c[metric][np.isfinite(c[metric])]
    pos = all_v.size and all_v.min() > 0 and all_v.max() / max(all_v.min(), 1e-300) > 100
    bins = (np.geomspace(all_v.min(), all_v.max(), 40) if pos else 40) if all_v.size else 10
    for g in keys:
        idx = np.asarray(groups[g])
        v = c[metric][idx]
        n_stop = int(np.sum(~np.isin(c["status"][idx], ["ok"])))
        v = np.sort(v[np.isfinite(v)])
        label = ", ".join(f"{k} = {_fmt(val)}" for k, val in zip(group, g)) or "all runs"
        label += f" ({len(idx)} runs" + (f", {n_stop} stopped" if n_stop else "") + ")"
        if v.size:
            # the CDF over all runs of the group: stopped runs count as above every value
            a1.step(v, np.arange(1, v.size + 1) / len(idx), where="post", label=label)
            a2.hist(v, bins=bins, histtype="step", lw=1.5, label=label)
    for a in (a1, a2):
        a.set_xlabel(metric)
        if pos:
            a.set_xscale("log")
        a.grid(alpha=0.3)
    a1.set_ylabel("fraction of runs <= value")
    a1.set_ylim(0, 1.02)
    a2.set_ylabel("runs")
    handles, labels = a1.get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=8, loc="outside lower center", ncol=2 if len(labels) > 1 else 1,
               frameon=False)
    a1.set_title(f"CDF of {metric} (stopped runs: never reached)", fontsize=10)
    a2.set_title(f"histogram of {metric}", fontsize=10)
    _save(fig, path)
    return path


def _positions(values) -> tuple[np.ndarray, list | None]:
    """Numbers to plot a column at: the values themselves, or for a column of strings (a swept choice such as
    controller.kind) the index of each value among the sorted distinct ones, with those as the labels."""
    v = np.asarray(values)
    if v.dtype.kind in "iufb":
        return v.astype(float), None
    labels = sorted({str(x) for x in v.tolist()})
    index = {name: i for i, name in enumerate(labels)}
    return np.array([index[str(x)] for x in v.tolist()], dtype=float), labels


def _value_axes(ax, xv, yv, labels=(None, None)) -> None:
    """Log scale for positive values spanning > 8x; ticks at the values when there are few (a grid);
    the names of a categorical axis (labels) at its positions."""
    from matplotlib.ticker import FuncFormatter, NullFormatter, NullLocator

    for vals, axis, setter, names, lim in ((xv, ax.xaxis, ax.set_xscale, labels[0], ax.set_xlim),
                                           (yv, ax.yaxis, ax.set_yscale, labels[1], ax.set_ylim)):
        if names is not None:
            lim(-0.5, len(names) - 0.5)
            axis.set_major_locator(matplotlib_fixed(np.arange(len(names))))
            axis.set_major_formatter(FuncFormatter(lambda v, _, names=names: names[int(round(v))]
                                                   if 0 <= round(v) < len(names) else ""))
            axis.set_minor_locator(NullLocator())
            continue
        vals = np.asarray(vals, dtype=float)
        vals = vals[np.isfinite(vals)]
        if not vals.size:
            continue
        if vals.min() > 0 and vals.max() / vals.min() > 8:
            setter("log")
        uniq = np.unique(vals)
        if len(uniq) <= 15:
            axis.set_major_locator(matplotlib_fixed(uniq))
            axis.set_minor_locator(NullLocator())
        axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:.3g}"))
        axis.set_minor_formatter(NullFormatter())


def matplotlib_fixed(values):
    from matplotlib.ticker import FixedLocator
    return FixedLocator(values)


def region(table, meta: dict, metric: str, x: str, y: str, threshold: float | None, path: Path) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    c = _cols(table, [x, y, metric, "status"])
    (px, lx), (py, ly) = _positions(c[x]), _positions(c[y])
    c[x], c[y] = px, py
    ok = c["status"] == "ok"
    v = c[metric]
    if threshold is None:
        fin = v[ok & np.isfinite(v)]
        threshold = float(np.median(fin)) if fin.size else math.nan
    good = ok & np.isfinite(v) & (v <= threshold)
    poor = ok & ~good
    stop = ~ok
    fig, ax = plt.subplots(figsize=(7.5, 5.6), constrained_layout=True)
    n = table.num_rows
    ms = 60 if n <= 400 else max(4, 24000 / n)
    ax.scatter(c[x][good], c[y][good], s=ms, c="#27ae60", marker="o", label=f"{metric} <= {_fmt(threshold)} "
               f"({int(good.sum())})")
    ax.scatter(c[x][poor], c[y][poor], s=ms, c="#f39c12", marker="^", label=f"{metric} > {_fmt(threshold)} "
               f"or undefined ({int(poor.sum())})")
    ax.scatter(c[x][stop], c[y][stop], s=ms, c="#c0392b", marker="x", label=f"stopped / diverged ({int(stop.sum())})")
    _value_axes(ax, c[x], c[y], (lx, ly))
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=3, frameon=False)
    ax.set_title(f"stability / performance region: {metric} <= {_fmt(threshold)}\n{n} runs", fontsize=10)
    _save(fig, path)
    return path


def plot_dir(path: str | Path, metric: str | None = None, kinds=("auto",), x: str | None = None,
             y: str | None = None, threshold: float | None = None, out_dir: str | Path | None = None) -> list[Path]:
    """Draw the pictures of a sweep directory; the PNG paths."""
    path = Path(path)
    meta = read_meta(path)
    _check_meta(path, meta)
    if threshold is not None and not math.isfinite(threshold):
        raise ConfigError(f"--threshold: expected a finite number, got {threshold!r}")
    table = read_results(path)
    metric = _pick_metric(meta, metric)
    _check_table(path, meta, table)
    out_dir = Path(out_dir) if out_dir else path / "plots"
    if out_dir.exists() and not out_dir.is_dir():
        raise ConfigError(f"--out-dir {str(out_dir)!r}: exists and is not a directory")
    grid = list(meta.get("grid", [])) + list(meta.get("zip", []))[:1]
    rand = list(meta.get("random", []))
    swept = grid + rand
    for k in (x, y):
        if k is not None and k not in swept:
            raise ConfigError(f"--x/--y {k!r}: not a swept key of this sweep (keys: {', '.join(swept)})")
    kinds = set(kinds)
    unknown = kinds - set(KINDS)
    if unknown:
        raise ConfigError(f"--kind {sorted(unknown)[0]!r}: expected one of {', '.join(KINDS)}")
    if "auto" in kinds:
        kinds.discard("auto")
        if len(grid) >= 2:
            kinds.add("heatmap")
        if rand and meta.get("n_samples", 1) > 1:
            kinds.add("cdf")
        if len(grid) == 1:
            kinds.add("line")      # the metric against the one grid axis (a tradeoff sweep)
        elif len(swept) >= 2:
            kinds.add("region")
        elif len(swept) == 1:
            kinds.add("line")
    made = []
    safe = metric.replace("/", "_")
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"--out-dir {str(out_dir)!r}: cannot create it ({exc.strerror or exc})") from None
    if "heatmap" in kinds:
        hx, hy = x or (grid[0] if grid else None), y or (grid[1] if len(grid) > 1 else None)
        if hx is None or hy is None or hx == hy:
            raise ConfigError("heatmap: needs two grid axes (--x KEY --y KEY)")
        made.append(heatmap(table, meta, metric, hx, hy, out_dir / f"heatmap_{safe}.png"))
    if "cdf" in kinds:
        if meta.get("n_samples", 1) <= 1:
            raise ConfigError("cdf: this sweep has no [random] samples")
        made.append(cdf(table, meta, metric, out_dir / f"cdf_{safe}.png", _cdf_groups(table, grid)))
    if "line" in kinds:
        made.append(_line(table, meta, metric, x or swept[0], out_dir / f"line_{safe}.png"))
    if "region" in kinds:
        rx = x or swept[0]
        ry = y or (swept[1] if len(swept) > 1 else None)
        if ry is None or rx == ry:
            raise ConfigError("region: needs two swept keys (--x KEY --y KEY)")
        made.append(region(table, meta, metric, rx, ry, threshold, out_dir / f"region_{safe}.png"))
    return made


def _check_meta(path: Path, meta: dict) -> None:
    """sweep.json as a sweep writes it: the parts the pictures read, of the right types."""
    where = f"{path / 'sweep.json'}"
    for k in ("grid", "zip", "random"):
        v = meta.get(k, [])
        if not (isinstance(v, list) and all(isinstance(x, str) for x in v)):
            raise ConfigError(f"{where}: {k}: expected a list of key names, got {v!r}")
    if not isinstance(meta.get("n_samples", 1), int) or isinstance(meta.get("n_samples", 1), bool):
        raise ConfigError(f"{where}: n_samples: expected an integer, got {meta.get('n_samples')!r}")
    metrics = meta.get("metrics")
    if not isinstance(metrics, dict) or not metrics:
        raise ConfigError(f"{where}: sweep.json has no metrics (a table of the recorded metric columns)")


def _check_table(path: Path, meta: dict, table) -> None:
    """The results hold runs and every column sweep.json names, the metrics as numbers."""
    if table.num_rows == 0:
        raise ConfigError(f"{path}: the sweep's results hold no runs")
    for name in list(meta.get("grid", [])) + list(meta.get("zip", [])) + list(meta.get("random", [])) + \
            list(meta["metrics"]) + ["status"]:
        if name not in table.column_names:
            raise ConfigError(f"{path}: column {name!r} of sweep.json is not in the results (a damaged or "
                              "foreign results file)")
    import pyarrow as pa
    for name in meta["metrics"]:
        t = table.schema.field(name).type
        if not (pa.types.is_floating(t) or pa.types.is_integer(t)):
            raise ConfigError(f"{path}: metric column {name!r} holds {t}, not numbers")


def _cdf_groups(table, grid: list[str]) -> list[str]:
    """One CDF per grid point when there are at most 8, else per value of the first axis with <= 8 values."""
    sizes = [len(set(table.column(k).to_pylist())) for k in grid]
    if int(np.prod(sizes)) <= 8:
        return grid
    for k, n in zip(grid, sizes):
        if n <= 8:
            return [k]
    return []


def _line(table, meta, metric, x, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    c = _cols(table, [x, metric, "status"])
    fig, ax = plt.subplots(figsize=(7, 4.6), constrained_layout=True)
    ok = c["status"] == "ok"
    xs, labels = _positions(c[x])
    ax.plot(xs[ok], c[metric][ok], "o", color="#2c7fb8", alpha=0.5, ms=4, label="runs")
    uniq = np.unique(xs[ok])
    if len(uniq) < ok.sum():
        med = [np.nanmedian(c[metric][ok & (xs == v)]) for v in uniq]
        ax.plot(uniq, med, "-", color="#08306b", lw=2, label="median")
    if (~ok).any():
        fin = c[metric][ok & np.isfinite(c[metric])]
        ybot = float(fin.min()) if fin.size else 0.0
        ax.plot(xs[~ok], np.full(int((~ok).sum()), ybot), "x", color="#c0392b", ms=9, mew=2,
                label="stopped / diverged")
    _value_axes(ax, xs, c[metric][ok & np.isfinite(c[metric])] if ok.any() else xs, (labels, None))
    ax.set_xlabel(x)
    ax.set_ylabel(metric)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"{metric} against {x}\n{table.num_rows} runs, {int((~ok).sum())} stopped", fontsize=10)
    _save(fig, path)
    return path


KINDS = ("auto", "heatmap", "cdf", "region", "line")


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        self.exit(2, f"flexjoint sweep-plot: {message}\n")


def parser() -> argparse.ArgumentParser:
    p = _Parser(prog="flexjoint sweep-plot", description="Pictures of a sweep directory (PNG, in DIR/plots).")
    p.add_argument("dir", metavar="DIR")
    p.add_argument("--metric", help="metric column [default: the spec's first]")
    p.add_argument("--kind", action="append", choices=KINDS,
                   help="which picture (repeatable) [default: auto, every one that applies]")
    p.add_argument("--x", help="x axis key (heat map / region)")
    p.add_argument("--y", help="y axis key (heat map / region)")
    p.add_argument("--threshold", type=float, help="region: the metric's limit [default: its median]")
    p.add_argument("--out-dir", help="where to write the PNGs [default: DIR/plots]")
    return p


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    try:
        made = plot_dir(args.dir, args.metric, args.kind or ("auto",), args.x, args.y, args.threshold, args.out_dir)
    except FlexjointError as exc:
        print(f"flexjoint sweep-plot: {exc}", file=sys.stderr)
        return 2
    for m in made:
        print(f"wrote {m}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
