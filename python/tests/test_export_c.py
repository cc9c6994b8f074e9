"""`flexjoint export-c` (issue 23 item 2): for every kind, a C99 program built from the exported header
(-std=c99 -Wall -Wextra -Werror -pedantic) steps a logged run bit-identically to
`Controller(config).replay` of the same log; the CLI's bad inputs exit 2 with one line."""
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import flexjoint
from flexjoint import _lib
from flexjoint.config import Config
from flexjoint.controller import Controller
from flexjoint.integrations import export_c as ex
from flexjoint.plant import Plant

ROOT = Path(__file__).resolve().parents[2]
INCLUDE = ROOT / "cpp" / "include"
CC = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")

RANGES = {"I": [0.65, 1.35], "J": [0.65, 1.35], "K": [26.0, 54.0], "Mgl": [3.25, 6.75]}  # +-35 % of the paper's
# The shipped configurations and a default one per remaining kind (noise and a torque limit on).
KINDS = {
    "hardware": "hardware",
    "lqg": "lqg",
    "recommended": "recommended",
    "backstepping": {"controller": {"kind": "backstepping"}},
    "dsc": {"controller": {"kind": "dsc", "filter_time_constants": [0.005] * 3}},
    "dob": {"controller": {"kind": "dob", "torque_limit": 4.0, "parameter_ranges": RANGES},
            "plant": {"measurement_noise_std": 1e-4}},
    "aof": {"controller": {"kind": "aof", "torque_limit": 12.0, "parameter_ranges": RANGES},
            "plant": {"measurement_noise_std": 1e-4}},
}
N = 7000  # 7 s at 1 ms: past the aof's identification window (3 s), the lqg's integrator settles

PROGRAM = r"""
#include <stdio.h>
#include <stdlib.h>
#include "joint.h"

static unsigned char mem[FJ_CTRL_STORAGE_BYTES] __attribute__((aligned(FJ_CTRL_STORAGE_ALIGN)));

int main(int argc, char** argv) {
    fj_ctrl* ctrl = NULL;
    char err[256] = "";
    FILE* in;
    FILE* out;
    double row[10];
    long n = 0;
    if (argc != 3) return 64;
    if (joint_init(mem, sizeof mem, &ctrl, err, sizeof err) != FJ_OK) {
        fprintf(stderr, "init: %s\n", err);
        return 1;
    }
    in = fopen(argv[1], "rb");
    out = fopen(argv[2], "wb");
    if (in == NULL || out == NULL) return 2;
    while (fread(row, sizeof(double), 10, in) == 10) {
        fj_ctrl_input ci;
        fj_ctrl_output co;
        int32_t s;
        int i;
        ci.y = row[0];
        ci.y_motor = row[0];
        for (i = 0; i < 4; ++i) ci.x[i] = row[1 + i];
        for (i = 0; i < 5; ++i) ci.y_ref[i] = row[5 + i];
        s = fj_ctrl_step(ctrl, &ci, sizeof ci, &co, sizeof co);
        if (s < 0) {
            fprintf(stderr, "step %ld: %d %s\n", n, (int)s, fj_ctrl_last_error(ctrl));
            return 3;
        }
        fwrite(&co.u, sizeof(double), 1, out);
        ++n;
    }
    fclose(in);
    fclose(out);
    fj_ctrl_destroy(ctrl);
    printf("%ld\n", n);
    return 0;
}
"""


def _log(cfg: Config):
    """A closed loop of the configuration's controller on its plant (sines, a larger move after 3 s
    where a torque limit is set),
    then faults written into the log: a dropout, a long gap, a jump."""
    t = np.arange(N) * cfg.data["simulation"]["dt"]
    w = 2.0
    limited = math.isfinite(cfg.data["controller"].get("torque_limit") or math.inf)
    amp = np.where((t >= 3.0) & limited, 1.2, 0.4)  # a larger move where a limit is set: saturation
    ref = np.stack([amp * w ** m * np.sin(w * t + m * math.pi / 2) for m in range(5)], axis=1)
    y = np.empty(N)
    x = np.empty((N, 4))
    with Controller(cfg) as ctrl, Plant(cfg) as plant:
        u = 0.0
        for k in range(N):
            try:
                r = plant.run([u])
                x[k], y[k] = r.x[0], r.y[0]
            except flexjoint.FlexjointError:  # the loop diverged: a NaN reading, the plant starts again
                x[k], y[k] = np.nan, np.nan
                plant.reset()
            if ctrl.reads_full_state:
                u = ctrl.step_state(x[k], ref[k])
            else:
                u = ctrl.step(y[k], *ref[k])
    y[1500:1502] = np.nan
    x[1500:1502, 0] = np.nan
    y[4000:4200] = np.nan
    x[4000:4200, 0] = np.nan
    y[2500] += 0.5
    x[2500, 0] += 0.5
    return y, x, ref


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    if CC is None:
        pytest.skip("no C compiler on PATH (cc, gcc, clang)")
    return tmp_path_factory.mktemp("export_c")


