"""Rewrite the generated key tables of README.md and docs/keys.md from the library's key table
(flexjoint keys --markdown): run it after a change of cpp/include/flexjoint/config_keys.def (or of a
default), against the library of your build:

    PYTHONPATH=python FLEXJOINT_LIBRARY=build/dev/libflexjoint.so python scripts/update_key_tables.py

python/tests/test_keys.py fails, and names this script, when a table is stale."""
import sys
from pathlib import Path

from flexjoint import keys

ROOT = Path(__file__).resolve().parents[1]
TABLES = ((ROOT / "README.md", keys.README_BEGIN, keys.README_END, False),
          (ROOT / "docs" / "keys.md", keys.DOCS_BEGIN, keys.DOCS_END, True))


def main() -> int:
    for path, begin, end, full in TABLES:
        text = path.read_text(encoding="utf-8")
        new = keys.replace_between(text, begin, end, keys.markdown(full=full))
        if new != text:
            path.write_text(new, encoding="utf-8")
            print(f"updated {path.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
