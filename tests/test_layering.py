"""The arrows of the architecture: the core never imports pybullet, OpenCV, Open3D or a
robot driver; the hardware package imports no simulator and no driver at import; a dry
run on the UR5e loads none of them; nothing below the CLI imports the CLI."""

from __future__ import annotations

import subprocess
import sys

CORE_MODULES = (
    "desk_tamp.cli", "desk_tamp.cli.args", "desk_tamp.cli.plan", "desk_tamp.cli.run",
    "desk_tamp.cli.run_ur5e", "desk_tamp.cli.perceive", "desk_tamp.cli.bench",
    "desk_tamp.cli.bench_sweeps", "desk_tamp.cli.observers", "desk_tamp.cli.dataset",
    "desk_tamp.refine.tamp",
    "desk_tamp.refine.retreat", "desk_tamp.symbolic.solve", "desk_tamp.scene.io",
    "desk_tamp.bench.refinement", "desk_tamp.bench.hardware_loop", "desk_tamp.bench.motion",
    "desk_tamp.execution.loop",
    "desk_tamp.execution.report", "desk_tamp.execution.robot_link", "desk_tamp.safety.preflight",
    "desk_tamp.dataset", "desk_tamp.scene.perception_desk",
)
DRIVERS = ("rtde_control", "rtde_receive", "rtde_io", "pymodbus", "serial", "pyrealsense2")
VISION_AND_SIM = ("pybullet", "pybullet_utils", "cv2", "open3d")


# The subprocesses run with -P: the checkout's own desk_tamp/ folder must not shadow the
# installed package, which maps the top-level sim/ and perception/ folders into it.


def test_core_imports_no_simulator_or_vision_library():
    code = (f"import sys\nfor m in {CORE_MODULES!r}: __import__(m)\n"
            f"bad = sorted(m for m in sys.modules if m.split('.')[0] in "
            f"{VISION_AND_SIM + DRIVERS!r})\nprint(bad)")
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


def test_hardware_imports_no_simulator_and_no_driver_at_import():
    code = ("import sys, pkgutil, importlib, desk_tamp.hardware as h\n"
            "for m in pkgutil.iter_modules(h.__path__): "
            "importlib.import_module('desk_tamp.hardware.' + m.name)\n"
            f"print(sorted(m for m in sys.modules if m.split('.')[0] in "
            f"{VISION_AND_SIM + DRIVERS!r}))")
    out = subprocess.run([sys.executable, "-P", "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "[]"


def test_a_ur5e_dry_run_never_imports_pybullet_or_a_driver(tmp_path):
    script = tmp_path / "c211.script"
    code = ("import sys\nfrom desk_tamp.cli import main\n"
            f"rc = main(['run', 'C211', '--executor', 'ur5e', '--dry-run', '--urscript', "
            f"{str(script)!r}])\n"
            f"bad = sorted(m for m in sys.modules if m.split('.')[0] in "
            f"{VISION_AND_SIM + DRIVERS!r})\nprint('RESULT', rc, bad)")
    out = subprocess.run([sys.executable, "-P", "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip().splitlines()[-1] == "RESULT 0 []"
    assert script.read_text().count("servoj(") > 1000


def test_only_the_cli_imports_the_cli():
    import ast
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    offenders = []
    for folder in ("desk_tamp", "sim", "perception", "hardware"):
        for path in sorted((root / folder).rglob("*.py")):
            rel = path.relative_to(root).as_posix()
            if rel.startswith("desk_tamp/cli/"):
                continue
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                         else [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
                offenders += [f"{rel}: {n}" for n in names
                              if n == "desk_tamp.cli" or n.startswith("desk_tamp.cli.")]
    assert offenders == []
