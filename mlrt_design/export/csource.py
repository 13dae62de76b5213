"""Write the exported controller's C99 sources into a folder, and build them with the system compiler.

`write_sources` writes, from an `controller.ExportedController`:

- mlrt_generated.c / .h: CasADi's `CodeGenerator` (with_header; casadi_real = double or float) of
  "mlrt_ctrl_step", "mlrt_ctrl_rest" and "mlrt_ilc_update", with a three-line prologue that turns
  off -Wunused-parameter (CasADi's signature keeps iw, w and mem also where a function needs none;
  -Wextra -Werror rejects that). CasADi's `with_mem` option is not used: in CasADi 3.8 it adds a
  table of function pointers that needs CasADi's LGPL `casadi/mem.h`, which allocates with malloc;
  here the caller's `mlrt_state` holds all memory (the work arrays included).
- mlrt_controller.h / .c: the state struct and the init/step/trial-boundary glue (`templates`);
- main.c (an example that runs a CSV of sensor readings) and a Makefile.

`build_shared` compiles them with ``cc -std=c99 -O2 -Wall -Wextra -Werror -pedantic``.
"""

from __future__ import annotations

import os
import shutil
import string
import subprocess
from pathlib import Path

import casadi as ca

from mlrt_design.errors import MlrtInputError
from mlrt_design.export import templates as t
from mlrt_design.export.controller import ExportedController
from mlrt_design.export.learning import LEARNING_FILE, norm_optimal_storage
from mlrt_design.export.templates import GENERATED_PROLOGUE, HEADER, MAIN, MAKEFILE, SOURCE

__all__ = ["PRECISIONS", "CFLAGS", "write_sources", "build_shared", "state_bytes", "SOURCE_FILES"]

#: casadi_real of each precision
PRECISIONS: dict[str, str] = {"double": "double", "single": "float"}
#: the compiler flags the sources must build with
CFLAGS: tuple[str, ...] = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic")
SOURCE_FILES: tuple[str, ...] = ("mlrt_generated.c", "mlrt_controller.c")

_LAW_TEXT = {
    "pd": "u_k = Q(u_(k-1) + G_ILC e_(k-1)), Eq. 18, {filtering} Q over the stored trial, periodic edges",
    "norm-optimal": "u_(k+1) = W [u_k; e_k], W = [M_u M_e] = [Q(I - w_u H^-1)  w_e Q H^-1 N_r^T], the "
    "simulation's closed form as two dense N x N operators per axis (data, read from MLRT_LEARNING_FILE)",
}

_PD_NOTE = """ *   Learning laws exported: "pd" and "norm-optimal" (an export of norm-optimal reads its dense
 *   N x N operators from a data file: two per axis, {matrix} bytes each for N = {n} in this
 *   precision, {total} bytes for the {axes} axes and one loop's design); "constrained" (a QP per
 *   trial) is refused.
"""

_NO_NOTE = """ *   The update is spread over the next trial: mlrt_trial_boundary() only stores [u_k; e_k] of
 *   every axis; mlrt_step() at sample k computes row k of u_(k+1) = W [u_k; e_k] for every axis
 *   (2N = {row} multiply-adds per axis, by the generated mlrt_ilc_row) just before it uses it,
 *   the same arithmetic as the whole update at once ({muladds} multiply-adds for the {axes} axes,
 *   too long for one sample). mlrt_ilc_finish() computes the remaining rows at once.
 *   Operators: MLRT_LEARNING_FILE ({file_bytes} bytes: M3's design, then M4's, {loop_bytes} each;
 *   layout: {layout}; SHA-256 {sha256}), loaded with mlrt_load_learning() into memory the caller
 *   provides and attached with mlrt_set_learning() after mlrt_init(); instances share them.
"""


def _alloc(n: int) -> int:
    return max(int(n), 1)


def _work(ctrl: ExportedController) -> dict[str, int]:
    fns = ctrl.functions
    return {
        "SZ_ARG": max(f.sz_arg() for f in fns),
        "SZ_RES": max(f.sz_res() for f in fns),
        "SZ_IW": max(f.sz_iw() for f in fns),
        "SZ_W": max(f.sz_w() for f in fns),
    }


