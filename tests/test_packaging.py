"""The wheel ships every package of the checkout: each folder with an ``__init__.py`` under
the installed roots is listed in ``pyproject.toml``'s ``packages`` (an editable install
finds an unlisted subpackage anyway, so only a non-editable install, as CI's, misses it)."""

from __future__ import annotations

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _listed_package_dirs() -> dict[str, Path]:
    """Each listed package name -> its folder in the checkout, from ``package-dir``."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    roots: dict[str, str] = config["package-dir"]
    folders: dict[str, Path] = {}
    for name in config["packages"]:
        parts = name.split(".")
        for cut in range(len(parts), 0, -1):
            prefix = ".".join(parts[:cut])
            if prefix in roots:
                folders[name] = ROOT / roots[prefix] / Path(*parts[cut:])
                break
    return folders


def test_every_package_folder_of_the_checkout_is_in_the_wheel() -> None:
    folders = _listed_package_dirs()
    listed = {path.resolve() for path in folders.values()}
    roots = {ROOT / root for root in ("desk_tamp", "sim", "perception", "hardware")}
    found = {init.parent.resolve() for root in roots for init in root.rglob("__init__.py")}
    missing = sorted(str(path.relative_to(ROOT)) for path in found - listed)
    assert not missing, f"package folders not listed in pyproject.toml: {missing}"


def test_every_listed_package_exists() -> None:
    absent = sorted(name for name, path in _listed_package_dirs().items()
                    if not path.is_dir())
    assert not absent, f"listed packages with no folder: {absent}"
