"""Run the notebooks and store their outputs in them, small: what the docs show.

    python notebooks/store_outputs.py [notebooks/NAME.ipynb ...]    (default: all of them)

The docs render each notebook from its stored outputs and never run one (docs/conf.py,
``nb_execution_mode = "off"``), so after changing a notebook, or the results it shows, run
this and commit the notebook. Each runs top to bottom with its full studies (not
``MLRT_NOTEBOOK_QUICK``) in a temporary working folder, with figures at `FIGURE_DPI`; each PNG
is then stored as a 256-colour palette image on white, about a third of matplotlib's RGBA
bytes with no visible loss on plots, so that a notebook stays within tests/test_notebooks.py's
``MAX_STORED_OUTPUT``. A cell error stops the run and stores nothing of that notebook.
"""

from __future__ import annotations

import base64
import io
import json
import os
import sys
import tempfile
from pathlib import Path

import nbformat
from nbclient import NotebookClient
from PIL import Image

NOTEBOOKS = Path(__file__).resolve().parent
#: dots per inch of the stored figures: an 11-inch figure is 880 px, the width of a docs page
FIGURE_DPI = 80
CELL_TIMEOUT = 1800  # [s]


def small_png(data: str) -> str:
    """A base64 PNG as a 256-colour palette PNG on white (base64)."""
    image = Image.open(io.BytesIO(base64.b64decode(data))).convert("RGBA")
    white = Image.new("RGBA", image.size, (255, 255, 255, 255))
    flat = Image.alpha_composite(white, image).convert("RGB")
    out = io.BytesIO()
    flat.quantize(256).save(out, format="png", optimize=True)
    return base64.b64encode(out.getvalue()).decode("ascii")


def store(path: Path) -> int:
    """Run the notebook at `path`, store its outputs in it; the bytes of outputs stored."""
    nb = nbformat.read(path, as_version=4)
    with tempfile.TemporaryDirectory() as folder:
        rc = Path(folder) / "matplotlibrc"
        rc.write_text(f"figure.dpi: {FIGURE_DPI}\n", encoding="utf-8")
        env = {k: v for k, v in os.environ.items() if k != "MLRT_NOTEBOOK_QUICK"}
        env["MATPLOTLIBRC"] = str(rc)
        work = Path(folder) / "work"
        work.mkdir()
        client = NotebookClient(
            nb,
            timeout=CELL_TIMEOUT,
            kernel_name="python3",
            record_timing=False,
            resources={"metadata": {"path": str(work)}},
        )
        old = dict(os.environ)
        os.environ.clear()
        os.environ.update(env)  # the kernel is a child process: it inherits this environment
        try:
            client.execute()
        finally:
            os.environ.clear()
            os.environ.update(old)
    for cell in nb.cells:
        for output in cell.get("outputs", []):
            data = output.get("data", {})
            if "image/png" in data:
                data["image/png"] = small_png(data["image/png"])
    nbformat.write(nb, path)
    return sum(len(json.dumps(cell.get("outputs", []))) for cell in nb.cells)


def main(argv: list[str]) -> None:
    paths = [Path(a) for a in argv] or sorted(NOTEBOOKS.glob("*.ipynb"))
    for path in paths:
        print(f"{path.name}: {store(path)} bytes of outputs stored", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
