"""Command integral filter with amplitude and rate limits (eq. 23).

For a virtual control alpha the filter state (zeta1, zeta2) gives alpha_c = zeta1 and its
derivative alpha_c' = zeta2 without differentiating alpha analytically.
"""

from __future__ import annotations

from pydantic import ConfigDict, Field

from auvctl.core.strict import StrictModel
from auvctl.physics.saturation import smooth_sat, smooth_sat_slope


class FilterParams(StrictModel):
    """Table 3's filter parameters, shared by every virtual control."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    xi: float = Field(0.9, gt=0, description="damping ratio [-]")
    wn: float = Field(20.0, gt=0, description="natural frequency [rad/s]")
    H_M: float = Field(1000.0, gt=0, description="amplitude limit of the filtered command [unit of alpha]")
    H_R: float = Field(500.0, gt=0, description="rate limit of the filtered command [unit of alpha per s]")


def command_filter_rhs(
    alpha: float, zeta1: float, zeta2: float, xi: float, wn: float, amp_M: float, amp_R: float
) -> tuple[float, float]:
    """Return (zeta1', zeta2') of eq. (23) for the input alpha."""
    two_xi_wn = 2.0 * xi * wn
    rate_cmd = wn * wn / two_xi_wn * (smooth_sat(alpha, amp_M) - zeta1)
    return zeta2, two_xi_wn * (smooth_sat(rate_cmd, amp_R) - zeta2)


def command_filter_partials(
    alpha: float, zeta1: float, xi: float, wn: float, amp_M: float, amp_R: float
) -> tuple[float, float, float]:
    """The partials of zeta2' in ``command_filter_rhs`` over (alpha, zeta1, zeta2); zeta1' = zeta2 has slope 1."""
    two_xi_wn = 2.0 * xi * wn
    gain = wn * wn / two_xi_wn
    rate_slope = two_xi_wn * smooth_sat_slope(gain * (smooth_sat(alpha, amp_M) - zeta1), amp_R) * gain
    return rate_slope * smooth_sat_slope(alpha, amp_M), -rate_slope, -two_xi_wn
