"""Checks a built documentation site against the sources and the library (bash scripts/docs.sh runs it):

    PYTHONPATH=python FLEXJOINT_LIBRARY=... python docs/check_site.py build/docs/html

- every public function of the C header (each ``FJ_API`` declaration of flexjoint.h) has its entry in
  the rendered C reference (breathe's anchor ``c.NAME``);
- every guide (docs/*.md) is a page of the site, reachable from the index's navigation;
- the tables of the site are the library's: the key table of keys.html is flexjoint.keys.markdown(full=True)
  (same rows, same cells); the status table of reference/status.html holds every code of the library
  (fj_status_at) with its C identifier and fj_status_string, and nothing else; the flag table every flag;
- the gallery (sphinx-gallery, docs/conf.py): every example examples/gallery/plot_*.py has its page
  gallery/NAME.html, in the navigation of gallery/index.html, showing at least one figure of its own
  (sphx_glr_NAME_001.png ..., present in _images/) or, for an example that needs an extra the site was
  built without, the line "skipped: ..." the example printed.

Exit status 0 when all hold; else 1, one line per failure.
"""
from __future__ import annotations

import html.parser
import re
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
HEADER = ROOT / "cpp" / "include" / "flexjoint" / "c" / "flexjoint.h"
GALLERY = ROOT / "examples" / "gallery"


def api_functions(header: Path = HEADER) -> list[str]:
    """The names of the functions flexjoint.h declares with FJ_API."""
    text = re.sub(r"/\*.*?\*/", " ", header.read_text(encoding="utf-8"), flags=re.S)
    return re.findall(r"^\s*FJ_API\s[^;(]*?\b(fj_\w+)\s*\(", text, flags=re.M)


class _Tables(html.parser.HTMLParser):
    """The tables of an HTML page as lists of rows of cell texts (whitespace collapsed)."""

    def __init__(self):
        super().__init__()
        self.tables: list[list[list[str]]] = []
        self._row: list[str] | None = None
        self._cell: list[str] | None = None
        self.ids: set[str] = set()
        self.hrefs: list[str] = []
        self.imgs: list[str] = []
        self.output: list[str] = []     # the text of sphinx-gallery's script-output blocks
        self._divs: list[bool] = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if "id" in a:
            self.ids.add(a["id"])
        if tag == "a" and a.get("href"):
            self.hrefs.append(a["href"])
        if tag == "img" and a.get("src"):
            self.imgs.append(a["src"])
        if tag == "div":
            self._divs.append("sphx-glr-script-out" in (a.get("class") or "").split())
        if tag == "table":
            self.tables.append([])
        elif tag == "tr" and self.tables:
            self._row = []
        elif tag in ("td", "th") and self._row is not None:
            self._cell = []

    def handle_endtag(self, tag):
        if tag == "div" and self._divs:
            self._divs.pop()
        if tag in ("td", "th") and self._cell is not None:
            self._row.append(" ".join("".join(self._cell).split()))
            self._cell = None
        elif tag == "tr" and self._row is not None:
            self.tables[-1].append(self._row)
            self._row = None

    def handle_data(self, data):
        if any(self._divs):
            self.output.append(data)
        if self._cell is not None:
            self._cell.append(data)


def parse(page: Path) -> _Tables:
    p = _Tables()
    p.feed(page.read_text(encoding="utf-8"))
    return p


def _markdown_rows(md: str) -> list[list[str]]:
    rows = []
    for line in md.strip().splitlines()[2:]:
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line.strip().strip("|"))]
        rows.append([" ".join(c.replace("\\|", "|").replace("`", "").split()) for c in cells])
    return rows


def gallery_examples(gallery: Path = GALLERY) -> list[str]:
    """The names of the gallery's examples (examples/gallery/plot_*.py, without .py)."""
    return sorted(p.stem for p in gallery.glob("plot_*.py"))


