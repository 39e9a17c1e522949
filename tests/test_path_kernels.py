"""The compiled nearest-point search and preview (whipple_rl/paths/_kernels.py) against the python
reference methods they mirror, on open, closed and waypoint paths with every element type."""
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from whipple_rl.paths import Arc, LaneChange, Line, Path, random_path
from whipple_rl.paths import _kernels as kernels, path as path_module
from whipple_rl.paths.benchmark import benchmark_path
from whipple_rl.paths.preview import python_lateral_offsets

pytestmark = pytest.mark.skipif(path_module._kernels() is None, reason="numba not installed")


def _paths():
    rng = np.random.default_rng(3)
    out = [random_path(rng, part=p) for p in (1, 2, 3, 4)]
    out.append(benchmark_path())                                            # closed, full circle
    out.append(Path.from_waypoints([[0, 0], [10, 2], [20, -3], [30, 5], [35, 15]]))
    out.append(Path.from_waypoints([[0, 0], [10, 0], [10, 10], [0, 10]], closed=True))
    out.append(Path.from_elements([Line(3.0), Arc(2.0, 1.5 * math.pi), LaneChange(6.0, -2.0), Line(2.0)]))
    return out


def _rider(path, offset, n=600, seed=0):
    """Points weaving +-offset m about the path (and a little past both ends)."""
    s = np.linspace(-2.0, path.length + 2.0, n)
    th = path.heading(np.clip(s, 0.0, path.length))
    lat = offset * np.sin(0.37 * s + seed)
    return path.position(s) + lat[:, None] * np.stack([-np.sin(th), np.cos(th)], axis=-1), s


@pytest.mark.parametrize("index", range(8))
def test_compiled_local_search_gives_the_python_result(index):
    path = _paths()[index]
    worst, compared = 0.0, 0
    for offset in (0.2, 1.5, 3.4):
        points, s_true = _rider(path, offset)
        hint = 0.0
        for (px, py), s in zip(points.tolist(), s_true):
            for h in (hint, float(s) + 4.0):          # the tracked hint, and one the rider is 4 m behind
                ref = path._project_local(px, py, h, path_module.DEFAULT_WINDOW)
                got = path._project_local_compiled(px, py, h, path_module.DEFAULT_WINDOW)
                assert (ref[0] is None) == (got[0] is None)
                if ref[0] is not None:
                    assert got[0] == pytest.approx(ref[0], abs=1e-12)
                    worst = max(worst, abs(got[1] - ref[1]))
                    compared += 1
            hint = ref[0] if ref[0] is not None else hint
    assert compared > 1000
    assert worst < 1e-12


@pytest.mark.parametrize("index", range(8))
def test_compiled_preview_gives_the_python_result(index):
    path = _paths()[index]
    points, s_true = _rider(path, 0.8, n=200)
    for i, ((px, py), s) in enumerate(zip(points.tolist(), s_true)):
        args = (float(s) - 1.0, px, py, 0.4 * math.sin(i), 0.5 + i % 4, 4)
        ref = np.array(python_lateral_offsets(path._point, *args))
        got = path._lateral_offsets(*args)
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)
        got32 = path._lateral_offsets(*args, out=np.empty(5, dtype=np.float32))
        np.testing.assert_array_equal(got32, ref.astype(np.float32))


def test_a_fresh_path_fills_samples_and_tables_on_request_and_keeps_them_lazy():
    rng = np.random.default_rng(11)
    path = random_path(rng, part=4, min_length=400.0)
    tabulated = [e for e in path.elements if isinstance(e, LaneChange)]
    assert tabulated
    s, d = path.nearest(path.position(300.0) + np.array([0.0, 0.3]), s_hint=300.5)
    assert abs(s - 300.0) < 1.0 and d < 0.4
    # only the blocks and tables near s = 300 m were computed
    assert 0 < sum(path._block_done) < len(path._block_done)
    E = path._flat_data[0]
    ready = [E[k, kernels.K_READY] for k, e in enumerate(path.elements) if isinstance(e, LaneChange)]
    assert ready.count(1.0) < len(ready)
    # and what was filled agrees with the python samples
    X = path._flat_data[4]
    done_blocks = [b for b in range(len(path._block_done)) if path._block_done[b]]
    for b in done_blocks:
        i0, i1 = b * 64, min(b * 64 + 64, path._ns)
        np.testing.assert_array_equal(X[i0:i1], np.array(path._sx_list[i0:i1]))


def test_nearest_takes_the_kernel_for_array_points_and_the_python_checks_otherwise():
    path = _paths()[0]
    point = path.position(10.0) + np.array([0.1, -0.2])
    s1, d1 = path.nearest(point, s_hint=9.8)            # builds the arrays
    s2, d2 = path.nearest(point, s_hint=9.8)            # straight to the kernel
    s3, d3 = path.nearest(tuple(point.tolist()), s_hint=9.8)
    assert (s1, d1) == (s2, d2) == (s3, d3)
    with pytest.raises(ValueError, match="finite"):
        path.nearest(np.array([np.nan, 0.0]), s_hint=9.8)
    with pytest.raises(ValueError, match="s_hint"):
        path.nearest(point, s_hint=float("inf"))


def test_without_numba_the_python_search_runs_and_agrees():
    code = ("import numpy as np\n"
            "from whipple_rl.paths import random_path, path as pm\n"
            "p = random_path(np.random.default_rng(5), part=3)\n"
            "print(pm._kernels() is None, repr(p.nearest(np.array([20.0, 1.0]), s_hint=19.0)))\n")
    env = dict(os.environ, WHIPPLE_RL_NO_NUMBA="1")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    no_numba, result = out.stdout.split(" ", 1)
    assert no_numba == "True"
    p = random_path(np.random.default_rng(5), part=3)
    s, d = eval(result)
    s_ref, d_ref = p.nearest(np.array([20.0, 1.0]), s_hint=19.0)
    assert s == pytest.approx(s_ref, abs=1e-12) and d == pytest.approx(d_ref, abs=1e-12)


def test_kernels_that_fail_their_check_are_not_used_and_say_so(monkeypatch):
    monkeypatch.setattr(path_module, "_KERNELS", [])
    monkeypatch.setattr(kernels, "project_local", lambda *a: (kernels.OK, 0.0, 0.0, -1))   # a wrong kernel
    with pytest.warns(RuntimeWarning, match="python search runs instead"):
        assert path_module._kernels() is None
    path = _paths()[0]
    s, d = path.nearest(path.position(5.0) + np.array([0.0, 0.2]), s_hint=5.0)   # python, right answer
    assert abs(s - 5.0) < 0.5 and 0.0 < d < 0.3
    monkeypatch.setattr(path_module, "_KERNELS", [])
    monkeypatch.setattr(kernels, "project_local", lambda *a: 1 / 0)                  # one that raises
    with pytest.warns(RuntimeWarning, match="ZeroDivisionError"):
        assert path_module._kernels() is None
