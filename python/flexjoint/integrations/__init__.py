"""Optional integrations with other tools. Each module imports its tool on
use and raises ImportError naming the extra to install when it is missing:

- ``flexjoint.integrations.fmi``: FMI 2.0 Co-Simulation export (``flexjoint export-fmu``; tests
  use the extra ``flexjoint[fmi]``).
- ``flexjoint.integrations.export_c`` (no extra; public name ``flexjoint.export_c``): a C header
  with a controller's computed data for firmware (``flexjoint export-c``, docs/export-c.md).
- ``flexjoint.integrations.mujoco`` (extra ``flexjoint[mujoco]``): an MJCF
  model of the paper's plant generated from a configuration, a sampled
  MuJoCo plant, and a closed loop with ``flexjoint.Controller``.
- ``flexjoint.integrations.control`` (extra ``flexjoint[control]``, public
  name ``flexjoint.control``): python-control ``NonlinearIOSystem`` s of the
  controller and of the sampled plant.
"""
