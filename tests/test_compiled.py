"""Generated C: same values and derivatives as the CasADi function, cached on disk."""

from __future__ import annotations

import casadi as ca
import numpy as np

from predyn import codegen as compiled


def test_compiled_function_and_its_jacobian_match_and_are_cached(tmp_path, monkeypatch):
    monkeypatch.setenv("PREDYN_CACHE_DIR", str(tmp_path))
    x = ca.SX.sym("x", 3)
    fn = ca.Function("toy", [x], [ca.vertcat(ca.sin(x[0]) * x[1], x[2] ** 3)])
    fast = compiled.compile_function(fn, flags=("-O0",), jacobian=True)
    libs = list(tmp_path.glob("toy_*.so"))
    assert len(libs) == 1
    stamp = libs[0].stat().st_mtime_ns
    value = np.array([0.3, -1.2, 2.0])
    assert np.allclose(np.asarray(fast(value)).ravel(), np.asarray(fn(value)).ravel(), rtol=0, atol=1e-15)
    xm = ca.MX.sym("x", 3)
    jac_fast = ca.Function("jf", [xm], [ca.jacobian(fast(xm), xm)])
    jac_ref = ca.Function("jr", [xm], [ca.jacobian(fn(xm), xm)])
    assert np.allclose(np.asarray(jac_fast(value)), np.asarray(jac_ref(value)), rtol=0, atol=1e-15)
    compiled.compile_function(fn, flags=("-O0",), jacobian=True)  # a second time: from the cache
    assert libs[0].stat().st_mtime_ns == stamp and len(list(tmp_path.glob("toy_*.so"))) == 1
