"""The documentation site's sources and its checker (bash scripts/docs.sh builds the site and runs
docs/check_site.py on it; CI runs that). Cheap: no Sphinx build here. The tables the site shows are
generated from the library while it is built (docs/_ext/flexjoint_docs.py); these tests check that the
generators and the checker agree with the library, and that the checker fails on a wrong site."""
import importlib.util
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from flexjoint import _lib, keys

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"


def _load(name: str, path: Path):
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


check_site = _load("check_site", DOCS / "check_site.py")


def _toctree_entries(index: str) -> list[str]:
    entries = []
    for block in re.findall(r"```\{toctree\}\n(.*?)```", index, flags=re.S):
        entries += [ln.strip() for ln in block.splitlines() if ln.strip() and not ln.startswith(":")]
    return entries


def test_every_guide_is_in_the_toctree():
    entries = _toctree_entries((DOCS / "index.md").read_text(encoding="utf-8"))
    guides = sorted(p.stem for p in DOCS.glob("*.md") if p.stem != "index")
    assert sorted(e for e in entries if "/" not in e) == guides
    for e in entries:
        assert (DOCS / f"{e}.md").is_file(), e


def test_api_functions_are_the_library_exports():
    """The checker's list of FJ_API functions (parsed from flexjoint.h) is what the library exports."""
    nm = shutil.which("nm")
    if nm is None:
        pytest.skip("nm (binutils) not installed")
    lib = Path(_lib.lib._name).resolve()
    out = subprocess.run([nm, "-D", "--defined-only", str(lib)], capture_output=True, text=True, check=True).stdout
    exported = {ln.split()[-1] for ln in out.splitlines() if re.search(r"\sT\sfj_\w+$", ln)}
    parsed = check_site.api_functions()
    assert len(parsed) == len(set(parsed))
    assert set(parsed) == exported


def _fake_site(tmp_path: Path, drop_function: str | None = None, drop_key_row: bool = False) -> Path:
    """A minimal site with what the checker reads: the C reference anchors, the navigation, the key,
    status and flag tables, as the library says."""
    site = tmp_path / "html"
    (site / "reference").mkdir(parents=True)
    guides = "".join(f'<a href="{p.stem}.html">{p.stem}</a>' for p in DOCS.glob("*.md") if p.stem != "index")
    (site / "index.html").write_text(f"<html><body>{guides}</body></html>")
    ids = "".join(f'<dt id="c.{f}">{f}</dt>' for f in check_site.api_functions() if f != drop_function)
    (site / "reference" / "c.html").write_text(f"<html><body><dl>{ids}</dl></body></html>")

    def table(header, rows):
        body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>" for r in rows)
        return "<table><tr>" + "".join(f"<th>{h}</th>" for h in header) + "</tr>" + body + "</table>"

    rows = check_site._markdown_rows(keys.markdown(full=True))
    if drop_key_row:
        rows = rows[:-1]
    (site / "keys.html").write_text(table(["key"] + ["x"] * (len(rows[0]) - 1), rows))
    status = [[str(c), "FJ_" + ("ERR_" if c < 0 else "") + n.upper(), n, _lib.status_string(c)]
              for c, n in _lib.STATUS_NAMES.items()]
    flags = [[str(b), f"FJ_FLAG_{n.upper()}", n, "doc"] for n, b in _lib.FLAGS.items()]
    (site / "reference" / "status.html").write_text(table(["code", "a", "b", "c"], status) +
                                                    table(["bit", "a", "b", "c"], flags))
    return site


def test_check_site_accepts_a_complete_site(tmp_path):
    assert check_site.check(_fake_site(tmp_path)) == []


def test_check_site_names_a_missing_function_and_a_stale_key_table(tmp_path):
    failures = check_site.check(_fake_site(tmp_path, drop_function="fj_sim_run", drop_key_row=True))
    assert any("fj_sim_run" in f for f in failures), failures
    assert any("keys.html" in f for f in failures), failures
    assert len(failures) == 2, failures


def test_check_site_usage_errors(tmp_path):
    cmd = [sys.executable, str(DOCS / "check_site.py")]
    r = subprocess.run(cmd + [str(tmp_path)], capture_output=True, text=True)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr


def test_generated_tables_are_the_library():
    pytest.importorskip("sphinx")   # the docs extra
    sys.path.insert(0, str(DOCS / "_ext"))
    try:
        ext = _load("flexjoint_docs", DOCS / "_ext" / "flexjoint_docs.py")
    finally:
        sys.path.remove(str(DOCS / "_ext"))
    statuses = check_site._markdown_rows(ext.statuses_table())
    assert [int(r[0]) for r in statuses] == list(_lib.STATUS_NAMES)
    assert [r[2] for r in statuses] == list(_lib.STATUS_NAMES.values())
    assert [r[2] for r in check_site._markdown_rows(ext.flags_table())] == list(_lib.FLAGS)
    kinds = [r[2].strip('"') for r in check_site._markdown_rows(ext.kinds_table()) if r[0] == "controller.kind"]
    assert kinds == list(_lib.CONTROLLER_KINDS)
    assert [r[0] for r in check_site._markdown_rows(ext.outputs_table("sim"))] == [o.name for o in _lib.SIM_OUTPUTS]
    # every header is a section of the C++ reference and opens with a comment (its equations)
    headers = sorted(p.name for p in (ROOT / "cpp" / "include" / "flexjoint").glob("*.hpp"))
    assert sorted(ext.CPP_ORDER) == headers
    for h in headers:
        assert ext.header_intro(ROOT / "cpp" / "include" / "flexjoint" / h), h
    assert "Rules" in ext.header_intro(ROOT / "cpp" / "include" / "flexjoint" / "c" / "flexjoint.h")
