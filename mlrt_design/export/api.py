"""`export_controller(config, out, precision)`: the controller's C99 sources in a folder, all or nothing.

With ``fmu=True`` the folder also gets mlrt_controller.fmu (`fmu.write_fmu`, FMI 2.0 co-simulation).

The folder is built in a temporary sibling (sources written, compiled once with the strict flags
of `csource.CFLAGS` as a check, the check's library removed; with ``fmu=True`` the FMU's build,
which compiles the same sources with the same flags, is that check), then renamed onto `out`; a previous
export there is replaced, any other non-empty folder refused. `export.json` beside the sources
states what was exported (sizes, signals and units, the law).
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path

from mlrt_design import __version__
from mlrt_design import _validate as v
from mlrt_design.config import Config
from mlrt_design.errors import MlrtInputError
from mlrt_design.export.controller import ExportedController, exported_controller
from mlrt_design.export.csource import CFLAGS, PRECISIONS, build_shared, state_bytes, write_sources
from mlrt_design.export.learning import norm_optimal_storage

__all__ = ["export_controller", "describe", "MARKER"]

#: the file that marks a folder as an export (a later export may replace such a folder)
MARKER = "export.json"


def describe(
    ctrl: ExportedController,
    precision: str,
    config: Config,
    files: list[str],
    learning_data: dict | None = None,
) -> dict:
    """What an export holds: signals with units, sizes, the law, the configuration's digest;
    learning_data: the norm-optimal operators' file (`learning.write_learning_data`), if any."""
    real = 8 if precision == "double" else 4
    return {
        "version": __version__,
        "config_digest": config.digest(),
        "precision": precision,
        "casadi_real": PRECISIONS[precision],
        "cflags": list(CFLAGS),
        "axes": list(ctrl.axes),
        "sample_time_s": ctrl.sample_time,
        "inputs": {
            "raw": f"{ctrl.n_raw} raw sensor samples per axis and sample, oldest first, the newest at "
            "the sample instant [m for x, y, z; rad for alpha, beta, gamma]",
            "ref": "reference pose per axis at the sample [m, rad] (an input, not generated)",
            "k": f"trial clock: the sample's index in the trial, 0..{ctrl.n_trial - 1}",
        },
        "outputs": {
            "currents": f"{ctrl.n_phases} phase currents [A]",
            "wrench": "applied command s*u per axis [N, N m]",
            "scale": "s in [0, 1] of the current limit [-]",
            "measured": "median-filtered position [m, rad]",
            "u_net": "u_PID - u_d before the delay [N, N m]",
            "u_d": "observer's compensation [N, N m]",
        },
        "median_window": ctrl.n_window,
        "trial_samples": ctrl.n_trial,
        "state_values": {"pid": ctrl.n_pid, "observer": ctrl.n_observer, "delay": ctrl.n_delay},
        "state_bytes_lp64": state_bytes(ctrl, precision),
        "ilc_memory_bytes": 2 * ctrl.n_axes * ctrl.n_trial * real,
        "learning_law": ctrl.law,
        "ilc_filtering": ctrl.filtering,
        "norm_optimal_if_exported": norm_optimal_storage(ctrl.n_trial, ctrl.n_axes, real),
        **(
            {
                "learning_data": learning_data,
                "learning_update": "mlrt_trial_boundary stores [u_k; e_k] per axis; mlrt_step at sample k "
                f"computes row k of u_(k+1) = W [u_k; e_k] per axis ({2 * ctrl.n_trial} multiply-adds per "
                "axis and sample, mlrt_ilc_row); mlrt_ilc_finish computes the remaining rows at once",
            }
            if learning_data
            else {}
        ),
        "allocation": "Gamma surrogate (magnetics.surrogate) at the measured pose, minimum-norm "
        "pseudo-inverse, direction-preserving scaling to the current limit",
        "current_limit_A": config.actuation.current_limit,
        "files": files,
    }


def _check_out(out: Path) -> None:
    if out.exists() and not out.is_dir():
        raise MlrtInputError(f"`--out` must be a directory; got {str(out)!r}, which is a file")
    if out.is_dir() and any(out.iterdir()) and not (out / MARKER).exists():
        raise MlrtInputError(
            f"`--out` must be a new or empty folder, or a previous export (with {MARKER}); "
            f"got {str(out)!r}, which holds other files"
        )
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir() or not os.access(parent, os.W_OK):
        raise MlrtInputError(f"`--out` must be in a writable folder; got {str(out)!r}")


def export_controller(
    config: Config,
    out: str | Path,
    precision: str = "double",
    *,
    fmu: bool = False,
    trial_samples: int | None = None,
) -> dict:
    """Write the exported controller's sources into `out` (module docstring); returns `describe`.

    trial_samples (the ILC's trial memory per axis) defaults to the Track1/Track2 trial (2000 at 1 kHz);
    400 for the circle.

    Raises
    ------
    MlrtInputError
        Bad `precision`, `out` or `trial_samples`; `ExportUnsupported` (a subclass) for a configuration the
        exporter cannot express (the learning law), naming it; the sources not building.
    """
    if precision not in PRECISIONS:
        raise MlrtInputError(f"`--precision` must be one of {', '.join(PRECISIONS)}; got {precision!r}")
    out = Path(out).absolute()
    _check_out(out)
    if fmu:
        from mlrt_design.export.fmu import fmi_headers

        fmi_headers()  # FMPy present, before the slow part
    if trial_samples is not None:
        v.positive_int("--trial-samples", trial_samples, minimum=3)
    ctrl = exported_controller(config, trial_samples)
    tmp = Path(tempfile.mkdtemp(prefix=f".tmp-{out.name}-", dir=out.parent))
    try:
        os.chmod(tmp, 0o755)  # mkdtemp's 0700 is for the staging only
        meta = {
            "version": __version__,
            "digest": config.digest(),
            "current_limit": config.actuation.current_limit,
            "gamma": "Gamma: the wrench-map surrogate, valid in its box, the working range widened x1.5; "
            "it extrapolates outside",
        }
        files = write_sources(ctrl, tmp, precision, meta)
        if fmu:
            from mlrt_design.export.fmu import MODEL_IDENTIFIER, write_fmu

            # its shared library is the sources (and the FMI wrapper) compiled with CFLAGS: the check
            write_fmu(ctrl, tmp, tmp / f"{MODEL_IDENTIFIER}.fmu", meta)
            files.append(f"{MODEL_IDENTIFIER}.fmu")
        else:
            with tempfile.TemporaryDirectory() as build:
                build_shared(tmp, Path(build) / "libmlrt_controller.so")
        info = describe(ctrl, precision, config, [*files, MARKER], meta.get("learning_data"))
        (tmp / MARKER).write_text(json.dumps(info, indent=2) + "\n")
        old = None
        if out.exists():
            old = out.with_name(f".old-{out.name}-{os.getpid()}")
            os.rename(out, old)
        os.rename(tmp, out)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return info
