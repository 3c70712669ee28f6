"""Probe pybullet's EGL renderer plugin safely.

Where EGL is missing, loading the plugin prints ``failed to EGL with glad.`` and exits the WHOLE
process with code 1, so the probe runs in a subprocess and only its exit status is trusted.
"""

from __future__ import annotations

import functools
import importlib.util
import subprocess
import sys

_PROBE = """
import importlib.util, sys
import numpy as np
import pybullet as p
spec = importlib.util.find_spec("eglRenderer")
if spec is None or spec.origin is None:
    sys.exit(3)
cid = p.connect(p.DIRECT)
plugin = p.loadPlugin(spec.origin, "_eglRendererPlugin", physicsClientId=cid)
if plugin < 0:
    sys.exit(4)
vis = p.createVisualShape(p.GEOM_BOX, halfExtents=[0.5, 0.5, 0.5], rgbaColor=[1, 0, 0, 1],
                          physicsClientId=cid)
p.createMultiBody(baseVisualShapeIndex=vis, basePosition=[2, 0, 0], physicsClientId=cid)
view = p.computeViewMatrix([0, 0, 0], [1, 0, 0], [0, 0, 1])
proj = p.computeProjectionMatrixFOV(90, 1, 0.05, 20)
img = p.getCameraImage(16, 16, view, proj, shadow=0, renderer=p.ER_BULLET_HARDWARE_OPENGL,
                       physicsClientId=cid)
rgb = np.asarray(img[2]).reshape(16, 16, 4)
sys.exit(0 if rgb[8, 8, 0] > 100 else 5)
"""


def egl_plugin_path() -> str | None:
    """File of pybullet's EGL plugin (``eglRenderer``), or None when pybullet ships none."""
    spec = importlib.util.find_spec("eglRenderer")
    return None if spec is None else spec.origin


@functools.lru_cache(maxsize=1)
def egl_available(timeout: float = 60.0) -> bool:
    """True when the EGL plugin loads and renders a red box in a subprocess (result cached)."""
    try:
        res = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, timeout=timeout)
    except (subprocess.TimeoutExpired, OSError):
        return False
    return res.returncode == 0
