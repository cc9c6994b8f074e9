"""Sphinx extension of the flexjoint site: runs doxygen for breathe, and writes the generated tables.

- builder-inited: doxygen with docs/Doxyfile from the repository root into conf.DOXYGEN_OUT (its
  warnings are errors of the build, like Sphinx's under -W).
- source-read: the tables of the key reference (docs/keys.md, between the keys-full markers) and of
  the status / flag / kind / output reference (docs/reference/status.md, ``<!-- generated: NAME -->``
  lines) are replaced by the library's own tables (flexjoint.keys.markdown, fj_status_at,
  fj_flag_at, fj_output_at, the enum keys' choices), read from the library this build imports. The
  checked-in copy of the key table is never what the site shows.
"""
from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path

from sphinx.application import Sphinx
from sphinx.errors import ExtensionError
from sphinx.util import logging

logger = logging.getLogger(__name__)
MARKER = re.compile(r"^<!-- generated: ([a-z-]+) -->$", re.M)


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def status_identifier(code: int, name: str) -> str:
    return "FJ_" + ("ERR_" if code < 0 else "") + name.upper()


def statuses_table() -> str:
    from flexjoint import _lib
    rows = ["| code | C identifier | name | meaning (fj_status_string) |", "|---|---|---|---|"]
    for code, name in _lib.STATUS_NAMES.items():
        rows.append(f"| {code} | `{status_identifier(code, name)}` | `{name}` | {_cell(_lib.status_string(code))} |")
    return "\n".join(rows)


def flags_table() -> str:
    import ctypes
    from flexjoint import _lib
    rows = ["| bit | C macro | name | meaning |", "|---|---|---|---|"]
    for i in range(len(_lib.FLAGS)):
        bit, name, doc = ctypes.c_int32(), ctypes.c_char_p(), ctypes.c_char_p()
        _lib.check(_lib.fj_flag_at(i, ctypes.byref(bit), ctypes.byref(name), ctypes.byref(doc)))
        n = name.value.decode()
        rows.append(f"| {bit.value} | `FJ_FLAG_{n.upper()}` | `{n}` | {_cell(doc.value.decode())} |")
    return "\n".join(rows)


def kinds_table() -> str:
    from flexjoint import _lib
    rows = ["| key | value | name |", "|---|---|---|"]
    for key in _lib.KEYS:
        if key.type == _lib.KEY_ENUM:
            for value, choice in enumerate(key.choices):
                rows.append(f"| `{key.path}` | {value} | `\"{choice}\"` |")
    return "\n".join(rows)


def outputs_table(which: str) -> str:
    from flexjoint import _lib
    outputs = _lib.SIM_OUTPUTS if which == "sim" else _lib.CTRL_OUTPUTS
    rows = ["| name | type | values per sample | unit | meaning |", "|---|---|---|---|---|"]
    for o in outputs:
        rows.append(f"| `{o.name}` | {'int32' if o.is_int else 'double'} | {o.cols} | {_cell(o.unit)} | "
                    f"{_cell(o.doc)} |")
    return "\n".join(rows)


GENERATORS = {
    "statuses": statuses_table,
    "flags": flags_table,
    "kinds": kinds_table,
    "outputs-sim": lambda: outputs_table("sim"),
    "outputs-ctrl": lambda: outputs_table("ctrl"),
}


def _source_read(app: Sphinx, docname: str, source: list[str]) -> None:
    text = source[0]
    if docname == "keys":
        from flexjoint import keys
        if keys.DOCS_BEGIN not in text or keys.DOCS_END not in text:
            raise ExtensionError("docs/keys.md: the keys-full markers are missing")
        text = keys.replace_between(text, keys.DOCS_BEGIN, keys.DOCS_END, keys.markdown(full=True))

    def replace(m: re.Match) -> str:
        name = m.group(1)
        if name == "cpp-reference":
            return cpp_reference(app)
        if name not in GENERATORS:
            raise ExtensionError(f"{docname}: unknown generated table {name!r} (known: {', '.join(GENERATORS)})")
        return GENERATORS[name]()

    source[0] = MARKER.sub(replace, text)


def _run_doxygen(app: Sphinx) -> None:
    root = Path(app.confdir).parent
    out = Path(app.config.breathe_projects["flexjoint"]).parent
    out.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, FJ_DOXYGEN_OUT=str(out))
    try:
        proc = subprocess.run(["doxygen", str(Path(app.confdir) / "Doxyfile")], cwd=root, env=env,
                              capture_output=True, text=True)
    except FileNotFoundError:
        raise ExtensionError("doxygen not found: install it (bash scripts/docs.sh does: apt-get install doxygen)")
    if proc.returncode != 0:
        raise ExtensionError(f"doxygen failed (exit status {proc.returncode}): {proc.stderr.strip()}")
    for line in proc.stderr.splitlines():
        if line.strip():
            logger.warning("doxygen: %s", line.strip())


def setup(app: Sphinx) -> dict:
    app.connect("builder-inited", _run_doxygen)
    app.connect("source-read", _source_read)
    _setup_directives(app)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}


