"""Where the C header and the shared library are, for C/C++ users of the
installed package (as ``numpy.get_include()`` / ``pybind11.get_include()``)::

    cc -I"$(python -c 'import flexjoint; print(flexjoint.get_include())')" main.c \\
       "$(python -c 'import flexjoint; print(flexjoint.get_library())')" \\
       -Wl,-rpath,"$(python -c 'import flexjoint, os; print(os.path.dirname(flexjoint.get_library()))')" -lm
"""
from __future__ import annotations

from pathlib import Path

from . import _lib

_HERE = Path(__file__).resolve().parent


def get_include() -> str:
    """Directory to pass with -I: it holds ``flexjoint/c/flexjoint.h`` (the C
    API) and the C++17 headers (``flexjoint/flexjoint.hpp``, needs Eigen 3.4).
    The installed package's copy, or the source checkout's ``cpp/include``."""
    for candidate in (_HERE / "include", _HERE.parent.parent / "cpp" / "include"):
        if (candidate / "flexjoint" / "c" / "flexjoint.h").is_file():
            return str(candidate)
    raise FileNotFoundError(f"flexjoint: no C header found under {_HERE / 'include'} "
                            "(a broken installation? reinstall the package)")


def get_library() -> str:
    """Full path of the shared library this package loaded (SONAME
    ``libflexjoint.so.<ABI version>``); link against it by path."""
    assert _lib.LIBRARY_PATH is not None  # set when _lib loaded it at import
    return str(_lib.LIBRARY_PATH)
