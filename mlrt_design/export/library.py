"""The compiled exported controller from Python, through ctypes: one `Instance` per controller state.

The library is the one `csource.build_shared` builds from the written sources (the same C a
target compiles). Each `Instance` owns its `mlrt_state` buffer (`mlrt_state_size()` bytes), so
instances are independent (the C keeps no globals). For the norm-optimal law the library reads
each loop's operators once from the export's `learning.LEARNING_FILE` beside the library
(`mlrt_load_learning`, into a buffer it owns) and attaches them to every instance of that loop
(`mlrt_set_learning`): instances share them read-only.
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np

from mlrt_design.export.controller import ExportedController
from mlrt_design.export.learning import LEARNING_FILE

__all__ = ["ControllerLibrary", "Instance", "CONTROLLER_NUMBERS"]

#: mlrt_init's controller argument of each controller
CONTROLLER_NUMBERS: dict[str, int] = {"M1": 1, "M2": 2, "M3": 3, "M4": 4}


class ControllerLibrary:
    """The shared library at `path`, built for `ctrl` in `precision` ("double" or "single")."""

    def __init__(self, path: Path, ctrl: ExportedController, precision: str):
        self.ctrl = ctrl
        self.precision = precision
        self.real = ctypes.c_double if precision == "double" else ctypes.c_float
        self.dtype = np.float64 if precision == "double" else np.float32
        self.lib = ctypes.CDLL(str(path))
        n, p = ctrl.n_axes, ctrl.n_phases

        class Output(ctypes.Structure):
            _fields_ = [
                ("currents", self.real * p),
                ("wrench", self.real * n),
                ("scale", self.real),
                ("measured", self.real * n),
                ("u_net", self.real * n),
                ("u_d", self.real * n),
            ]

        self.Output = Output
        ptr = ctypes.POINTER(self.real)
        lib = self.lib
        lib.mlrt_state_size.restype = ctypes.c_size_t
        lib.mlrt_init.argtypes = [ctypes.c_void_p, ctypes.c_int, ptr, ptr]
        lib.mlrt_step.argtypes = [ctypes.c_void_p, ctypes.c_long, ptr, ptr, ctypes.POINTER(Output)]
        lib.mlrt_trial_boundary.argtypes = [ctypes.c_void_p]
        lib.mlrt_get_state.argtypes = [ctypes.c_void_p, ptr]
        lib.mlrt_set_state.argtypes = [ctypes.c_void_p, ptr]
        lib.mlrt_get_ilc.argtypes = [ctypes.c_void_p, ctypes.c_int, ptr]
        lib.mlrt_ilc_finish.argtypes = [ctypes.c_void_p]
        self.rows = ctrl.learning_data is not None
        self.data_path = Path(path).parent / LEARNING_FILE
        self._data: dict[int, np.ndarray] = {}
        if self.rows:
            lib.mlrt_load_learning.argtypes = [ctypes.c_char_p, ctypes.c_int, ptr]
            lib.mlrt_set_learning.argtypes = [ctypes.c_void_p, ptr]
        self.state_size = int(lib.mlrt_state_size())
        self.n_state = n * ctrl.n_window + ctrl.n_pid + ctrl.n_observer + ctrl.n_delay

    def learning_data(self, controller: int) -> np.ndarray:
        """The operators of controller 3 or 4 read by `mlrt_load_learning` (once per library)."""
        if controller not in self._data:
            n = self.ctrl.n_axes * self.ctrl.n_trial * 2 * self.ctrl.n_trial
            buf = np.empty(n, dtype=self.dtype)
            rc = self.lib.mlrt_load_learning(
                str(self.data_path).encode(), controller, buf.ctypes.data_as(ctypes.POINTER(self.real))
            )
            if rc:
                raise RuntimeError(f"mlrt_load_learning({self.data_path}) returned {rc}")
            self._data[controller] = buf
        return self._data[controller]

    def instance(self, controller: str, y0, u_rest) -> Instance:
        """A new controller state at rest at y0 [m, rad] carrying u_rest [N, N·m] (`mlrt_init`)."""
        return Instance(self, CONTROLLER_NUMBERS[controller], y0, u_rest)


class Instance:
    """One `mlrt_state` and the calls on it."""

    def __init__(self, library: ControllerLibrary, controller: int, y0, u_rest):
        self.library = library
        self.buffer = (ctypes.c_ubyte * library.state_size)()
        self.out = library.Output()
        rc = library.lib.mlrt_init(self.buffer, controller, self._ptr(y0), self._ptr(u_rest))
        if rc:
            raise RuntimeError(f"mlrt_init returned {rc}")
        if library.rows and controller in (3, 4):
            data = library.learning_data(controller)
            library.lib.mlrt_set_learning(self.buffer, data.ctypes.data_as(ctypes.POINTER(library.real)))

    def _array(self, values) -> np.ndarray:
        return np.ascontiguousarray(values, dtype=self.library.dtype)

    def _ptr(self, values):
        arr = self._array(values)
        self._keep = getattr(self, "_keep", [])[-4:] + [arr]
        return arr.ctypes.data_as(ctypes.POINTER(self.library.real))

    def step(self, k: int, raw, ref) -> Output:  # noqa: F821 (the library's Output structure)
        """One sample: trial clock k, raw samples (n_axes·n_raw), reference (n_axes); the output struct."""
        raw_a, ref_a = self._array(raw), self._array(ref)
        real_p = ctypes.POINTER(self.library.real)
        rc = self.library.lib.mlrt_step(
            self.buffer,
            int(k),
            raw_a.ctypes.data_as(real_p),
            ref_a.ctypes.data_as(real_p),
            ctypes.byref(self.out),
        )
        if rc:
            raise RuntimeError(f"mlrt_step returned {rc} at k = {k}")
        return self.out

    def trial_boundary(self) -> None:
        rc = self.library.lib.mlrt_trial_boundary(self.buffer)
        if rc:
            raise RuntimeError(f"mlrt_trial_boundary returned {rc}")

    def get_state(self) -> np.ndarray:
        x = np.zeros(self.library.n_state, dtype=self.library.dtype)
        self.library.lib.mlrt_get_state(self.buffer, x.ctypes.data_as(ctypes.POINTER(self.library.real)))
        return x

    def set_state(self, x) -> None:
        arr = self._array(x)
        if arr.size != self.library.n_state:
            raise ValueError(f"state of {self.library.n_state} values expected, got {arr.size}")
        self.library.lib.mlrt_set_state(self.buffer, arr.ctypes.data_as(ctypes.POINTER(self.library.real)))

    def finish(self) -> None:
        """The learning update's remaining rows now (`mlrt_ilc_finish`)."""
        rc = self.library.lib.mlrt_ilc_finish(self.buffer)
        if rc:
            raise RuntimeError(f"mlrt_ilc_finish returned {rc}")

    def ilc(self, axis: int) -> np.ndarray:
        """The ILC input of `axis` for the coming trial, the update completed first."""
        self.finish()
        u = np.zeros(self.library.ctrl.n_trial, dtype=self.library.dtype)
        self.library.lib.mlrt_get_ilc(
            self.buffer, int(axis), u.ctypes.data_as(ctypes.POINTER(self.library.real))
        )
        return u
