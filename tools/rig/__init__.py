"""The independent joint rig of issue 21 (plant.py) and its move scenarios (moves.py); a developer tool:
``python -m tools.rig.idle_moves`` from the repository root (flexjoint installed, or PYTHONPATH=python
with FLEXJOINT_LIBRARY set)."""
