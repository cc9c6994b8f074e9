#!/usr/bin/env python3
"""The Cortex-M4F cost gate of the C library images (issue 23 item 4, the part that exists: the double
C library `flexjoint::firmware` per kind; the float builds of every kind do not exist yet).

scripts/ci/fw_link_check.sh runs each fj_fw_capi_<kind>.elf on QEMU mps2-an386 under -icount; the image
prints a line

    cost kind=aof icount=yes insns_init=... insns_init_exported=... insns_step_mean=... insns_step_max=...
         own_stack_init=... own_stack_init_exported=... own_stack_step=... export=235+17 u_differ=0 ...

(fw_capi_main.c: instructions from SysTick under -icount, calibrated in the run; the stack each call adds)
and size.txt has the image's text. This script compares them with the checked-in baseline
firmware/cortex-m/costs.json and fails when a figure of a measured kind grows by more than 20 % (a
figure that shrinks by more than 20 % is reported: update the baseline with --write-baseline to keep
the gate tight). --markdown prints the baseline as the table of docs/cortex-m.md (pytest
test_docs_site checks that the docs hold it).

    python3 scripts/ci/fw_costs.py --check build/cortex-m-link-gnu++17 [more dirs]
    python3 scripts/ci/fw_costs.py --write-baseline DIR [DIR ...]      (merges the kinds measured)
    python3 scripts/ci/fw_costs.py --markdown
"""
from __future__ import annotations

import argparse
import json
import pathlib
import re
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]
BASELINE = ROOT / "firmware" / "cortex-m" / "costs.json"
GROWTH = 1.20
FIGURES = ("text", "insns_init", "insns_init_exported", "insns_step_mean", "insns_step_max",
           "own_stack_init", "own_stack_init_exported", "own_stack_step")
KINDS = ("backstepping", "dsc", "adsc", "aof", "lqg", "dob")


def measure(dirs: list[str]) -> dict:
    """{dialect: {kind: {figure: value}}} from fw_link_check.sh output directories (<prefix>-<dialect>)."""
    out: dict = {}
    for d in map(pathlib.Path, dirs):
        dialect = d.name.rsplit("-", 1)[-1]
        sizes = {}
        size_txt = d / "size.txt"
        if size_txt.exists():
            for line in size_txt.read_text().splitlines():
                f = line.split()
                if len(f) >= 4 and f[0].startswith("capi-"):
                    sizes[f[0][5:]] = int(f[3])
        for q in sorted(d.glob("qemu-capi-*.txt")):
            kind = q.stem[len("qemu-capi-"):]
            line = next((l for l in q.read_text().splitlines() if l.startswith("cost ")), None)
            if line is None:
                raise SystemExit(f"fw_costs: {q}: no cost line (an image of an older fw_capi_main.c?)")
            kv = dict(re.findall(r"(\w+)=(\S+)", line))
            if kv.get("icount") != "yes":
                raise SystemExit(f"fw_costs: {q}: run without -icount: the instruction counts are not measured")
            if kv.get("u_differ") != "0":
                raise SystemExit(f"fw_costs: {q}: the exported twin's u differs ({kv.get('u_differ')} steps)")
            row = {k: round(float(kv[k])) for k in FIGURES if k in kv}
            if kind in sizes:
                row["text"] = sizes[kind]
            missing = [k for k in FIGURES if k not in row]
            if missing:
                raise SystemExit(f"fw_costs: {q}: missing {', '.join(missing)}")
            out.setdefault(dialect, {})[kind] = row
    return out


def check(measured: dict, baseline: dict) -> int:
    bad = 0
    for dialect, kinds in sorted(measured.items()):
        for kind, row in sorted(kinds.items()):
            base = baseline.get("images", {}).get(dialect, {}).get(kind)
            if base is None:
                print(f"fw_costs: FAIL {kind} ({dialect}): no baseline (add it: --write-baseline)")
                bad += 1
                continue
            for k in FIGURES:
                new, old = row[k], base[k]
                ratio = new / old if old else float("inf") if new else 1.0
                tag = "ok"
                if ratio > GROWTH:
                    tag, bad = f"FAIL (+{100 * (ratio - 1):.0f} % > 20 %)", bad + 1
                elif ratio < 1.0 / GROWTH:
                    tag = f"shrank {100 * (1 - ratio):.0f} %: update the baseline"
                print(f"fw_costs: {kind:12s} {dialect:8s} {k:24s} {new:>10d} baseline {old:>10d}  {tag}")
    return bad


def markdown(baseline: dict) -> str:
    rows = ["| kind | text (B) | `fj_ctrl_init` instructions | stack (B) | `fj_ctrl_init_exported` instructions | "
            "stack (B) | `fj_ctrl_step` instructions mean / max | stack (B) |",
            "|---|---|---|---|---|---|---|---|"]
    for dialect, kinds in sorted(baseline.get("images", {}).items()):
        for kind in KINDS:
            r = kinds.get(kind)
            if r is None:
                continue
            rows.append(f"| {kind} ({dialect}) | {r['text']:,} | {r['insns_init']:,} | {r['own_stack_init']:,} | "
                        f"{r['insns_init_exported']:,} | {r['own_stack_init_exported']:,} | "
                        f"{r['insns_step_mean']:,} / {r['insns_step_max']:,} | {r['own_stack_step']:,} |")
    return "\n".join(rows) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--check", nargs="+", metavar="DIR")
    g.add_argument("--write-baseline", nargs="+", metavar="DIR")
    g.add_argument("--markdown", action="store_true")
    ap.add_argument("--baseline", type=pathlib.Path, default=BASELINE, help="default: firmware/cortex-m/costs.json")
    a = ap.parse_args(argv)
    path = a.baseline
    baseline = json.loads(path.read_text()) if path.exists() else {"images": {}}
    if a.markdown:
        sys.stdout.write(markdown(baseline))
        return 0
    measured = measure(a.check or a.write_baseline)
    if not measured:
        print("fw_costs: FAIL: no qemu-capi-*.txt in the given directories")
        return 1
    if a.write_baseline:
        for dialect, kinds in measured.items():
            baseline.setdefault("images", {}).setdefault(dialect, {}).update(kinds)
        baseline["about"] = ("Cortex-M4F (QEMU mps2-an386, -icount shift=6), GCC arm-none-eabi, the double C library "
                             "per kind (fj_fw_capi_<kind>.elf, fw_capi_main.c); scripts/ci/fw_costs.py")
        path.write_text(json.dumps(baseline, indent=1, sort_keys=True) + "\n")
        print(f"fw_costs: wrote {path}")
        return 0
    bad = check(measured, baseline)
    print(f"fw_costs: {'FAIL' if bad else 'PASS'}: {bad} figure(s) grew by more than 20 % or lack a baseline")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
