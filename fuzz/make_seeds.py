"""Writes the seed corpora of the fuzzers (fuzz/seeds/): valid configurations
of every controller kind as raw fj_config bytes after the header (+ a tail of
plant parameters, a state and the controller section of an fj_config, as
fuzz/c_api_fuzzer.cpp reads them), and TOML / --set texts.
Run: PYTHONPATH=python python fuzz/make_seeds.py
(regress_tiny_dt_long_gap.bin is a fuzzer finding, kept as found: its 24 bytes
are simulation.dt, simulation.plant_substeps and simulation.divergence_bound.)"""
import struct
from pathlib import Path

from flexjoint import _lib
from flexjoint.config import Config, load_toml

HERE = Path(__file__).resolve().parent
HEADER = 8  # fj_config's abi_version and struct_size: the fuzzer keeps fj_config_default's
CONTROLLER = _lib.KEY_BY_PATH["controller.kind"].offset  # the controller section, to the end


def raw(cfg) -> bytes:
    return cfg.raw()[HEADER:]


def controller_section(cfg) -> bytes:
    return cfg.raw()[CONTROLLER:]


def main(root: Path = HERE / "seeds"):
    out = root / "c_api"
    out.mkdir(parents=True, exist_ok=True)
    cases = {"paper_adsc": {}, "open_loop": {"controller": {"kind": "open-loop"}},
             "backstepping": {"controller": {"kind": "backstepping", "torque_limit": 50.0}},
             "dsc": {"controller": {"kind": "dsc", "filter_time_constants": [0.005] * 3}},
             "recommended": load_toml("recommended"),
             "hardware_aof": load_toml("hardware"),
             "lqg": load_toml("lqg"),
             "dob": {"controller": {"kind": "dob", "torque_limit": 20.0,
                                    "parameter_ranges": {"I": [0.7, 1.3], "J": [0.7, 1.3], "K": [28, 52],
                                                         "Mgl": [3.5, 6.5]}}},
             "friction_moves": {"plant": {"motor_viscous_friction": 0.1, "motor_coulomb_friction": 0.2,
                                          "torque_lag": 0.001, "measurement_delay": 2},
                                "reference": {"kind": "moves", "move_targets": [1.0, 0.0], "move_durations": [1.0, 1.0]}},
             "changes": {"plant_change": [{"t": 0.05, "K": 30.0}, {"t": 0.1, "Mgl": 7.5}],
                         "disturbance": {"kind": "sine", "amplitude": 1.0, "frequency": 3.0},
                         "plant": {"measurement_delay": 1, "encoder_counts_per_rev": 4096}}}
    tail = struct.pack("4d", 1.2, 0.9, 35.0, 6.0) + struct.pack("4d", 0.1, -0.2, 0.3, 0.0)
    for name, data in cases.items():
        cfg = Config(data).to_c()
        (out / f"{name}.bin").write_bytes(raw(cfg) + tail + controller_section(cfg))
    (out / "short.bin").write_bytes(raw(Config({}).to_c())[:24])
    # Regression (found by this fuzzer): a denormal reference.transition_time made the reference
    # derivatives inf and fj_sim_step return -3 (a rejection) for what is a stop.
    tiny = Config({}).to_c()
    tiny["reference.transition_time"] = 5.3e-315
    (out / "regress_tiny_transition.bin").write_bytes(raw(tiny) + tail)
    txt = root / "config"
    txt.mkdir(parents=True, exist_ok=True)
    # First byte: the harness's mode (even: a TOML document, odd: --set lines).
    (txt / "recommended.toml").write_bytes(b"\x00" + (Path(__file__).resolve().parents[1] / "python" / "flexjoint" /
                                                      "configs" / "recommended.toml").read_bytes())
    (txt / "sets.txt").write_text("\x01controller.kind=dsc\nsimulation.dt=1e-4\nplant_change=[{t=1.0, K=30.0}]\n"
                                  "controller.parameter_ranges={I=[0.5,2.0],J=[0.5,2],K=[30,50],Mgl=[2,8]}\n")
    (txt / "small.toml").write_text('\x00[simulation]\nduration = 1.0\nlog_every = 10\n[controller]\nkind = "dsc"\n'
                                    'filter_time_constants = [0.02, 0.02, 0.02]\n[[plant_change]]\nt = 0.5\nMgl = 7.5\n')


if __name__ == "__main__":
    main()
