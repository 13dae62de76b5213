"""Every notebook in notebooks/ runs top to bottom on the installed package, and is stored small.

Executed with nbclient in a temporary working folder (a notebook that writes files leaves
nothing in the repository); a cell error fails the test with the cell's traceback. A notebook
writes its files only under its working folder's `_outputs/` (notebooks/_outputs/ is ignored by git).
"""

import json
from pathlib import Path

import pytest

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))
#: stored outputs per notebook [bytes]: a few small figures and tables; more means outputs
#: were committed that belong in the report (or a figure saved at screen resolution ×4)
MAX_STORED_OUTPUT = 300_000
CELL_TIMEOUT = 300  # [s]
#: notebooks whose studies have a size read this and run a handful of samples (04_robustness:
#: a few built tables and a 3 × 2 sweep instead of a few hundred and 8 × 6)
QUICK_ENV = "MLRT_NOTEBOOK_QUICK"
#: the one folder (relative to the notebook's working folder) a notebook writes its files to
OUTPUTS = "_outputs"


def _stored_output_bytes(nb: dict) -> int:
    return sum(len(json.dumps(cell.get("outputs", []))) for cell in nb["cells"])


def test_there_are_notebooks():
    assert NOTEBOOKS, "notebooks/ holds no *.ipynb"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_is_stored_small(path):
    nb = json.loads(path.read_text(encoding="utf-8"))
    size = _stored_output_bytes(nb)
    assert size <= MAX_STORED_OUTPUT, (
        f"{path.name}: {size} bytes of stored outputs (limit {MAX_STORED_OUTPUT})"
    )


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs(path, tmp_path, monkeypatch):
    import nbformat
    from nbclient import NotebookClient

    # the kernel is a child process: it inherits this environment
    monkeypatch.setenv(QUICK_ENV, "1")
    nb = nbformat.read(path, as_version=4)
    client = NotebookClient(
        nb, timeout=CELL_TIMEOUT, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
    )
    client.execute()
    errors = [
        o
        for cell in nb.cells
        if cell.cell_type == "code"
        for o in cell.get("outputs", [])
        if o.output_type == "error"
    ]
    assert not errors
    stray = [p.name for p in tmp_path.iterdir() if p.name != OUTPUTS]
    assert not stray, f"{path.name} wrote {stray} outside {OUTPUTS}/"
