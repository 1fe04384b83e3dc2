"""U = V0: the heavy elastica with its tension shifted (validation/belt_steady.py).

The boundary-value problem is checked against an independent integration of the same
equations from the touchdown (scipy's solve_ivp, tight tolerances), the measurements on
curves whose angles and crossing are known in closed form.  The simulated sheet at U = V0
is not stationary in the cases tried (docs/ground.md, "The belt at U = V0"): the slow test
checks what the row reports, not a match that does not happen.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from sheetfold.validation import belt_steady as bs


@pytest.mark.parametrize("height, laid, shift", [(3.0, 0.0, 0.75), (3.0, 1.0, 0.03),
                                                 (9.0, 0.0, 0.09)])
def test_the_heavy_elastica_meets_the_feed_when_integrated_from_the_touchdown(height, laid,
                                                                               shift):
    # Shooting from the touchdown (x0, 0, pi, 0) with the solution's R and L must land on
    # the feed (0, H) pointing down: solve_bvp's tolerance 1e-8 and the integration's 1e-11
    # leave ~1e-7 l_c; 1e-5 is well above that and far below the 0.01 l_c.  (Not
    # with a taut sheet: with effective tension T0 the shot grows errors like
    # exp(sqrt(T0) L), 1e6 at T0 = 2, H = 9, so the cases keep T0 <= 1.)
    e = bs.heavy_elastica(height, laid, shift)
    effective, g_y0 = laid - shift, -e.reaction

    def rhs(s, q):
        return [math.cos(q[2]), math.sin(q[2]), q[3],
                -math.sin(q[2]) * effective - math.cos(q[2]) * (g_y0 + s)]

    end = solve_ivp(rhs, (0.0, e.length), [e.touchdown_offset, 0.0, math.pi, 0.0],
                    rtol=1e-11, atol=1e-12).y[:, -1]
    assert np.allclose(end[:3], [0.0, height, 0.5 * math.pi], atol=1e-5)
    assert e.reaction > 0  # the belt pushes up at the touchdown


def test_more_laid_tension_pulls_the_touchdown_downstream():
    # the family in the laid tension: the offset grows with it (a tauter laid sheet drags
    # the bend out), and the shift only enters as T_laid - V0^2 / (g l_c)
    offsets = [bs.heavy_elastica(3.0, t, 0.75).touchdown_offset for t in (0.0, 0.5, 1.0, 2.0)]
    assert np.all(np.diff(offsets) > 0)
    a, b = bs.heavy_elastica(3.0, 1.0, 0.75), bs.heavy_elastica(3.0, 0.25, 0.0)
    assert a.touchdown_offset == pytest.approx(b.touchdown_offset, abs=1e-9)


def test_tangent_from_feed_and_touchdown_on_known_curves():
    # A sheet hanging straight down 2 m from the feed (0, 3), then a quarter circle of
    # radius 1 to the ground: theta = pi/2 (the tangent towards the feed, up) on the
    # straight part, and the angle turns by pi/2 over the arc; its lowest point
    # (1, 0), where it lies on along the ground, is where it reaches y = 0.  Discretised at 1e-4 m: errors O(1e-4).
    s = np.arange(0.0, 2.0 + 0.5 * math.pi, 1e-4)
    phi = np.clip(s - 2.0, 0.0, None)  # arc angle
    x = np.where(s < 2.0, 0.0, 1.0 - np.cos(phi))
    y = np.where(s < 2.0, 3.0 - s, 1.0 - np.sin(phi))
    flat = np.column_stack([np.arange(1.0, 2.0, 1e-4), np.zeros(10000)])  # on the ground
    pos = np.vstack([flat[::-1], np.column_stack([x, y])[::-1]])  # the top particle is last
    grid = np.array([0.5, 1.5, 2.0 + 0.25 * math.pi])
    theta = bs.tangent_from_feed(pos, (0.0, 3.0), grid)
    assert np.allclose(theta, [0.5 * math.pi, 0.5 * math.pi, 0.75 * math.pi], atol=1e-3)
    assert bs.touchdown_x(pos, 0.0) == pytest.approx(1.0, abs=1e-4)



def test_the_touchdown_level_is_measured_alike_on_the_theory_and_on_particles():
    # at_level(theory, 0) is the true touchdown (x(0), L) exactly; at the frames' level the
    # tangential approach puts it 0.3-0.5 l_c upstream (measured at T0 = 0, H = 3: 0.38 l_c
    # in x), which a comparison of a frame's touchdown with x(0) would count as error.
    # The theory's own curve read as particles (2001 nodes, 2e-3 l_c apart) gives the same
    # offset as at_level (linear interpolation on both: 1e-9) and the same hanging length
    # to the chords' shortfall on the arc, L (kappa ds)^2 / 24 ~ 7e-7 at kappa ~ 1 / l_c.
    e = bs.heavy_elastica(3.0, 0.0, 0.0)
    assert bs.at_level(e, 0.0) == pytest.approx((e.touchdown_offset, e.length), abs=1e-12)
    x, length = bs.at_level(e, bs.TOUCH_LEVEL_LC)
    assert 0.2 < e.touchdown_offset - x < 0.6 and 0.2 < e.length - length < 0.6
    pos = np.column_stack([e.x, e.y])  # from the touchdown up: the top particle is last
    assert bs.touchdown_x(pos, bs.TOUCH_LEVEL_LC) == pytest.approx(x, abs=1e-9)
    assert bs.hanging_length(pos, (0.0, 3.0), bs.TOUCH_LEVEL_LC) == pytest.approx(
        length, abs=1e-6)


def test_the_stationary_family_needs_a_least_length_of_hanging_sheet():
    # Followed into compression the family turns back in hanging length before it ends:
    # its member of least hanging length has longer members on both sides (a limit point,
    # where stationary shapes are at best marginally stable), and it lies in compression
    # of about B / l_c^2 (docs/ground.md).  Every member needs more sheet than the straight
    # drop H.
    end = bs.family_end(3.0)
    assert -1.2 < end.effective_tension < -0.5 and end.hanging_length > 3.0
    for side in (-0.05, 0.05):
        other = bs.heavy_elastica(3.0, end.effective_tension + side, 0.0)
        assert bs.at_level(other, bs.TOUCH_LEVEL_LC)[1] > end.hanging_length


@pytest.mark.slow
def test_the_u_equals_v0_row_reports_the_laid_sheet_and_the_shape():
    # U = V0 lays one layer (laid contour per belt length 1 within 1e-3: the sheet lies
    # flat at its rest length, stretched by ~1e-9), and the row says whether the shape
    # is stationary and what the theory gives at the measured tension
    row = bs.steady_row(0.1, fed_length_lc=20.0)
    assert row["laid_ratio_sim"] == pytest.approx(1.0, abs=1e-3)
    assert row["stationary"] == (row["theta_change_rad"] < bs.STATIONARY_RAD)
    assert math.isfinite(row["laid_tension"]) and math.isfinite(row["touchdown_offset_sim_lc"])
    # the hanging length to the touchdown level exceeds the drop H = 3 l_c and the
    # horizontal run to the touchdown, both measured on the same frames (their difference is
    # the measured shape's, docs/ground.md), and the family's end is the one at H = 3 l_c
    assert row["hanging_length_sim_lc"] >= math.hypot(3.0 - bs.TOUCH_LEVEL_LC,
                                                      row["touchdown_offset_sim_lc"]) - 1e-9
    assert row["family_end_hanging_length_lc"] == pytest.approx(bs.family_end(3.0).hanging_length)


def _family_problem(froude: float = 0.1):
    import dataclasses

    p = bs.problem(froude, 3.0, 0.125, 10.0)
    num = p.numerics
    return p.replace(numerics=dataclasses.replace(
        num, options=dataclasses.replace(num.options, ramp_length_lc=0.0)))


def test_a_start_on_the_stationary_shape_lies_on_it_and_flows_along_it():
    # start_on: the held particles hang from the feed point a0 apart moving at (0, -V0)
    # (feeding.check_start_shape accepts it), every particle lies on the theory's curve or
    # on the belt (the held ones aside: on the feed line), every segment is a0 stretched by the theory's tension there
    # (strains ~1e-6: the chords to 1e-9 relative), every hanging particle moves at V0 and
    # the laid ones at the belt's speed
    from sheetfold.feeding import check_start_shape

    p = _family_problem()
    l_c, a0 = p.derived.gravitobending_length, p.numerics.spacing
    e = bs.heavy_elastica(3.0, 1.0, p.feed.speed ** 2 / (p.sheet.gravity * l_c))
    pos, vel = bs.start_on(p, e, 1.0, 8.0)
    check_start_shape(p, pos, vel)
    seg = np.hypot(*np.diff(pos, axis=0).T) / a0 - 1.0
    weight = p.sheet.mass_per_length * p.sheet.gravity * l_c
    laid_strain = 1.0 * weight / (p.derived.axial_stiffness * a0)
    assert seg.max() < 1e-5 and seg.min() > 0.0  # stretched: the sheet is in tension
    assert seg[0] == pytest.approx(laid_strain, rel=1e-3)  # the far laid segment: T_laid
    curve = np.column_stack([e.x, e.y])
    hanging = pos[:-2][pos[:-2, 1] > 0.0] / l_c  # not the two held (on the feed line)
    gaps = np.hypot(*(hanging[:, None, :] - curve[None, :, :]).transpose(2, 0, 1)).min(axis=1)
    assert gaps.max() < 1.5e-3  # nodes 2.1e-3 l_c apart: at most half that from one
    speed = np.hypot(*vel.T)
    assert np.allclose(speed, p.feed.speed, rtol=1e-12)
    laid = pos[:, 1] <= 0.0
    assert np.all(vel[laid] == [p.ground.belt_speed, 0.0]) and laid.sum() >= 8.0 * l_c / a0


def test_a_start_shape_that_does_not_fit_the_feed_is_refused():
    from sheetfold.feeding import check_start_shape

    p = _family_problem()
    e = bs.heavy_elastica(3.0, 0.03, 0.03)
    pos, vel = bs.start_on(p, e, 0.03, 8.0)
    with pytest.raises(ValueError, match="spacing"):
        check_start_shape(p, pos * 1.01, vel)
    with pytest.raises(ValueError, match="feed point"):
        check_start_shape(p, pos + [1e-3, 0.0], vel)
    with pytest.raises(ValueError, match="ramp_length_lc"):
        check_start_shape(bs.problem(0.1, 3.0, 0.125, 10.0), pos, vel)


@pytest.mark.slow
def test_started_on_the_untensioned_stationary_shape_the_sheet_stays_on_it():
    # Started on the shape of T0 = 0 at V0/sqrt(gH) = 0.1 (10 l_c fed, fast): the touchdown
    # offset within the 0.01 l_c of the theory's (measured +0.009) and the shape
    # within its 0.02 l_c (measured 0.0019).  Not stationary to the 1e-3 rad
    # (measured 0.0066 rad per l_c / V0): that is reported, not asserted.
    row = bs.family_row(0.1, 0.0)
    assert abs(row["touchdown_offset_sim_lc"] - row["touchdown_offset_theory_lc"]) <= \
        bs.OFFSET_TOL_LC
    assert row["shape_error_lc"] <= bs.SHAPE_TOL_LC
