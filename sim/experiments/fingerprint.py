"""What a trial ran on: a fingerprint of the platform, stored in every trial record.

Physics in contact is chaotic: a last-bit difference in one joint angle can flip a grasp.
Within one machine the rollouts repeat exactly (the planners' budgets count work, not
seconds); across machines these inputs can change the floating-point results:

- the CPU (model and the instruction sets that pick code paths: AVX2, FMA, AVX-512);
- numpy's version and the SIMD targets its runtime dispatch enabled (an AVX-512 machine
  runs other sin/cos/exp kernels than an AVX2 one);
- the BLAS build, the kernel it picked for this CPU (OpenBLAS ``DYNAMIC_ARCH``) and its
  thread count;
- the versions of pybullet, OMPL, FCL, TOPP-RA, SciPy, Python and the C library.

:func:`platform_fingerprint` collects them (plain JSON data); :func:`platform_id` hashes
the fields that can change results, so two records can be compared at a glance.
"""

from __future__ import annotations

import ctypes
import glob
import hashlib
import json
import os
import platform
import sys
from importlib import metadata
from pathlib import Path
from typing import Any

PACKAGES = ("numpy", "scipy", "pybullet", "ompl", "python-fcl", "toppra", "pyperplan")
"""Distributions whose versions enter the fingerprint."""
CPU_FLAGS = ("sse4_2", "avx", "avx2", "fma", "avx512f", "avx512dq", "avx512vl")
"""/proc/cpuinfo flags that select floating-point code paths, reported when present."""
THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                    "OPENBLAS_CORETYPE", "NPY_DISABLE_CPU_FEATURES", "NPY_ENABLE_CPU_FEATURES")
"""Environment variables that change BLAS threads, its kernel, or numpy's dispatch."""
UNKNOWN = "unknown"


def _cpuinfo() -> tuple[str, list[str]]:
    """The CPU model name and the :data:`CPU_FLAGS` it has (Linux; elsewhere a guess)."""
    try:
        text = Path("/proc/cpuinfo").read_text(encoding="utf-8", errors="replace")
    except OSError:
        return platform.processor() or UNKNOWN, []
    model, flags = UNKNOWN, set()
    for line in text.splitlines():
        key, _, value = line.partition(":")
        key = key.strip()
        if key == "model name" and model == UNKNOWN:
            model = value.strip()
        elif key == "flags" and not flags:
            flags = set(value.split())
    return model, [f for f in CPU_FLAGS if f in flags]


def _numpy_simd() -> list[str]:
    """The SIMD targets numpy's runtime dispatch enabled on this CPU."""
    try:
        from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    except ImportError:
        return []
    return [name for name in __cpu_dispatch__ if __cpu_features__.get(name)]


def _blas() -> dict[str, Any]:
    """numpy's BLAS: its build name and version, and for OpenBLAS the kernel and threads."""
    import numpy as np

    info: dict[str, Any] = {"name": UNKNOWN, "version": UNKNOWN, "core": UNKNOWN,
                            "threads": None}
    try:
        config = np.show_config(mode="dicts")["Build Dependencies"]["blas"]
        info["name"], info["version"] = config.get("name", UNKNOWN), config.get("version",
                                                                                UNKNOWN)
    except (KeyError, TypeError, ValueError):
        pass
    folder = Path(np.__file__).parent.parent / "numpy.libs"
    for path in sorted(glob.glob(str(folder / "*openblas*"))):
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for suffix in ("64_", ""):
            core = getattr(lib, f"scipy_openblas_get_corename{suffix}", None)
            threads = getattr(lib, f"scipy_openblas_get_num_threads{suffix}", None)
            if core is not None:
                core.restype = ctypes.c_char_p
                info["core"] = core().decode("ascii", "replace")
            if threads is not None:
                info["threads"] = int(threads())
            if core is not None:
                return info
    return info


def _version(package: str) -> str:
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return "absent"


def platform_fingerprint() -> dict[str, Any]:
    """The platform this process runs on, as JSON-ready data (see the module docstring)."""
    model, flags = _cpuinfo()
    fingerprint = {
        "cpu": model,
        "cpu_flags": flags,
        "machine": platform.machine(),
        "system": f"{platform.system()} {platform.release()}",
        "libc": " ".join(platform.libc_ver()).strip() or UNKNOWN,
        "python": sys.version.split()[0],
        "numpy_simd": _numpy_simd(),
        "blas": _blas(),
        "environment": {k: os.environ[k] for k in THREAD_VARIABLES if k in os.environ},
        "packages": {p: _version(p) for p in PACKAGES},
        "cores": os.cpu_count(),
    }
    fingerprint["id"] = platform_id(fingerprint)
    return fingerprint


RESULT_FIELDS = ("cpu", "cpu_flags", "machine", "libc", "python", "numpy_simd", "blas",
                 "environment", "packages")
"""The fingerprint fields that can change a trial's result (not the core count or kernel)."""
KERNEL_VARIABLES = ("OPENBLAS_CORETYPE", "NPY_DISABLE_CPU_FEATURES", "NPY_ENABLE_CPU_FEATURES")
"""The environment variables that pick other numerical kernels. Thread counts are recorded
but left out of the id: Ray runs its tasks with ``OMP_NUM_THREADS=1``, and a sweep on
Ray gave the same records as the process pool with two BLAS threads
(``tests/sim/test_ray.py``); this project's matrices are too small for BLAS to thread."""


def _result_view(fingerprint: dict[str, Any]) -> dict[str, Any]:
    data = {k: fingerprint.get(k) for k in RESULT_FIELDS}
    data["blas"] = {k: v for k, v in dict(data.get("blas") or {}).items() if k != "threads"}
    data["environment"] = {k: v for k, v in dict(data.get("environment") or {}).items()
                           if k in KERNEL_VARIABLES}
    return data


def platform_id(fingerprint: dict[str, Any]) -> str:
    """A short hash of the :data:`RESULT_FIELDS` of ``fingerprint`` (thread counts out)."""
    text = json.dumps(_result_view(fingerprint), sort_keys=True)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:12]


def platform_differences(a: dict[str, Any], b: dict[str, Any]) -> list[str]:
    """The :data:`RESULT_FIELDS` in which two fingerprints differ, as ``field: a -> b``
    (thread counts left out, as in :func:`platform_id`)."""
    va, vb = _result_view(a), _result_view(b)
    return [f"{k}: {va.get(k)!r} -> {vb.get(k)!r}" for k in RESULT_FIELDS
            if va.get(k) != vb.get(k)]