def check_gallery(site: Path, examples: list[str] | None = None) -> list[str]:
    """The gallery's failures: an example without its page, not in the gallery's index, or with
    neither a figure of its own nor a "skipped: ..." line."""
    failures = []
    examples = gallery_examples() if examples is None else examples
    index_page = site / "gallery" / "index.html"
    if not index_page.is_file():
        return [f"gallery/index.html does not exist ({len(examples)} examples in examples/gallery/)"]
    linked = {h.split("#")[0].split("/")[-1] for h in parse(index_page).hrefs}
    for name in examples:
        page = site / "gallery" / f"{name}.html"
        if not page.is_file():
            failures.append(f"gallery/{name}.html: no page for the example examples/gallery/{name}.py")
            continue
        if f"{name}.html" not in linked:
            failures.append(f"gallery/index.html: no link to the example {name}")
        p = parse(page)
        figures = [src for src in p.imgs if re.search(rf"(^|/)sphx_glr_{re.escape(name)}_\d{{3}}\.png$", src)]
        missing = [src for src in figures if not (page.parent / src).resolve().is_file()]
        skipped = any(line.strip().startswith("skipped:") for line in "".join(p.output).splitlines())
        if missing:
            failures.append(f"gallery/{name}.html: figure {missing[0]} is not in the site")
        elif not figures and not skipped:
            failures.append(f"gallery/{name}.html: no figure, and the page does not say the example was skipped")
    return failures


def check(site: Path) -> list[str]:
    from flexjoint import _lib, keys

    failures = []
    c_page = parse(site / "reference" / "c.html")
    for name in api_functions():
        if f"c.{name}" not in c_page.ids:
            failures.append(f"reference/c.html: no entry for the C function {name} (FJ_API in flexjoint.h)")

    index = parse(site / "index.html")
    pages = {h.split("#")[0] for h in index.hrefs}
    for guide in sorted(DOCS.glob("*.md")):
        if guide.stem != "index" and f"{guide.stem}.html" not in pages:
            failures.append(f"index.html: the guide docs/{guide.name} is not in the navigation")

    expected = _markdown_rows(keys.markdown(full=True))
    tables = [t for t in parse(site / "keys.html").tables if t and t[0] and t[0][0] == "key"]
    if len(tables) != 1:
        failures.append(f"keys.html: {len(tables)} key tables, expected 1")
    elif tables[0][1:] != expected:
        got = tables[0][1:]
        diff = next((i for i, (a, b) in enumerate(zip(got, expected)) if a != b), min(len(got), len(expected)))
        failures.append(f"keys.html: the key table is not the library's ({len(got)} rows, the library "
                        f"{len(expected)}; first difference at row {diff + 1})")

    status_page = parse(site / "reference" / "status.html")
    by_header = {t[0][0]: t[1:] for t in status_page.tables if t and t[0]}
    want = [[str(code), "FJ_" + ("ERR_" if code < 0 else "") + name.upper(), name,
             " ".join(_lib.status_string(code).split())] for code, name in _lib.STATUS_NAMES.items()]
    if by_header.get("code") != want:
        failures.append(f"reference/status.html: the status table is not the library's "
                        f"({len(by_header.get('code') or [])} rows, the library {len(want)})")
    want_flags = [(str(bit), f"FJ_FLAG_{name.upper()}", name) for name, bit in _lib.FLAGS.items()]
    if [tuple(r[:3]) for r in by_header.get("bit", [])] != want_flags:
        failures.append("reference/status.html: the flag table is not the library's")
    if "gallery/index.html" not in pages:
        failures.append("index.html: the gallery (gallery/index) is not in the navigation")
    failures += check_gallery(site)
    return failures


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print("usage: python docs/check_site.py SITE_DIR (e.g. build/docs/html)", file=sys.stderr)
        return 2
    site = Path(argv[0])
    if not (site / "index.html").is_file():
        print(f"check_site: {site}/index.html does not exist: build the site first (bash scripts/docs.sh)",
              file=sys.stderr)
        return 2
    failures = check(site)
    for f in failures:
        print(f"check_site: {f}", file=sys.stderr)
    if not failures:
        print(f"check_site: {site}: {len(api_functions())} C functions, every guide, the key, status and flag "
              f"tables, {len(gallery_examples())} gallery examples: ok")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
