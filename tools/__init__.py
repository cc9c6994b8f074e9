"""Developer tools of the source checkout (not in the installed package, not run by the test suite):
tune_hardware (the hardware configuration's target table, docs/hardware.md) and tune_recommended (the
recommended configuration's search, docs/recommended.md). Run them from the repository root, e.g.
``python -m tools.tune_hardware evaluate`` (flexjoint installed, or PYTHONPATH=python with
FLEXJOINT_LIBRARY set to a built libflexjoint.so)."""
# Imported while ``python -m tools.X`` locates the module: a shared library that cannot be used is then
# flexjoint's one-line usage error with exit status 2 (as on flexjoint's command line), not a traceback.
import sys

try:
    import flexjoint  # noqa: F401
except ImportError as exc:
    if not getattr(exc, "flexjoint_library", False):  # not flexjoint's _lib.LibraryError
        raise
    from flexjoint._interrupt import library_error_line
    sys.stderr.write(library_error_line(exc))
    raise SystemExit(2) from None
