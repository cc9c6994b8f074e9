"""Sphinx configuration of the flexjoint documentation site (bash scripts/docs.sh builds it).

The guides are the Markdown files of this directory (myst-parser); the C and C++ API reference is
Doxygen XML of cpp/include/flexjoint/ rendered by breathe (doxygen runs at the start of every build,
_ext/flexjoint_docs.py); the Python API reference is autodoc of the package in python/, imported
against a built library (FLEXJOINT_LIBRARY, as the tests do: no mock). The key, status, flag and
output tables are generated from that library's tables (fj_key_at, fj_status_at, fj_flag_at,
fj_output_at) while the site is built. The gallery (docs/gallery/, generated, git-ignored) is
sphinx-gallery's rendering of the scripts in examples/gallery/, each run while the site is built
against the same library; docs/check_site.py checks that every one produced its page and a figure.
"""
import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(ROOT / "python"))
sys.path.insert(0, str(DOCS / "_ext"))

if not os.environ.get("FLEXJOINT_LIBRARY"):
    built = ROOT / "build" / "docs" / "cmake" / "libflexjoint.so"  # scripts/docs.sh builds it there
    if built.exists():
        os.environ["FLEXJOINT_LIBRARY"] = str(built)

import flexjoint  # noqa: E402  (the real library: an import error stops the build here, in its own words)

project = "flexjoint"
author = "the flexjoint developers"
copyright = "2026, the flexjoint developers"
release = flexjoint.__version__
version = release

extensions = [
    "myst_parser",
    "breathe",
    "sphinx.ext.autodoc",
    "flexjoint_docs",
    "sphinx_gallery.gen_gallery",
]

# The gallery: every examples/gallery/plot_*.py runs at each build (scripts/docs.sh removes docs/gallery
# first, so nothing is taken from an earlier build); an example that raises fails the build. Its output
# (rst, figures, the scripts for download) goes to docs/gallery, git-ignored: no tracked file is written.
sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples" / "gallery"),
    "gallery_dirs": str(DOCS / "gallery"),
    "filename_pattern": r"/plot_",
    "ignore_pattern": r"__init__\.py",
    "within_subsection_order": "FileNameSortKey",
    "abort_on_example_error": True,
    "only_warn_on_example_error": False,
    "download_all_examples": False,
    "write_computation_times": False,   # no sg_execution_times.rst in docs/
    "backreferences_dir": None,
    "show_memory": False,
    "reset_modules": ("matplotlib",),
    "capture_repr": (),
}

source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
exclude_patterns = ["_build", "_generated", "Doxyfile", "figures/README*", "gallery/*.ipynb", "gallery/*.py",
                    "gallery/*.zip", "gallery/*.json"]
myst_heading_anchors = 3
myst_enable_extensions = ["colon_fence"]
# The guides name their files as code (`docs/keys.md`); links between them are checked by Sphinx
# (myst: a missing target is a warning, so an error under -W).

# No typographic quotes: q1' is a derivative and "none" a TOML string, in the tables as in the text.
smartquotes = False

html_theme = "furo"
html_title = f"flexjoint {release}"
html_static_path = []

# Doxygen XML (written by flexjoint_docs at builder-inited into this directory).
DOXYGEN_OUT = Path(os.environ.get("FJ_DOXYGEN_OUT", ROOT / "build" / "docs" / "doxygen"))
breathe_projects = {"flexjoint": str(DOXYGEN_OUT / "xml")}
breathe_default_project = "flexjoint"
breathe_domain_by_extension = {"h": "c", "hpp": "cpp"}
breathe_default_members = ()
breathe_show_include = False

autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": True}

nitpicky = True
# Types that no page of this site declares (the C standard library's, Eigen's, the STL's, NumPy's):
# references to them cannot resolve, and are not broken links of the site.
nitpick_ignore = [
    ("c:identifier", t) for t in ("int32_t", "uint32_t", "int64_t", "uint64_t", "size_t", "uint8_t", "FJ_API")
] + [
    ("cpp:identifier", t) for t in ("int32_t", "uint32_t", "int64_t", "uint64_t", "size_t", "uint8_t",
                                    "std", "Eigen", "Scalar", "N", "Rows", "Cols")
]
nitpick_ignore_regex = [
    (r"cpp:identifier", r"(std|Eigen)::.*"),
    # Eigen's static constructors in default member initializers (Vec4::Zero(), Mat5::Identity()).
    (r"cpp:identifier", r".*::(Zero|Ones|Identity|Constant)"),
    # flexjoint::detail is the implementation (not rendered): members of the public classes name it.
    (r"cpp:identifier", r"detail(::.*)?"),
    # Names the C++ domain cannot resolve from breathe's output although the page declares them: the
    # enclosing namespace of a qualified name, template parameters (S, Scalar, N, Sink) and the class-local
    # Eigen aliases of the templates (VecN, MatN, Vec4S, Vec6S, Segment).
    (r"cpp:identifier", r"(flexjoint|S|Scalar|N|Sink|VecN|MatN|Vec\dS|Mat\dS|Mat\d\dS|Segment)"),
    (r"cpp:identifier", r"(Status|KFilterInit|DobSensor|ControllerKind|ReferenceKind|DisturbanceKind)::\w+"),
    (r"py:class", r"(numpy|np|pathlib|os|ctypes|collections\.abc|typing|argparse)\..*"),
    (r"py:class", r"flexjoint\._lib\..*"),  # the private ctypes layer is not documented
    (r"py:class", r"(Mapping|Iterable|Sequence|Callable|Path|ndarray|optional|array_like|array-like)"),
]
