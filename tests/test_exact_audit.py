"""Regressions of the closed forms found by an audit."""

import numpy as np
import pytest

import heapflow as hf
from heapflow import exact


def test_times_beyond_the_layer_index_range_are_refused():
    # t = 1e38 t2 is more layers than an int64 counts: the cast gave garbage and
    # case (i) put the front at -v t (the jump front of t < t1), case (ii) near 0.
    mat = hf.Material()
    ci = exact.empty_constant(mat, 0.1)
    cii = exact.critical_pile(mat, 0.1, 1.0)
    for sol in (ci, cii):
        for f in (sol.front, sol.wall_height, lambda t, s=sol: s.h(-1.0, t)):
            with pytest.raises(ValueError, match="beyond the closed forms' range"):
                f(1e38)
    # Just inside, the front still follows its square-root law (ERRATA 5).
    t = 1e30
    assert float(ci.front(t)) == pytest.approx(float(ci.asymptotic_front(t)), rel=1e-9)
    assert float(cii.front(t)) == pytest.approx(float(ci.asymptotic_front(t)), rel=1e-9)
    assert np.isfinite(ci.r(-1.0, t))
