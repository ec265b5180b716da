"""One Taichi runtime per process.

Every terrain calls :func:`ensure_taichi` before it allocates anything. The first call
initialises Taichi; later calls reuse the runtime, so kernels compiled for one terrain serve
every later terrain (they take ``ti.types.ndarray`` arguments, so array sizes never trigger a
recompilation).

Arch names: ``"auto"`` picks CUDA when this Taichi build and the machine support it, else the
CPU; ``"cpu"`` and ``"cuda"`` force one. When ``arch="auto"`` and the environment variable
``ROVER_CRM_ARCH`` is set, its value is used instead (handy for forcing the CPU in CI).
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Mapping
from typing import Any

import taichi as ti

from rover_terrain_env.validation import ParameterError, check_choice

ARCH_CHOICES = ("auto", "cpu", "cuda")

_active_arch: str | None = None


def _cuda_available() -> bool:
    try:
        return bool(ti.lang.misc.is_arch_supported(ti.cuda))
    except Exception:  # a Taichi build without CUDA support raises while probing
        return False


def resolve_arch(arch: str) -> str:
    """Return ``"cpu"`` or ``"cuda"`` for a requested arch name (see module docstring)."""
    check_choice("arch", arch, ARCH_CHOICES)
    if arch == "auto":
        override = os.environ.get("ROVER_CRM_ARCH")
        if override:
            return resolve_arch(check_choice("ROVER_CRM_ARCH", override, ("cpu", "cuda")))
        return "cuda" if _cuda_available() else "cpu"
    if arch == "cuda" and not _cuda_available():
        raise ParameterError("arch='cuda' is not available on this machine; allowed: auto, cpu")
    return arch


def ensure_taichi(arch: str = "auto") -> str:
    """Initialise Taichi once (single precision) and return the arch in use.

    A later request for a different explicit arch raises ParameterError, because Taichi cannot
    run two backends in one process; ``"auto"`` accepts whatever is already running. A runtime
    that other code started with ``ti.init`` is adopted as it is (its float precision too).
    """
    global _active_arch
    if _active_arch is None and ti.lang.impl.get_runtime().prog is not None:
        # Taichi was started by someone else in this process: adopt it, never re-init
        _active_arch = "cuda" if ti.lang.impl.current_cfg().arch == ti.cuda else "cpu"
    wanted = resolve_arch(arch) if _active_arch is None or arch != "auto" else _active_arch
    if _active_arch is None:
        with contextlib.redirect_stdout(sys.stderr):  # "Starting on arch=..." is printed
            ti.init(
                arch=ti.cuda if wanted == "cuda" else ti.cpu,
                default_fp=ti.f32,
                default_ip=ti.i32,
                offline_cache=True,
                log_level=ti.WARN,
            )
        _active_arch = wanted
    elif wanted != _active_arch:
        raise ParameterError(
            f"arch={arch!r} conflicts with the Taichi runtime already running on "
            f"{_active_arch!r}; allowed in this process: auto, {_active_arch}"
        )
    return _active_arch


def small_loops_serial() -> bool:
    """Whether kernels run their short loops serially (a compile-time switch, read by
    ``ti.loop_config(serialize=ti.static(small_loops_serial()))``).

    True on the CPU: handing a parallel loop to Taichi's thread pool costs more there than one
    thread needs for a pass over the body markers or the bookkeeping of the working set
    (docs/terrain.md §14.3). False on a GPU, where a serial loop runs on a single thread.
    """
    return on_cpu()


def on_cpu() -> bool:
    """Whether the running Taichi runtime is a CPU backend (also for one adopted from other
    code, which may run on a GPU that this module does not name)."""
    return ti.lang.impl.current_cfg().arch in (ti.x64, ti.arm64)


def active_arch() -> str | None:
    """The arch Taichi runs on in this process, or None before the first terrain."""
    return _active_arch


def release_ndarrays(owner: Any) -> int:
    """Free the Taichi vector and matrix ndarrays that ``owner`` (a terrain object) holds,
    following its attributes, lists and dicts inside the terrain package; returns how many
    were freed.

    Taichi 1.7 frees a scalar ndarray when Python drops it, but not a vector or matrix one
    (those classes have no destructor), so without this every terrain built in a process
    keeps its particle arrays until the process ends. The owner must not be used afterwards.
    """
    from taichi.lang import impl

    program = impl.get_runtime().prog
    seen: set[int] = set()
    freed = 0
    pending: list[Any] = [owner]
    while pending:
        item = pending.pop()
        if id(item) in seen:
            continue
        seen.add(id(item))
        if isinstance(item, ti.Ndarray):
            if getattr(type(item), "__del__", None) is None and program is not None:
                program.delete_ndarray(item.arr)
                freed += 1
        elif isinstance(item, Mapping):
            pending.extend(item.values())
        elif isinstance(item, list | tuple):
            pending.extend(item)
        elif type(item).__module__.startswith("rover_terrain_env.terrain"):
            pending.extend(vars(item).values() if hasattr(item, "__dict__") else ())
    return freed
