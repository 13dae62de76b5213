"""A malformed scheduler address: one line on stderr, exit 2, and no half-built Client left behind."""

import subprocess
import sys

import pytest

from mlrt_design.errors import MlrtInputError
from mlrt_design.study.executors import DaskExecutor

pytest.importorskip("distributed")


@pytest.mark.parametrize("address", ["notaurl", "tcp://127.0.0.1", "tcp://host:port"])
def test_malformed_address_is_refused_before_a_client_exists(address):
    executor = DaskExecutor(address)
    with pytest.raises(MlrtInputError, match="`--scheduler` must be a Dask scheduler address"):
        executor.open()
    assert executor._client is None


def test_cli_malformed_scheduler_prints_one_line_and_no_client_traceback(tmp_path):
    """The distributed Client's __del__ used to print a traceback after a 20 s wait on this path."""
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "mlrt_design.cli",
            "montecarlo",
            "-n",
            "2",
            "--out",
            str(tmp_path / "mc"),
            "--scheduler",
            "notaurl",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    assert "`--scheduler`" in lines[0] and "notaurl" in lines[0]
    assert not (tmp_path / "mc").exists()
