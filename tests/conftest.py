"""Shared test set-up: headless rendering, and the source tree importable for `python -m pytest`."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
