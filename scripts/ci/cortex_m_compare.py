#!/usr/bin/env python3
"""Compare the Cortex-M4F firmware run (QEMU) with the host builds of the same
program (scripts/ci/cortex_m.sh). Every number is parsed from the programs'
output (IEEE-754 bits in hex, exact). Exit 1 when the target did not run to
the end, does not track within 0.01 rad for t >= 3 s, emitted a non-finite
torque, or its q1 trajectory is 0.01 rad or more from the double build's."""
import argparse
import json
import struct
import sys

TRACK_LIMIT = 0.01  # rad, after the 3 s transient (fw_loop.hpp kTrackLimit)


def bits(h):
    return struct.unpack(">d", bytes.fromhex(h))[0]


def parse(path):
    trace, result, stack, extra = {}, None, None, {}
    try:
        with open(path, encoding="ascii", errors="replace") as f:
            lines = f.read().splitlines()
    except OSError as e:
        return {"error": str(e), "trace": {}, "result": None, "stack": None, "extra": {}}
    for line in lines:
        p = line.split()
        if len(p) == 4 and p[0] == "trace":
            trace[int(p[1])] = (bits(p[2]), bits(p[3]))
        elif p and p[0] == "result":
            kv = dict(x.split("=", 1) for x in p[1:])
            result = {
                "status": int(kv["status"]),
                "steps": int(kv["steps"]),
                "nonfinite": int(kv["nonfinite"]),
                "saturated": int(kv["saturated"]),
                "max_err_after_3s": bits(kv["max_err_bits"]),
                "rms_err_after_3s": bits(kv["rms_err_bits"]),
                "max_abs_u": bits(kv["max_u_bits"]),
                "q1_end": bits(kv["q1_end_bits"]),
                "tracks": kv["tracks"] == "1",
            }
        elif line.startswith("stack_high_water="):
            stack = int(line.split("=", 1)[1])
        elif line.startswith(("stack_high_water_steps=", "controller_bytes=")):
            k, v = line.split("=", 1)
            extra[k] = int(v)
    return {"trace": trace, "result": result, "stack": stack, "extra": extra}


def distance(a, b, t_from=0.0):
    keys = sorted(k for k in a if k in b and k * 1e-3 >= t_from - 1e-9)
    if not keys:
        return None
    return {
        "samples": len(keys),
        "max_abs_dq1": max(abs(a[k][0] - b[k][0]) for k in keys),
        "max_abs_du": max(abs(a[k][1] - b[k][1]) for k in keys),
        "rms_du": (sum((a[k][1] - b[k][1]) ** 2 for k in keys) / len(keys)) ** 0.5,
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--qemu-status", type=int, required=True)
    ap.add_argument("--target", required=True)
    ap.add_argument("--host-double", required=True)
    ap.add_argument("--host-float", required=True)
    ap.add_argument("--size")
    ap.add_argument("--stack")
    ap.add_argument("--json")
    a = ap.parse_args()

    tgt, hd, hf = parse(a.target), parse(a.host_double), parse(a.host_float)
    report = {"qemu_exit_status": a.qemu_status, "target": tgt["result"], "host_double": hd["result"],
              "host_float": hf["result"], "target_stack_high_water_bytes": tgt["stack"],
              "target_stack_high_water_steps_bytes": tgt["extra"].get("stack_high_water_steps"),
              "target_controller_object_bytes": tgt["extra"].get("controller_bytes")}
    report["target_vs_host_double"] = distance(tgt["trace"], hd["trace"])
    report["target_vs_host_double_after_3s"] = distance(tgt["trace"], hd["trace"], 3.0)
    report["target_vs_host_float"] = distance(tgt["trace"], hf["trace"])
    report["host_float_vs_host_double"] = distance(hf["trace"], hd["trace"])
    if a.size:
        with open(a.size) as f:
            rows = f.read().split("\n")
        v = rows[1].split()
        report["size"] = {"text": int(v[0]), "data": int(v[1]), "bss": int(v[2])}
    if a.stack:
        with open(a.stack) as f:
            first = f.readline().rstrip("\n").split("\t")
        report["worst_static_frame"] = {"function": first[0], "bytes": int(first[1]), "kind": first[2]}

    fails = []
    r = tgt["result"]
    if a.qemu_status != 0:
        fails.append(f"qemu exit status {a.qemu_status} (timeout 124, firmware failure 1)")
    if r is None:
        fails.append("the firmware printed no result line")
    else:
        if r["steps"] != 10000:
            fails.append(f"the firmware ran {r['steps']} of 10000 steps")
        if r["nonfinite"]:
            fails.append(f"{r['nonfinite']} non-finite samples")
        if not r["max_err_after_3s"] < TRACK_LIMIT:
            fails.append(f"max |q1 - y_d| for t >= 3 s = {r['max_err_after_3s']:.4g} rad >= {TRACK_LIMIT}")
    d = report["target_vs_host_double"]
    if d is None or d["samples"] != 1000:
        fails.append("target and host-double traces do not line up (1000 samples expected)")
    elif not d["max_abs_dq1"] < TRACK_LIMIT:
        fails.append(f"target q1 is {d['max_abs_dq1']:.3g} rad from the double build (limit {TRACK_LIMIT})")

    def fmt(x):
        return "n/a" if x is None else f"{x:.3g}"

    for name, res in (("cortex-m4f float (qemu)", r), ("host double", hd["result"]), ("host float", hf["result"])):
        if res:
            print(f"{name:24s} max|q1-yd| t>=3s {fmt(res['max_err_after_3s'])} rad, rms {fmt(res['rms_err_after_3s'])}, "
                  f"max|u| {fmt(res['max_abs_u'])} N m, saturated {res['saturated']}, tracks {res['tracks']}")
    for key in ("target_vs_host_double", "target_vs_host_double_after_3s", "target_vs_host_float",
                "host_float_vs_host_double"):
        v = report[key]
        if v:
            print(f"{key:32s} max|dq1| {v['max_abs_dq1']:.3g} rad, max|du| {v['max_abs_du']:.3g} N m, "
                  f"rms du {v['rms_du']:.3g} N m ({v['samples']} samples)")
    if tgt["stack"] is not None:
        print(f"target stack high-water {tgt['stack']} bytes (configure), "
              f"{tgt['extra'].get('stack_high_water_steps')} bytes (10^4 steps); controller object "
              f"{tgt['extra'].get('controller_bytes')} bytes")
    report["pass"] = not fails
    report["failures"] = fails
    if a.json:
        with open(a.json, "w") as f:
            json.dump(report, f, indent=2)
    for m in fails:
        print("FAIL:", m)
    print("PASS: the Cortex-M4F float build tracks and matches the host" if not fails else "FAIL")
    return 0 if not fails else 1


if __name__ == "__main__":
    sys.exit(main())
