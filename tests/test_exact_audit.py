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


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda ci, cii: ci.static_slope_segments(2.5), r"m_max = 2\.5; allowed"),
        (lambda ci, cii: ci.total_slope_segments(-1), r"m_max = -1; allowed"),
        (lambda ci, cii: cii.static_slope_segments(True), r"m_max = True; allowed"),
        (lambda ci, cii: ci.static_slope(0), r"m = 0; allowed: integers >= 1"),
        (lambda ci, cii: ci.total_slope_wall([1, 2, 0]), r"m = 0; allowed"),
        (lambda ci, cii: ci.total_slope_front(1.5), r"m = 1\.5; allowed"),
        (lambda ci, cii: ci.events(True), r"t_max = True; a time must be a number"),
        (lambda ci, cii: cii.front_intervals(True), r"t_max = True"),
    ],
)
def test_layer_indices_and_bool_times_are_refused(call, match):
    # Eq. (e12) at m = 0 is -inf, a bool t_max was taken as 1, a fractional m_max
    # raised a TypeError from range().
    mat = hf.Material()
    ci, cii = exact.empty_constant(mat, 0.1), exact.critical_pile(mat, 0.1, 1.0)
    with pytest.raises(ValueError, match=match):
        call(ci, cii)


def test_front_intervals_up_to_zero_are_empty_in_every_case():
    mat = hf.Material()
    for sol in (
        exact.empty_constant(mat, 0.1),
        exact.critical_pile(mat, 0.1, 1.0),
        exact.empty_linear(mat, 0.1),
    ):
        assert sol.front_intervals(0.0) == []
        # and a short one starts at 0 with positive length
        (t0, t1, *_), *_ = sol.front_intervals(0.1)
        assert t0 == 0.0 and t1 == pytest.approx(0.1)
