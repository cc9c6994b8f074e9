"""``flexjoint.control``: the python-control adapter (extra ``flexjoint[control]``).

A thin public name for :mod:`flexjoint.integrations.control`; see there.

>>> import control, flexjoint.control as fjc
>>> cfg = {"controller": {"filter_time_constants": [0.005] * 3}, "simulation": {"duration": 2.0}}
>>> loop = fjc.closed_loop_system(cfg)
>>> t = fjc.sample_times(cfg)
>>> resp = control.input_output_response(loop, t, fjc.reference_inputs(cfg, t), loop.x0)
"""
from .integrations.control import *  # noqa: F401,F403
from .integrations.control import __all__  # noqa: F401