def state_bytes(ctrl: ExportedController, precision: str) -> int:
    """sizeof(mlrt_state) on an LP64 target (8-byte pointers, long and casadi_int), the layout of
    `templates.HEADER`."""
    real = 8 if precision == "double" else 4
    wk = _work(ctrl)
    n, nw, nt = ctrl.n_axes, ctrl.n_axes * ctrl.n_window, ctrl.n_trial
    rows = ctrl.learning_data is not None
    reals = (
        2 * (nw + _alloc(ctrl.n_pid) + _alloc(ctrl.n_observer) + _alloc(ctrl.n_delay))
        + 2 * n * nt
        + 2 * n
        + nt
        + wk["SZ_W"]
        + 1
    )
    size = reals * real
    size = -(-size // 8) * 8  # the pointer arrays are 8-aligned
    size += 8 * (wk["SZ_ARG"] + wk["SZ_RES"] + _alloc(wk["SZ_IW"])) + 8 + 4 + 4
    if rows:  # ilc_data, ilc_prev (2 N per axis), rows_done
        size += 8 + -(-2 * n * nt * real // 8) * 8 + 8
    return size


def write_sources(ctrl: ExportedController, folder: Path, precision: str, meta: dict) -> list[str]:
    """Write the sources into `folder` (existing); returns the file names. meta: version, digest."""
    if precision not in PRECISIONS:
        raise MlrtInputError(f"`precision` must be one of {', '.join(PRECISIONS)}; got {precision!r}")
    folder = Path(folder)
    gen = ca.CodeGenerator("mlrt_generated.c", {"with_header": True, "casadi_real": PRECISIONS[precision]})
    for fn in ctrl.functions:
        gen.add(fn)
    gen.generate(str(folder) + os.sep)
    source = folder / "mlrt_generated.c"
    source.write_text(GENERATED_PROLOGUE + source.read_text())
    wk = _work(ctrl)
    real = 8 if precision == "double" else 4
    data = None
    if ctrl.learning_data is not None:
        data = ctrl.learning_data(folder / LEARNING_FILE, precision)
        meta["learning_data"] = data
    storage = norm_optimal_storage(ctrl.n_trial, ctrl.n_axes, 8 if precision == "double" else 4)
    values = {
        "NO_BYTES_MATRIX": storage["dense_bytes_per_matrix"],
        "NO_BYTES_TOTAL": storage["dense_bytes_total"],
        "NO_MULADDS": storage["dense_multiply_adds_per_update"],
        "VERSION": meta.get("version", ""),
        "DIGEST": meta.get("digest", ""),
        "PRECISION": f"{precision} (casadi_real = {PRECISIONS[precision]})",
        "SAMPLE_TIME_MS": f"{ctrl.sample_time * 1e3:g}",
        "SAMPLE_TIME": repr(ctrl.sample_time),
        "N_AXES": ctrl.n_axes,
        "N_PHASES": ctrl.n_phases,
        "N_RAW": ctrl.n_raw,
        "N_WINDOW": ctrl.n_window,
        "N_TRIAL": ctrl.n_trial,
        "N_PID": ctrl.n_pid,
        "N_OBSERVER": ctrl.n_observer,
        "N_DELAY": ctrl.n_delay,
        "N_PID_ALLOC": _alloc(ctrl.n_pid),
        "N_OBSERVER_ALLOC": _alloc(ctrl.n_observer),
        "N_DELAY_ALLOC": _alloc(ctrl.n_delay),
        "N_STATE": ctrl.n_axes * ctrl.n_window + ctrl.n_pid + ctrl.n_observer + ctrl.n_delay,
        "SZ_IW_ALLOC": _alloc(wk["SZ_IW"]),
        "STATE_BYTES": state_bytes(ctrl, precision),
        "DELAY": ctrl.n_delay // ctrl.n_axes,
        "LIMIT": f"{meta.get('current_limit', 0.0):g}",
        "LAW": ctrl.law,
        "LAW_TEXT": _LAW_TEXT.get(ctrl.law, "").format(filtering=ctrl.filtering or "zero-phase or causal"),
        "AXES": ", ".join(ctrl.axes),
        **_law_parts(ctrl, storage, data, real),
        "GAMMA": meta.get("gamma", "Gamma as the simulation's allocation evaluates it"),
        **wk,
    }
    files = {
        "mlrt_controller.h": HEADER,
        "mlrt_controller.c": SOURCE,
        "main.c": MAIN,
        "Makefile": MAKEFILE,
    }
    for name, template in files.items():
        (folder / name).write_text(string.Template(template).substitute(values))
    return sorted(["mlrt_generated.c", "mlrt_generated.h", *files, *([LEARNING_FILE] if data else [])])


def _wrap(note: str) -> str:
    """The note's lines joined and refilled to the header's width."""
    import textwrap

    text = " ".join(line.removeprefix(" *").strip() for line in note.splitlines())
    return "\n".join(textwrap.wrap(text, 96, initial_indent=" *   ", subsequent_indent=" *   ")) + "\n"


def _law_parts(ctrl: ExportedController, storage: dict, data: dict | None, real: int) -> dict[str, str]:
    """The law-specific text and C of the header and the source (`templates`)."""
    n = ctrl.n_trial
    per_loop = storage["dense_bytes_total"]
    if data is None:
        note = _PD_NOTE.format(
            matrix=storage["dense_bytes_per_matrix"], n=n, total=per_loop, axes=ctrl.n_axes
        )
        return {
            "LAW_NOTE": note,
            "MEMORY_EXCEPT": "",
            "RETURN_CODES": "",
            "LEARNING_DEFINES": "",
            "LEARNING_FIELDS": "",
            "LEARNING_DECLS": "",
            "GET_ILC_NOTE": "",
            "FINISH_NOTE": " (nothing to do for this law: mlrt_trial_boundary() computes it)",
            "INIT_LEARNING": "",
            "STEP_LEARNING": "",
            "BOUNDARY": t.PD_BOUNDARY,
            "ROWS": "",
            "MAIN_USAGE": "",
            "MAIN_NOTE": "",
            "MAIN_ARGC": "argc != 4",
            "MAIN_LEARNING": "",
        }
    note = _wrap(
        _NO_NOTE.format(
            row=2 * n,
            muladds=storage["dense_multiply_adds_per_update"],
            axes=ctrl.n_axes,
            file_bytes=data["bytes"],
            loop_bytes=data["bytes_per_loop"],
            layout=data["layout"].replace("*/", "* /"),
            sha256=data["sha256"],
        )
    )
    return {
        "LAW_NOTE": note,
        "MEMORY_EXCEPT": " but the operators (MLRT_LEARNING_BYTES, the caller's, read only)",
        "RETURN_CODES": ", -3 the operators not attached (mlrt_set_learning)",
        "LEARNING_DEFINES": t.NO_DEFINES.replace("{sha256}", data["sha256"])
        .replace("{values}", str(data["values_per_loop"]))
        .replace("{bytes}", f"{data['bytes_per_loop']} bytes"),
        "LEARNING_FIELDS": t.NO_FIELDS,
        "LEARNING_DECLS": t.NO_DECLS,
        "GET_ILC_NOTE": "; rows not yet computed by mlrt_step hold the previous trial's values "
        "(mlrt_ilc_finish() first for the whole update)",
        "FINISH_NOTE": " instead of row by row in mlrt_step() (e.g. in a pause between trials)",
        "INIT_LEARNING": t.NO_INIT,
        "STEP_LEARNING": t.NO_STEP,
        "BOUNDARY": t.NO_BOUNDARY,
        "ROWS": t.NO_ROWS,
        "MAIN_USAGE": " [LEARNING.bin]",
        "MAIN_NOTE": "\n * LEARNING.bin: the norm-optimal operators (default MLRT_LEARNING_FILE in the working folder),\n"
        " * read for controllers 3 and 4 into a static buffer (MLRT_LEARNING_BYTES).",
        "MAIN_ARGC": "argc < 4 || argc > 5",
        "MAIN_LEARNING": t.NO_MAIN,
    }


def build_shared(folder: Path, target: Path | None = None, extra_flags: tuple[str, ...] = ()) -> Path:
    """Compile the sources of `folder` into a shared library (default folder/libmlrt_controller.so)
    with `CFLAGS`; `MlrtInputError` with the compiler's message if that fails."""
    folder = Path(folder)
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        raise MlrtInputError("no C compiler: set CC or install cc")
    target = Path(target) if target is not None else folder / "libmlrt_controller.so"
    cmd = [cc, *CFLAGS, *extra_flags, "-fPIC", "-shared", *(str(folder / f) for f in SOURCE_FILES)]
    proc = subprocess.run([*cmd, "-o", str(target), "-lm"], capture_output=True, text=True, timeout=600)
    if proc.returncode:
        raise MlrtInputError(f"the exported sources did not build ({' '.join(cmd)}):\n{proc.stderr[-4000:]}")
    return target
