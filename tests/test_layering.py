"""The arrows of the architecture: the core never imports pybullet, OpenCV, Open3D or a
robot driver; the hardware package imports no simulator and no driver at import; a dry
run on the UR5e loads none of them; nothing below the CLI imports the CLI; every error
the package defines shares one exception root."""

from __future__ import annotations

import ast
import builtins
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CORE_MODULES = tuple(sorted(
    ".".join(path.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
    for path in (ROOT / "desk_tamp").rglob("*.py") if path.name != "__main__.py"))
"""Every module of the core (the checkout's ``desk_tamp/`` folder: not the ``sim``,
``perception`` and ``hardware`` folders the installed package maps into it)."""
DRIVERS = ("rtde_control", "rtde_receive", "rtde_io", "pymodbus", "serial", "pyrealsense2")
VISION_AND_SIM = ("pybullet", "pybullet_utils", "cv2", "open3d")


# The subprocesses run with -P: the checkout's own desk_tamp/ folder must not shadow the
# installed package, which maps the top-level sim/ and perception/ folders into it.


def test_the_layering_walk_covers_every_core_package():
    packages = {m.split(".")[1] for m in CORE_MODULES if m.count(".") >= 1}
    assert {"cli", "bench", "primitives", "refine", "execution", "symbolic", "scene",
            "motion", "collision", "robot", "safety", "viz"} <= packages
    assert "desk_tamp.cli.__main__" not in CORE_MODULES  # it runs the CLI on import
    assert len(CORE_MODULES) > 90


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
    offenders = []
    for folder in ("desk_tamp", "sim", "perception", "hardware"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            rel = path.relative_to(ROOT).as_posix()
            if rel.startswith("desk_tamp/cli/"):
                continue
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                         else [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
                offenders += [f"{rel}: {n}" for n in names
                              if n == "desk_tamp.cli" or n.startswith("desk_tamp.cli.")]
    assert offenders == []


def test_every_public_error_subclasses_the_package_root():
    # Class name -> (base names, file) over every module; an exception class is one that
    # reaches a built-in exception through its bases, and it must reach DeskTampError.
    classes: dict[str, tuple[list[str], str]] = {}
    for folder in ("desk_tamp", "sim", "perception", "hardware"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                if isinstance(node, ast.ClassDef):
                    classes[node.name] = (
                        [b.attr if isinstance(b, ast.Attribute) else getattr(b, "id", "")
                         for b in node.bases], path.relative_to(ROOT).as_posix())
    built_in = {name for name, v in vars(builtins).items()
                if isinstance(v, type) and issubclass(v, BaseException)}

    def reaches(name: str, target: set[str], seen: frozenset[str] = frozenset()) -> bool:
        if name in target:
            return True
        return name in classes and name not in seen and any(
            reaches(b, target, seen | {name}) for b in classes[name][0])

    errors = [n for n in classes if n != "DeskTampError" and reaches(n, built_in)]
    assert {"CompoundBuildError", "TableNotFoundError", "PushGraspError"} <= set(errors)
    stray = [f"{classes[n][1]}: {n}" for n in errors
             if not n.startswith("_") and not reaches(n, {"DeskTampError"})]
    assert stray == []


def test_the_primitives_raise_only_primitive_errors_but_in_params_checks():
    # Inside desk_tamp/primitives/, a raise names a PrimitiveError family class; an
    # InputError is raised only by a Params value's own check (__post_init__).
    from desk_tamp import errors

    allowed = {"PrimitiveError", "ActionArgsError", "PushGraspError", "PryGraspError",
               "PaperGraspError", "ReorientError"}
    offenders = []
    for path in sorted((ROOT / "desk_tamp" / "primitives").glob("*.py")):
        for function in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if not isinstance(function, ast.FunctionDef):
                continue
            for node in ast.walk(function):
                if isinstance(node, ast.Raise) and isinstance(node.exc, ast.Call):
                    name = getattr(node.exc.func, "id", "")
                    if name in allowed or (name == "InputError"
                                           and function.name == "__post_init__"):
                        continue
                    offenders.append(f"{path.name}:{node.lineno} {function.name}: {name}")
    assert offenders == []
    assert issubclass(errors.ActionArgsError, errors.PrimitiveError)
    assert issubclass(errors.ActionArgsError, errors.InputError)
