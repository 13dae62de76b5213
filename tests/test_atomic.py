"""`mlrt_design._atomic`, the one writer of files: all or nothing, nothing left behind."""

from __future__ import annotations

import os
import stat
import subprocess
import sys

import numpy as np
import pytest

from mlrt_design._atomic import TMP_PREFIX, write_atomically, write_bytes_atomically, write_path_atomically


def test_a_file_written_through_a_handle_is_the_same_as_written_directly(tmp_path):
    values = np.linspace(0.0, 1.0, 7)
    np.save(tmp_path / "direct.npy", values)
    path = write_atomically(tmp_path / "atomic.npy", lambda handle: np.save(handle, values))
    assert path.read_bytes() == (tmp_path / "direct.npy").read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["atomic.npy", "direct.npy"]


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    target = write_bytes_atomically(tmp_path / "a.bin", b"old")
    with pytest.raises(ZeroDivisionError):
        write_atomically(target, lambda handle: (handle.write(b"half"), 1 / 0))
    with pytest.raises(subprocess.CalledProcessError):
        write_path_atomically(
            target, lambda tmp: subprocess.run([sys.executable, "-c", "raise SystemExit(3)"], check=True)
        )
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["a.bin"]


def test_a_tool_writing_to_a_path_of_its_own(tmp_path):
    code = "import sys; open(sys.argv[1], 'w').write('built')"
    path = write_path_atomically(
        tmp_path / "out.so", lambda tmp: subprocess.run([sys.executable, "-c", code, str(tmp)], check=True)
    )
    assert path.read_text() == "built"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(TMP_PREFIX)]


@pytest.mark.skipif(os.name != "posix", reason="POSIX permission bits")
def test_files_get_the_permissions_of_an_ordinary_new_file(tmp_path):
    umask = os.umask(0o022)
    os.umask(umask)
    path = write_bytes_atomically(tmp_path / "a.txt", b"x")
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~umask
