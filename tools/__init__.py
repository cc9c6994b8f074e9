"""Developer tools of the source checkout (not in the installed package, not run by the test suite):
tune_hardware (the hardware configuration's target table, docs/hardware.md) and tune_recommended (the
recommended configuration's search, docs/recommended.md). Run them from the repository root, e.g.
``python -m tools.tune_hardware evaluate`` (flexjoint installed, or PYTHONPATH=python with
FLEXJOINT_LIBRARY set to a built libflexjoint.so)."""
# Imported while ``python -m tools.X`` locates the module (sys.argv[0] is still "-m"): a missing shared
# library is then flexjoint's one-line usage error with exit status 2, not a traceback.
import flexjoint  # noqa: F401,E402
