"""Small arrays that the host writes or reads often (body poses, wrenches, active boxes).

On the CPU they are numpy arrays: Taichi kernels take a numpy argument in place, so writing
one before a launch or reading it after is a plain memory access. A Taichi ``to_numpy`` or
``from_numpy`` instead launches a copy kernel, mostly thread-pool dispatch (its cost is in
docs/terrain.md §14.3). On a GPU they are Taichi ndarrays in device memory, copied explicitly
(a numpy argument there would be copied to the device and back at every launch).

:func:`host_array` makes one for the running arch, :func:`read` returns its values as numpy
and :func:`write` sets them. Element types are ``ti.f32``, ``ti.i32`` or a float32 vector
type (numpy: a trailing axis of its length).
"""

from __future__ import annotations

import numpy as np
import taichi as ti

from rover_terrain_env.terrain.runtime import on_cpu

HostArray = np.ndarray | ti.Ndarray

_SCALARS = {ti.f32: np.float32, ti.i32: np.int32}


def host_array(dtype, shape: tuple[int, ...]) -> HostArray:
    """A zero-filled array of ``shape`` elements of ``dtype`` for the running arch."""
    if not on_cpu():
        return ti.ndarray(dtype=dtype, shape=shape)
    if dtype in _SCALARS:
        return np.zeros(shape, _SCALARS[dtype])
    return np.zeros((*shape, dtype.n), np.float32)  # a float32 vector type


def read(array: HostArray) -> np.ndarray:
    """The values of ``array`` as numpy (on the CPU the array itself, not a copy)."""
    return array if isinstance(array, np.ndarray) else array.to_numpy()


def write(array: HostArray, values: np.ndarray) -> None:
    """Set the leading ``len(values)`` entries of ``array`` to ``values`` (same dtype and
    element shape) and the rest to zero."""
    if isinstance(array, np.ndarray):
        array[: len(values)] = values
        array[len(values) :] = 0
        return
    padded = np.zeros((array.shape[0], *values.shape[1:]), values.dtype)
    padded[: len(values)] = values
    array.from_numpy(padded)
