"""Regressions of the exact solver found by an audit (inflow steps, dense output)."""

import numpy as np
import pytest

import heapflow as hf
from heapflow.tracking import run_exact
from heapflow.tracking.state import Static


def test_a_straight_piece_written_in_steps_leaves_no_nodes():
    # A tail freezing at a constant slope writes one piece per event: the old end
    # must go where the next piece continues it in a straight line.
    st = Static((-1.0, 0.0), (0.0, 0.0))

    def line(x):
        return 0.5 * x + 0.6

    st = st.with_piece(-0.5, line(-0.5), -0.4, line(-0.4), merge=True)
    for xa in (-0.6, -0.7, -0.8):
        xb = st.x[1]
        st = st.with_piece(xa, line(xa), xb, line(xb), merge=True)
    assert st.x == (-1.0, -0.8, -0.4, 0.0)
    # A true corner stays.
    corner = Static((-1.0, -0.5, 0.0), (0.0, 0.25, 0.25)).with_piece(
        -0.5, 0.25, -0.3, 0.45, merge=True
    )
    assert -0.5 in corner.x
    # Without merge nothing changes.
    plain = Static((-1.0, 0.0), (0.0, 0.0)).with_piece(-0.5, 0.25, -0.4, 0.3)
    plain = plain.with_piece(-0.6, 0.2, -0.5, 0.25)
    assert -0.5 in plain.x


@pytest.mark.parametrize("width", [1e-6, 1e-7])
def test_a_steep_step_down_of_the_inflow_does_not_multiply_events(width):
    # r0 drops from 0.3 to 0.1 within `width`: the layer runs dry below the step,
    # a tail freezes grains at a constant slope and the lower edge of the part
    # above advances over them. Each event used to leave a static node that the
    # edge met later as an event making a new h break: 1e-6 stopped at 501 breaks,
    # 1e-7 ran for ever (1.9 GB after 7 minutes).
    p = hf.Problem(inflow=hf.TableInflow(t=(0.0, 1.0, 1.0 + width), r0=(0.3, 0.3, 0.1)))
    try:
        run = run_exact(p, 2.5)
    except ValueError as exc:
        # What comes later (a flat r = 0 stretch at t ~ 2.55) is a documented
        # refusal; it must not be the break cascade.
        assert "breaks" not in str(exc) and "events" not in str(exc)
    else:
        assert len(run.events) < 100
        assert max(len(s.static.x) for s in run.snapshots) < 50


def test_dense_output_only_inside_the_solved_interval():
    p = hf.Problem(inflow=hf.ConstantInflow(r0=0.1))
    sol = hf.solve(p, 2.0, method="exact")
    r, h = sol.sol(2.0)  # t_end itself is fine
    assert r.integral() + h.integral() == pytest.approx(0.2, rel=1e-12)
    # Beyond t_end the last snapshot was moved on past unhandled events: at t = 20
    # it held 5.98 grains for 2.0 poured, with no error.
    for bad in (2.5, 20.0, -1.0, np.nan, np.inf):
        with pytest.raises(ValueError, match=r"t = .*\[0, t_end\]"):
            sol.sol(bad)
    with pytest.raises(ValueError, match="one time"):
        sol.sol(np.array([1.0, 1.5]))
    # A t_eval that stops early does not shorten the dense output.
    early = hf.solve(p, 2.0, method="exact", t_eval=[0.0, 1.0])
    assert early.sol(2.0)[1].integral() > 0.0
