"""The Cortex-M4F cost gate (scripts/ci/fw_costs.py, run by scripts/ci/fw_link_check.sh after the QEMU
runs): it reads the C library images' cost lines, fails on more than 20 % growth against the baseline
firmware/cortex-m/costs.json, refuses a run without -icount or with an exported twin that differs, and
docs/cortex-m.md holds the baseline's table. Synthetic run directories: no cross build here."""
import importlib.util
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
spec = importlib.util.spec_from_file_location("fw_costs", ROOT / "scripts" / "ci" / "fw_costs.py")
fw_costs = importlib.util.module_from_spec(spec)
spec.loader.exec_module(fw_costs)

ROW = dict(text=172288, insns_init=17008266, insns_init_exported=31863, insns_step_mean=62003, insns_step_max=63256,
           own_stack_init=43664, own_stack_init_exported=2788, own_stack_step=2440)


def _run_dir(tmp_path, scale=1.0, icount="yes", differ=0, name="link-gnu++17"):
    d = tmp_path / name
    d.mkdir()
    r = {k: round(v * scale) for k, v in ROW.items()}
    (d / "size.txt").write_text(f"capi-aof          gnu++17  text  {r['text']} data   104 bss  93536\n")
    (d / "qemu-capi-aof.txt").write_text(
        "fjfw C library kind=aof\n"
        f"cost kind=aof icount={icount} insns_init={r['insns_init']} insns_init_exported={r['insns_init_exported']} "
        f"insns_step_mean={r['insns_step_mean']} insns_step_max={r['insns_step_max']} "
        f"own_stack_init={r['own_stack_init']} own_stack_init_exported={r['own_stack_init_exported']} "
        f"own_stack_step={r['own_stack_step']} export=235+17 u_differ={differ} ticks_per_insn=1.6000\n"
        "PASS C library kind aof without heap or exceptions\n")
    return d


def _baseline(tmp_path):
    b = tmp_path / "costs.json"
    b.write_text(json.dumps({"images": {"gnu++17": {"aof": ROW}}}))
    return b


def test_growth_within_20_percent_passes_and_beyond_fails(tmp_path, capsys):
    b = _baseline(tmp_path)
    assert fw_costs.main(["--check", str(_run_dir(tmp_path, 1.15, name="a-gnu++17")), "--baseline", str(b)]) == 0
    assert fw_costs.main(["--check", str(_run_dir(tmp_path, 1.25, name="b-gnu++17")), "--baseline", str(b)]) == 1
    out = capsys.readouterr().out
    assert "FAIL (+25 % > 20 %)" in out and "insns_step_max" in out


def test_a_kind_without_baseline_fails_and_write_baseline_adds_it(tmp_path):
    b = tmp_path / "costs.json"
    d = _run_dir(tmp_path)
    assert fw_costs.main(["--check", str(d), "--baseline", str(b)]) == 1
    assert fw_costs.main(["--write-baseline", str(d), "--baseline", str(b)]) == 0
    assert json.loads(b.read_text())["images"]["gnu++17"]["aof"] == ROW
    assert fw_costs.main(["--check", str(d), "--baseline", str(b)]) == 0


@pytest.mark.parametrize("kw, words", [({"icount": "no"}, "without -icount"), ({"differ": 3}, "twin's u differs")])
def test_a_run_that_measured_nothing_is_refused(tmp_path, kw, words):
    with pytest.raises(SystemExit, match=words):
        fw_costs.main(["--check", str(_run_dir(tmp_path, **kw)), "--baseline", str(_baseline(tmp_path))])


def test_the_baseline_covers_every_kind_and_the_docs_hold_its_table(capsys):
    base = json.loads(fw_costs.BASELINE.read_text())
    assert set(base["images"]["gnu++17"]) == set(fw_costs.KINDS)
    assert fw_costs.main(["--markdown"]) == 0
    table = capsys.readouterr().out
    docs = (ROOT / "docs" / "cortex-m.md").read_text()
    assert table in docs, "docs/cortex-m.md: paste `python3 scripts/ci/fw_costs.py --markdown` (the baseline changed)"
