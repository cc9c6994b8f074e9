"""The installed package is the runtime (issue 24 item 5): what users import and the shipped commands
need is in python/flexjoint; the NumPy mirrors and the continuous-time reference (python/tests/
verification), the tuning tools (tools/) and the benchmarks' harness (bench/harness.py) are not, and
no runtime module imports them. The developer commands still work from a checkout."""
import ast
import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import flexjoint

PKG = Path(flexjoint.__file__).resolve().parent
ROOT = Path(__file__).resolve().parents[2]

# Import names of the distributions pyproject.toml declares (dependencies and extras).
_DIST_TO_IMPORT = {"numpy": "numpy", "matplotlib": "matplotlib", "scipy": "scipy", "control": "control",
                   "mujoco": "mujoco", "fmpy": "fmpy", "pyarrow": "pyarrow", "tqdm": "tqdm",
                   "dask[distributed]": ("dask", "distributed"), "pytest": "pytest", "pytest-xdist": "xdist", "hypothesis": "hypothesis",
                   "atheris": "atheris", "sphinx": "sphinx", "breathe": "breathe", "furo": "furo",
                   "myst-parser": "myst_parser", "sphinx-gallery": "sphinx_gallery", "nfoursid": "nfoursid"}


def _declared_imports() -> set[str]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    reqs = list(project["dependencies"])
    for extra in project["optional-dependencies"].values():
        reqs += extra
    names = set()
    for req in reqs:
        dist = req.split(">")[0].split("=")[0].split("<")[0].strip()
        mapped = _DIST_TO_IMPORT[dist]  # a KeyError here: a new dependency, add its import name above
        names.update((mapped,) if isinstance(mapped, str) else mapped)
    return names


def _imports(path: Path, src: Path):
    """(line, module) of every import in the file, function-level ones included: the top-level name of an
    absolute import; a relative one resolved to its dotted name in the package ("flexjoint.x.y")."""
    tree = ast.parse(path.read_text(), filename=str(path))
    here = path.relative_to(src.parent).with_suffix("").parts  # ("flexjoint", "report", "theorem")
    package = here[:-1]  # what a relative import starts from (for an __init__.py: its own package)
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name.split(".")[0]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            yield node.lineno, node.module.split(".")[0]
        elif isinstance(node, ast.ImportFrom):
            base = package[:len(package) - (node.level - 1)] if node.level > 1 else package
            if node.module:
                yield node.lineno, ".".join((*base, node.module))
            else:  # from . import a, b: each name a module or a name of the package
                for alias in node.names:
                    yield node.lineno, ".".join((*base, alias.name)) + "?"


def _in_package(dotted: str, src: Path) -> bool:
    """Whether flexjoint.a.b is a module or package of the source tree (a trailing "?": or a name
    defined in the package it names)."""
    optional = dotted.endswith("?")
    parts = dotted.rstrip("?").split(".")[1:]
    path = src.joinpath(*parts)
    if path.with_suffix(".py").is_file() or (path / "__init__.py").is_file():
        return True
    return optional and (src.joinpath(*parts[:-1]) / "__init__.py").is_file()


def _source_package() -> Path:
    """The package's source (python/flexjoint of the checkout): what the wheel is built from."""
    return ROOT / "python" / "flexjoint"


def test_runtime_imports_only_itself_the_stdlib_and_declared_dependencies():
    """Every import of every module of the package, also the ones inside functions: the package, the
    standard library, or a dependency / extra of pyproject.toml. An import of `verification`, `tools`
    or the bench harness (which only resolve in a checkout) fails this test."""
    allowed = set(sys.stdlib_module_names) | _declared_imports() | {"flexjoint", "__future__"}
    src = _source_package()
    bad = []
    for path in sorted(src.rglob("*.py")):
        for line, mod in _imports(path, src):
            if "." in mod.rstrip("?") and not _in_package(mod, src):
                bad.append(f"{path.relative_to(ROOT)}:{line}: relative import of {mod.rstrip('?')!r}, not in the package")
            elif "." not in mod.rstrip("?") and mod not in allowed:
                bad.append(f"{path.relative_to(ROOT)}:{line}: import of {mod!r}")
    assert not bad, "runtime modules import what the installed package does not have:\n" + "\n".join(bad)



def test_only_lib_touches_ctypes():
    """One module owns ctypes (style: the loader, the prototypes and the calling helpers are in
    _lib.py): no other module of the package imports ctypes or uses NumPy's .ctypes bridge; they call
    _lib.array_ptr / struct_args / create / call_out."""
    src = _source_package()
    bad = []
    for path in sorted(src.rglob("*.py")):
        if path.name == "_lib.py" and path.parent == src:
            continue
        tree = ast.parse(path.read_text(), str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import) and any(a.name.split(".")[0] == "ctypes" for a in node.names):
                bad.append(f"{path.relative_to(ROOT)}:{node.lineno}: import ctypes")
            elif isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] == "ctypes":
                bad.append(f"{path.relative_to(ROOT)}:{node.lineno}: from ctypes import")
            elif isinstance(node, ast.Attribute) and node.attr == "ctypes":
                bad.append(f"{path.relative_to(ROOT)}:{node.lineno}: .ctypes (NumPy's ctypes bridge)")
    assert not bad, "ctypes outside _lib.py:\n" + "\n".join(bad)

