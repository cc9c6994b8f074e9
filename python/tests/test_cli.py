"""The command line, as a user runs it (a subprocess)."""
import json
import subprocess
import sys

import numpy as np


def cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "flexjoint", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=300)


def test_simulate_writes_npz_and_plot(tmp_path):
    out, png = tmp_path / "run.npz", tmp_path / "run.png"
    r = cli("simulate", "--set", "controller.kind=adsc", "--set", "controller.filter_time_constants=[0.005,0.005,0.005]",
            "--set", "controller.leakage=0", "--set", "simulation.duration=20", "--out", str(out), "--plot", str(png))
    assert r.returncode == 0, r.stderr
    d = np.load(out)
    for key in ("t", "x", "u", "y_ref", "z_hat", "z_hat_true_params", "theta_hat", "status", "diverged_at", "config"):
        assert key in d.files, key
    assert d["x"].shape == (20001, 4) and np.isnan(d["diverged_at"])
    assert json.loads(str(d["config"]))["controller"]["filter_time_constants"] == [0.005] * 3
    assert png.stat().st_size > 10_000
    assert "max |q1 - y_ref|" in r.stdout


def test_quoted_and_bare_strings_and_toml_file(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text('[simulation]\nduration = 1.0\n[controller]\nkind = "dsc"\nfilter_time_constants = [0.02, 0.02, 0.02]\n'
                   '[[plant_change]]\nt = 0.5\nMgl = 7.5\n')
    r = cli("simulate", "--config", str(cfg), "--set", 'controller.kind="backstepping"', "--print-config")
    assert r.returncode == 0, r.stderr
    assert '"kind": "backstepping"' in r.stdout and '"Mgl": 7.5' in r.stdout


def test_divergence_is_reported_not_a_crash(tmp_path):
    out = tmp_path / "d.npz"
    r = cli("simulate", "--set", "simulation.duration=3", "--out", str(out))
    assert r.returncode == 4, r.stderr  # the run stopped: exit 4 (documented), the npz is still written
    assert "STOPPED at t = 0.704 s: state non-finite" in r.stdout  # printed with %.6g, not 0.7040000000000001
    r = cli("simulate", "--set", "simulation.duration=3", "--allow-stop")
    assert r.returncode == 0, r.stderr
    d = np.load(out)
    assert 0 < float(d["diverged_at"]) < 3


def test_bad_configuration_exits_nonzero_naming_the_key(tmp_path):
    for args, key in ((["--set", "controller.kin=adsc"], "controller.kin"),
                      (["--set", "plant.K=-1"], "plant.K"),
                      (["--set", "controller.filter_time_constants=[0.0001,0.2,0.2]"], "filter_time_constants[0]"),
                      (["--set", "simulation.dt=abc"], "simulation.dt"),
                      (["--config", str(tmp_path / "missing.toml")], "missing.toml")):
        r = cli("simulate", *args)
        assert r.returncode != 0
        assert key in r.stderr, r.stderr
        assert "Traceback" not in r.stderr


def test_check_gains_explains_and_flags_instability():
    r = cli("check-gains")
    assert r.returncode == 3, r.stdout + r.stderr  # the printed design is linearly unstable
    assert "l1 >= b_M + 1/2 + kappa: 10 vs 40.5: FAILS" in r.stdout
    assert "UNSTABLE" in r.stdout
    r = cli("check-gains", "--set", "controller.filter_time_constants=[0.005,0.005,0.005]", "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["max_real_eigenvalue"] < 0 and 7.0 < d["tau_factor_margin"] < 8.0  # critical tau ~0.038 s
    r = cli("check-gains", "--set", "controller.kind=dsc", "--set", "controller.filter_time_constants=[0.2,0.2,0.2]")
    assert r.returncode == 3 and "UNSTABLE" in r.stdout


def test_missing_library_is_one_line_and_exit_status_2(tmp_path):
    """A package without its shared library (a source tree before the build): the command line says so
    in one line with exit status 2, no traceback; `import flexjoint` still raises ImportError."""
    import os
    import shutil
    from pathlib import Path
    import flexjoint
    src = Path(flexjoint.__file__).resolve().parent
    dst = tmp_path / "pkg" / "flexjoint"
    shutil.copytree(src, dst, ignore=shutil.ignore_patterns("*.so*", "*.dylib", "*.dll", "__pycache__"))
    env = {k: v for k, v in os.environ.items() if k not in ("FLEXJOINT_LIBRARY", "PYTHONPATH")}
    env["PYTHONPATH"] = str(tmp_path / "pkg")
    root = Path(__file__).resolve().parents[2]  # the checkout's tools/ (python -m tools.X from the root)
    for module in ("flexjoint", "tools.tune_hardware"):
        env_m = dict(env, PYTHONPATH=f"{tmp_path / 'pkg'}{os.pathsep}{root}") if module.startswith("tools.") else env
        r = subprocess.run([sys.executable, "-m", module, "--version"], capture_output=True, text=True, env=env_m,
                           cwd=tmp_path, timeout=60)
        assert r.returncode == 2, (module, r.stderr)
        assert "Traceback" not in r.stderr
        assert r.stderr.count("\n") == 1 and r.stderr.startswith("flexjoint: cannot load the shared library (tried ")
        assert str(dst) in r.stderr and "FLEXJOINT_LIBRARY" in r.stderr
    r = subprocess.run([sys.executable, "-c", "import flexjoint"], capture_output=True, text=True, env=env,
                       cwd=tmp_path, timeout=60)
    assert r.returncode == 1 and "ImportError: flexjoint: cannot load the shared library" in r.stderr
    for prelude in ("sys.argv = []", "del sys.argv"):  # an embedded interpreter: the ImportError, no IndexError
        r = subprocess.run([sys.executable, "-c", f"import sys; {prelude}; import flexjoint"], capture_output=True,
                           text=True, env=env, cwd=tmp_path, timeout=60)
        assert r.returncode == 1 and "ImportError: flexjoint: cannot load the shared library" in r.stderr, r.stderr
        assert "During handling" not in r.stderr, r.stderr  # not an IndexError raised while handling it
