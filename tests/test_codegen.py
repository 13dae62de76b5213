"""The compile cache: a Function compiled once however many processes or threads ask for it."""

import threading

import casadi as ca
import numpy as np
import pytest

from mlrt_design import _codegen


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("MLRT_DESIGN_CACHE", str(tmp_path))
    if _codegen.compiler() is None:
        pytest.skip("no C compiler")
    return tmp_path


def test_concurrent_requests_build_and_compile_once(cache):
    """Four threads ask for the same uncached Function at once (as two test workers, or a study's
    pool, do at their start): one builds and compiles it, the others wait on its lock and load the
    object; every caller gets the compiled Function with the same numbers."""
    x = ca.SX.sym("x", 3)
    builds, results = [], []
    start = threading.Barrier(4)

    def build():
        builds.append(threading.get_ident())
        return ca.Function("lock_probe", [x], [ca.sin(x) * 2.0])

    def ask():
        start.wait()
        fn, how = _codegen.compiled_by_key("lock_probe", "the same key", build)
        results.append((how, np.asarray(fn(np.array([0.1, 0.2, 0.3]))).ravel()))

    threads = [threading.Thread(target=ask) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120)
    assert len(builds) == 1
    assert [how for how, _ in results] == ["c"] * 4
    for _, values in results:
        np.testing.assert_array_equal(values, 2.0 * np.sin([0.1, 0.2, 0.3]))
    assert len(list(cache.glob("lock_probe_k*.so"))) == 1


def test_the_lock_makes_the_second_builder_wait(cache):
    target = cache / "probe.so"
    order = []
    inside = threading.Event()

    def first():
        with _codegen.one_builder(target):
            inside.set()
            order.append("first in")
            threading.Event().wait(0.3)
            target.write_bytes(b"built")
            order.append("first out")

    def second():
        inside.wait()
        with _codegen.one_builder(target):
            order.append("second in: " + ("built" if target.exists() else "missing"))

    a, b = threading.Thread(target=first), threading.Thread(target=second)
    a.start()
    b.start()
    a.join()
    b.join()
    assert order == ["first in", "first out", "second in: built"]