_BLOCK_EXTRAS = """
import importlib.abc, sys
class _Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ("scipy", "matplotlib"):
            raise ModuleNotFoundError(f"No module named {name!r} (blocked by the test)", name=name)
        return None
sys.meta_path.insert(0, _Block())
"""


def test_import_and_simulate_need_only_numpy():
    """The runtime (import flexjoint, simulate, Controller, Plant, Trajectory) works with NumPy alone: the
    wheel's interop check installs it without SciPy and matplotlib. SciPy is imported inside the functions
    of designer / identify / report that use it, never at package import."""
    code = _BLOCK_EXTRAS + """
import flexjoint
r = flexjoint.simulate({"simulation": {"duration": 0.05}})
assert r.x.shape[0] == 51, r.x.shape
p = flexjoint.simulate_plant({"simulation": {"duration": 0.01}}, u=[0.0] * 10)
with flexjoint.Controller({}) as c:
    pass
print("ok", sorted(m for m in sys.modules if m.split(".")[0] in ("scipy", "matplotlib")))
"""
    r = _run(["-c", code], cwd=ROOT / "python" / "tests")
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "ok []", r.stdout


def _python_files(pkg: Path, name: str) -> list[Path]:
    """The Python sources of pkg/name (a module or a directory; a leftover __pycache__ does not count)."""
    path = pkg / name
    return [path] if path.is_file() else sorted(path.rglob("*.py")) if path.is_dir() else []


def test_the_tooling_is_outside_the_package():
    for gone in ("verification", "tools", "bench.py"):
        assert not _python_files(_source_package(), gone), f"python/flexjoint/{gone}: outside the package"
        # the package under test (installed or the source tree) has none of them either
        assert not _python_files(PKG, gone), f"{PKG / gone}: a stale installation? reinstall the package"
    assert (ROOT / "python" / "tests" / "verification" / "reference.py").is_file()
    assert (ROOT / "tools" / "tune_hardware.py").is_file()
    assert (ROOT / "bench" / "harness.py").is_file()


def _run(args, cwd, env=None):
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, cwd=cwd, env=env,
                          timeout=300)


def test_bench_runs_from_a_checkout():
    """flexjoint bench inside the checkout runs bench/harness.py (its usage names the command)."""
    for cwd in (ROOT, ROOT / "python" / "tests"):
        r = _run(["-m", "flexjoint", "bench", "--help"], cwd=cwd)
        assert r.returncode == 0, r.stderr
        assert r.stdout.startswith("usage: flexjoint bench") and "--quick" in r.stdout
    r = _run([str(ROOT / "bench" / "harness.py"), "--help"], cwd=ROOT)
    assert r.returncode == 0 and "--quick" in r.stdout, r.stderr


def test_bench_outside_a_checkout_is_one_line_and_exit_status_2(tmp_path):
    """The package alone (as installed, away from any checkout): flexjoint bench says where the tool is,
    in one line with exit status 2."""
    dst = tmp_path / "site" / "flexjoint"
    shutil.copytree(PKG, dst, ignore=shutil.ignore_patterns("__pycache__"))  # the library too, if inside
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = str(tmp_path / "site")
    work = tmp_path / "elsewhere"
    work.mkdir()
    r = _run(["-m", "flexjoint", "bench", "--help"], cwd=work, env=env)
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert "Traceback" not in r.stderr and r.stderr.count("\n") == 1
    assert "developer tool of the source checkout (bench/harness.py)" in r.stderr
    # ... while the runtime commands work from that copy
    r = _run(["-m", "flexjoint", "check-gains", "lqg"], cwd=work, env=env)
    assert r.returncode == 0, r.stderr
    r = _run(["-m", "flexjoint", "check-gains"], cwd=work, env=env)  # the paper's ADSC: linearized, unstable
    assert r.returncode == 3 and "UNSTABLE" in r.stdout, r.stderr


def test_tools_run_from_the_repository_root():
    r = _run(["-m", "tools.tune_hardware", "--help"], cwd=ROOT)
    assert r.returncode == 0 and "evaluate" in r.stdout, r.stderr
    r = _run(["-m", "tools.tune_recommended", "--help"], cwd=ROOT)
    assert r.returncode == 0 and "evaluate" in r.stdout, r.stderr
