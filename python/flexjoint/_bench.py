"""``flexjoint bench``: runs the benchmarks' harness of the source checkout (bench/harness.py).

The harness is a developer tool beside the C++ benchmarks, not part of the installed package. From a
checkout it works as before (``flexjoint bench`` or ``python -m flexjoint bench`` anywhere inside it,
or ``python bench/harness.py``); from an installed package outside a checkout it is one line, exit 2.
"""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path


def find_harness() -> Path | None:
    """bench/harness.py of the checkout this package runs from (python/flexjoint), or of one at or
    above the working directory; None if there is none."""
    here = Path(__file__).resolve().parents[2]
    for root in (here, Path.cwd(), *Path.cwd().parents):
        harness = root / "bench" / "harness.py"
        if harness.is_file() and (root / "cpp" / "include" / "flexjoint").is_dir():
            return harness
    return None


def main(argv=None) -> int:
    harness = find_harness()
    if harness is None:
        from .cli import CliError
        raise CliError("bench is a developer tool of the source checkout (bench/harness.py), not part of the "
                       "installed package: run it inside a clone of the repository (flexjoint bench, or "
                       "python bench/harness.py)")
    spec = importlib.util.spec_from_file_location("flexjoint_bench_harness", harness)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module.main(argv)
