"""The arrows of the architecture: the core never imports pybullet, OpenCV or Open3D."""

from __future__ import annotations

import subprocess
import sys

CORE_MODULES = (
    "desk_tamp.cli", "desk_tamp.cli_perceive", "desk_tamp.refine.tamp", "desk_tamp.refine.retreat",
    "desk_tamp.symbolic.solve", "desk_tamp.scene.io", "desk_tamp.bench.refinement",
    "desk_tamp.dataset", "desk_tamp.scene.perception_desk",
)


# The subprocesses run with -P: the checkout's own desk_tamp/ folder must not shadow the
# installed package, which maps the top-level sim/ and perception/ folders into it.


def test_core_imports_no_simulator_or_vision_library():
    code = (f"import sys\nfor m in {CORE_MODULES!r}: __import__(m)\n"
            "bad = sorted(m for m in sys.modules if m.split('.')[0] in "
            "('pybullet', 'pybullet_utils', 'cv2', 'open3d'))\nprint(bad)")
    out = subprocess.run([sys.executable, "-P", "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "[]"


def test_perception_never_imports_pybullet():
    code = ("import sys, pkgutil, importlib, desk_tamp.perception as p\n"
            "for m in pkgutil.iter_modules(p.__path__): "
            "importlib.import_module('desk_tamp.perception.' + m.name)\n"
            "print(sorted(m for m in sys.modules if m.startswith('pybullet')))")
    out = subprocess.run([sys.executable, "-P", "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "[]"