@pytest.mark.parametrize("label", sorted(KINDS))
def test_exported_header_steps_bit_identically_to_replay(built, label):
    config = KINDS[label]
    cfg = Config.load(config) if isinstance(config, str) else Config(config)
    d = built / label
    d.mkdir()
    header = d / "joint.h"
    if isinstance(config, str):  # the shipped ones through the command line
        r = _cli(config, "--out", str(header), "--name", "joint")
        assert r.returncode == 0, r.stderr
    else:
        ex.export_c(config, header, name="joint")
    text = header.read_text()
    assert "static const fj_config joint_config" in text and "0x1." in text
    (d / "main.c").write_text(PROGRAM)
    lib = Path(_lib.LIBRARY_PATH)
    exe = d / "prog"
    cc = subprocess.run([CC, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-I", str(INCLUDE), "-I", str(d),
                         str(d / "main.c"), "-o", str(exe), str(lib), f"-Wl,-rpath,{lib.parent}", "-lm"],
                        capture_output=True, text=True)
    assert cc.returncode == 0, cc.stderr
    y, x, ref = _log(cfg)
    rows = np.column_stack([y, x, ref]).astype(np.float64)
    (d / "log.bin").write_bytes(rows.tobytes())
    run = subprocess.run([str(exe), str(d / "log.bin"), str(d / "u.bin")], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    u_c = np.fromfile(d / "u.bin", dtype=np.float64)
    with Controller(cfg) as ctrl:
        if ctrl.reads_full_state:
            rep = ctrl.replay_state(x, ref)
        else:
            rep = ctrl.replay(y, *ref.T)
    assert u_c.size == N
    assert np.array_equal(u_c, rep["u"]), f"first difference at {np.flatnonzero(u_c != rep['u'])[:5]}"
    # the log exercised the controller: rejections, a varying u, (where limited) saturation
    assert np.sum(rep["status"] == _lib.MEASUREMENT_REJECTED) >= 100
    assert np.all(np.isfinite(u_c)) and np.ptp(u_c) > 0.1
    limit = cfg.data["controller"].get("torque_limit")
    if isinstance(limit, (int, float)) and math.isfinite(limit):
        assert np.any(rep["flags"] & _lib.FLAG_SATURATED), "the torque limit was never reached"


def test_the_header_values_are_exact():
    for v in (math.pi, -0.0, 5e-324, 1.7976931348623157e308, 1e-3):
        assert float.fromhex(ex.c_double(v)) == v and math.copysign(1, float.fromhex(ex.c_double(v))) == \
            math.copysign(1, v)
    assert ex.c_double(math.inf) == "HUGE_VAL" and ex.c_double(-math.inf) == "-HUGE_VAL"


def test_export_data_is_exactly_the_controllers():
    cfg, c_cfg, data, ints, kind = ex.controller_data("lqg")
    assert kind == "lqg" and ints[0] == 0x666a6578 and ints[2] == _lib.CONTROLLER_KINDS["lqg"]
    assert ints[4] == data.size and ints[5] == ints.size and data[0] == cfg.data["simulation"]["dt"]


def _cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "flexjoint", "export-c", *args], capture_output=True, text=True,
                          cwd=cwd)


@pytest.mark.parametrize("case", ["missing", "bad-key", "unwritable", "suffix", "name"])
def test_cli_bad_input_is_exit_2_and_one_line(tmp_path, case):
    good = str(tmp_path / "j.h")
    args = {"missing": [str(tmp_path / "nope.toml"), "--out", good],
            "bad-key": ["lqg", "--set", "controller.no_such_key=1", "--out", good],
            "unwritable": ["lqg", "--out", str(tmp_path / "no" / "dir" / "j.h")],
            "suffix": ["lqg", "--out", str(tmp_path / "j.txt")],
            "name": ["lqg", "--out", good, "--name", "9lives"]}[case]
    r = _cli(*args)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert not Path(good).exists()


def test_cli_writes_and_names(tmp_path):
    r = _cli("lqg", "--out", str(tmp_path / "my-joint.h"))
    assert r.returncode == 0, r.stderr
    text = (tmp_path / "my-joint.h").read_text()
    assert "my_joint_init" in text and "#ifndef MY_JOINT_H" in text
    assert flexjoint.export_c is ex.export_c


def test_headers_compile_warning_free_as_c99_with_every_compiler_found(tmp_path):
    compilers = sorted({p for p in (shutil.which(c) for c in ("gcc", "clang", "clang-14", "clang-15", "cc")) if p})
    if not compilers:
        pytest.skip("no C compiler on PATH")
    includes = []
    for name in ("hardware", "lqg", "recommended"):
        ex.export_c(name, tmp_path / f"{name}.h")
        includes.append(f'#include "{name}.h"')
    (tmp_path / "t.c").write_text("\n".join(includes) + "\nint main(void) { return 0; }\n")
    for cc in compilers:
        r = subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-I", str(INCLUDE), "-I",
                            str(tmp_path), "-c", str(tmp_path / "t.c"), "-o", str(tmp_path / "t.o")],
                           capture_output=True, text=True)
        assert r.returncode == 0, f"{cc}: {r.stderr}"
