"""Linear active disturbance rejection control of depth through pitch, by bandwidth
parameterisation (Gao, "Scaling and bandwidth-parameterization based controller tuning",
ACC 2003).

A cascade of two linear ADRC loops, each lumping everything it does not model into a
"total disturbance" f that an extended state observer (ESO) estimates and the law cancels:

* depth, first order: z' = f_z + b_z theta, b_z = -U (from z' = w - U theta of eq. (4));
  ESO on (z, f_z) with gains l1 = 2 w_oz, l2 = w_oz^2 (both observer poles at -w_oz), fed the
  measured pitch; law theta_d = sat((w_cz (z_ref - z1) - z2) / b_z, theta_max)     (ADRC-1)
* pitch, second order: theta'' = f_theta + b_theta delta, b_theta = B[q] of eq. (4);
  ESO on (theta, theta', f_theta) with beta1 = 3 w_o, beta2 = 3 w_o^2, beta3 = w_o^3
  (observer poles at -w_o), fed the applied (limited) fin command; law
  delta = (kp (theta_d - x1) - kd x2 - x3) / b_theta, kp = w_c^2, kd = 2 w_c      (ADRC-2)

Gao's rule of thumb puts w_o at 3-5 w_c; the depth loop must be slower than the pitch loop.
The observers are discretised by forward Euler at the controller period h: their poles become
1 - h w_o, so ``adrc_design`` refuses h w_o >= 1 (an oscillating or unstable observer).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import DesignError
from ..models import ORIGIN, LinearModel, OperatingPoint
from .checks import require_number


@dataclass(frozen=True)
class ADRCDesign:
    """Result of :func:`adrc_design` (rad/s, radians).

    Attributes
    ----------
    w_cz, w_oz : float       depth loop: controller and observer bandwidths
    w_c, w_o : float         pitch loop: controller and observer bandwidths
    b_z, b_theta : float     the input gains the loops assume (-U, B[q])
    theta_max : float        pitch command limit (rad)
    period : float           controller period the observers are discretised at (s)
    l1, l2, beta1, beta2, beta3, kp, kd : float   the gains of (ADRC-1), (ADRC-2)
    observer_pole_z, observer_pole_theta : float  1 - h w_o of the discrete observers
    operating_point : OperatingPoint   the model's (its controller's default)
    """

    w_cz: float
    w_oz: float
    w_c: float
    w_o: float
    b_z: float
    b_theta: float
    theta_max: float
    period: float
    l1: float
    l2: float
    beta1: float
    beta2: float
    beta3: float
    kp: float
    kd: float
    observer_pole_z: float
    observer_pole_theta: float
    operating_point: OperatingPoint = ORIGIN


def adrc_design(model: LinearModel, *, w_cz: float, w_oz: float, w_c: float, w_o: float,
                theta_max: float, period: float, b_theta_scale: float = 1.0) -> ADRCDesign:
    """Gains of (ADRC-1), (ADRC-2). ``b_theta_scale`` multiplies the model's b_theta (ADRC's
    b0 is an estimate: 1 uses the linear model's value).

    Parameters
    ----------
    model : LinearModel
        The linear model of eq. (4): b_z = -U, b_theta = B[q]; its operating point is kept.
    w_cz, w_oz : float
        Depth loop: controller and observer bandwidths, rad/s (finite, > 0; w_cz < w_c).
    w_c, w_o : float
        Pitch loop: controller and observer bandwidths, rad/s (finite, > 0).
    theta_max : float
        Pitch command limit of (ADRC-1), rad (> 0, at most pi/2).
    period : float
        Controller period h the observers are discretised at, s (h w_oz < 1, h w_o < 1).
    b_theta_scale : float
        Factor on the model's b_theta (> 0; 1: the linear model's value).

    Returns
    -------
    ADRCDesign
        The bandwidths, the gains and the discrete observer poles 1 - h w_o.

    Raises
    ------
    DesignError
        For bandwidths that are not finite and positive, a depth loop not slower than the
        pitch loop, a discrete observer with h w_o >= 1, or a fin without pitch authority.
    """
    for key, value in (("w_cz", w_cz), ("w_oz", w_oz), ("w_c", w_c), ("w_o", w_o),
                       ("theta_max", theta_max), ("period", period),
                       ("b_theta_scale", b_theta_scale)):
        require_number("adrc_design", key, value)
    if theta_max > math.pi / 2:
        raise DesignError(f"adrc_design: theta_max must be at most pi/2 rad, found {theta_max}")
    if not w_cz < w_c:
        raise DesignError(f"adrc_design: the depth loop (w_cz = {w_cz}) must be slower than "
                          f"the pitch loop (w_c = {w_c})")
    for key, w in (("w_oz", w_oz), ("w_o", w_o)):
        if period * w >= 1.0:
            raise DesignError(f"adrc_design: {key} x period = {w * period:.3g} must be < 1 "
                              f"(forward-Euler observer pole 1 - h w_o = {1 - w * period:.3g})")
    b_theta = float(model.B[1]) * b_theta_scale
    if not (math.isfinite(b_theta) and abs(b_theta) > 1e-12):
        raise DesignError(f"adrc_design: the fin has no pitch authority (B[q] = {b_theta})")
    return ADRCDesign(float(w_cz), float(w_oz), float(w_c), float(w_o), -float(model.U),
                      b_theta, float(theta_max), float(period), 2.0 * w_oz, w_oz**2,
                      3.0 * w_o, 3.0 * w_o**2, w_o**3, w_c**2, 2.0 * w_c,
                      1.0 - period * w_oz, 1.0 - period * w_o, model.operating_point)


#: Default bandwidths (rad/s) and pitch limit: the pitch loop about as fast as the PID preset's
#: inner loop allows on REMUS-class fins, the depth loop 5x slower, observers at 4x the
#: controller bandwidth (Gao 2003: 3-5x).
ADRC_DEFAULTS = {"w_cz": 0.3, "w_oz": 1.2, "w_c": 1.5, "w_o": 6.0, "theta_max_deg": 30.0,
                 "b_theta_scale": 1.0}
