"""An independent, literal transcription of the paper's eq. 2.3 / 2.4 for the tests.

Written straight from the paper for alpha in [0, 90 deg] (no folding, no renormalised blend,
no vectorisation tricks), so the package's implementation is checked against the text itself.
"""
import math

ALPHA_S = math.radians(15.0)
DELTA_S = math.radians(5.0)
C_L_I, C_D_0_FT, C_D_0_SF, C_D_I = 5.0, 0.1, 1.3, 5.0
C_L_PI4, C_D_PI2_HR, C_D_PI2_LR = 1.0, 1.8, 20.0


def f(alpha):
    return 0.5 * (1.0 - math.tanh((alpha - ALPHA_S) / DELTA_S))


def c_l(alpha, re):
    attached = C_L_I * math.sin(alpha)
    separated = C_L_PI4 * math.sin(2.0 * alpha)
    return f(alpha) * attached + (1.0 - f(alpha)) * separated


def c_d(alpha, re):
    c_d_0 = C_D_0_FT + C_D_0_SF / math.sqrt(re)
    attached = c_d_0 + C_D_I * math.sin(alpha) ** 2
    separated = (C_D_PI2_HR + C_D_PI2_LR / re) * math.sin(alpha) ** 2
    return f(alpha) * attached + (1.0 - f(alpha)) * separated


def acceleration(t, vx, mass, amplitude, re_f):
    """Eq. 2.3 for v_x > 0, written for alpha in (0, 90 deg) by using |v_y| (the paper's
    figure shows the downstroke; the upstroke is its mirror image)."""
    vy = 2.0 * math.pi * amplitude * math.cos(2.0 * math.pi * t)
    speed = math.hypot(vx, vy)
    alpha = math.atan(abs(vy) / vx)
    re = re_f / amplitude * speed
    return speed * (c_l(alpha, re) * abs(vy) - c_d(alpha, re) * vx) / (2.0 * mass)