# ---- the opening comment of a header (its equations), as a literal block --------------------------
from docutils import nodes  # noqa: E402
from sphinx.util.docutils import SphinxDirective  # noqa: E402


def header_intro(path: Path) -> str:
    """The comment a header opens with: its leading ``//`` lines, or its leading ``/* ... */`` block."""
    lines = path.read_text(encoding="utf-8").splitlines()
    out: list[str] = []
    if lines and lines[0].startswith("/*"):
        for line in lines:
            end = "*/" in line
            line = line.replace("/*", "", 1) if not out else line
            line = line.split("*/")[0]
            s = line.strip()
            out.append(s[2:] if s.startswith("* ") else ("" if s == "*" else s))
            if end:
                break
    else:
        for line in lines:
            if not line.startswith("//"):
                break
            out.append(line[3:] if line.startswith("// ") else line[2:])
    while out and not out[0].strip():
        out.pop(0)
    while out and not out[-1].strip():
        out.pop()
    return "\n".join(out)


class HeaderIntro(SphinxDirective):
    """``{fj-header-intro} plant.hpp``: the opening comment of cpp/include/flexjoint/<file>."""
    required_arguments = 1

    def run(self):
        path = Path(self.env.app.confdir).parent / "cpp" / "include" / "flexjoint" / self.arguments[0]
        if not path.is_file():
            raise self.error(f"fj-header-intro: no header {path}")
        self.env.note_dependency(str(path))
        text = header_intro(path)
        if not text:
            raise self.error(f"fj-header-intro: {path.name} opens with no comment")
        block = nodes.literal_block(text, text)
        block["language"] = "text"
        return [block]


def _setup_directives(app: Sphinx) -> None:
    app.add_directive("fj-header-intro", HeaderIntro)


# ---- the C++ reference: every header, its opening comment, what it declares (from the Doxygen XML) --
CPP_ORDER = ["plant.hpp", "params.hpp", "canonical.hpp", "kfilters.hpp", "adsc.hpp", "baselines.hpp", "lowpass.hpp",
             "lqg.hpp", "aof.hpp", "dob.hpp", "estimator.hpp", "controller.hpp", "controller_config.hpp",
             "closed_loop.hpp", "sim_config.hpp", "measurement.hpp", "reference.hpp", "trajectory.hpp",
             "signals.hpp", "status.hpp", "flags.hpp", "validation.hpp", "types.hpp", "eigen.hpp", "expm.hpp",
             "export.hpp", "version.hpp", "flexjoint.hpp"]


def cpp_declarations(xml_dir: Path) -> dict[str, list[tuple[str, str]]]:
    """{header file name: [(directive, qualified name)]}: the classes and structs of namespace flexjoint
    (not flexjoint::detail, not nested ones) and its enums, typedefs, variables and the functions that
    are not overloaded, by the header that declares them."""
    import xml.etree.ElementTree as ET
    out: dict[str, list[tuple[str, str]]] = {}
    index = ET.parse(xml_dir / "index.xml").getroot()
    for c in index.findall("compound"):
        name = c.find("name").text
        if c.get("kind") in ("class", "struct") and name.startswith("flexjoint::") and name.count("::") == 1:
            d = ET.parse(xml_dir / f"{c.get('refid')}.xml").getroot().find("compounddef")
            header = Path(d.find("location").get("file")).name
            out.setdefault(header, []).append(("doxygen" + c.get("kind"), name))
    ns = ET.parse(xml_dir / "namespaceflexjoint.xml").getroot().find("compounddef")
    members = [m for s in ns.findall("sectiondef") for m in s.findall("memberdef")]
    names = [m.find("name").text for m in members]
    for m in members:
        kind, name = m.get("kind"), m.find("name").text
        if kind not in ("enum", "typedef", "variable", "function") or (kind == "function" and names.count(name) > 1):
            continue
        header = Path(m.find("location").get("file")).name
        out.setdefault(header, []).append(("doxygen" + kind, "flexjoint::" + name))
    return out


def cpp_reference(app: Sphinx) -> str:
    root = Path(app.confdir).parent / "cpp" / "include" / "flexjoint"
    headers = sorted(p.name for p in root.glob("*.hpp"))
    missing = sorted(set(headers) - set(CPP_ORDER))
    if missing:
        raise ExtensionError(f"docs/_ext/flexjoint_docs.py: CPP_ORDER does not list {', '.join(missing)}")
    decls = cpp_declarations(Path(app.config.breathe_projects["flexjoint"]))
    parts = []
    for h in (h for h in CPP_ORDER if h in headers):
        first = header_intro(root / h).splitlines()[0]
        title = first.split(":", 1)[1].strip() if first.startswith("flexjoint:") else first
        parts += [f"## `{h}`", "", f"{title}", "", f"```{{fj-header-intro}} {h}", "```", ""]
        for directive, name in decls.get(h, []):
            opts = [":members:"] if directive in ("doxygenclass", "doxygenstruct") else []
            parts += [f"```{{{directive}}} {name}", *opts, "```", ""]
    return "\n".join(parts)
