"""Hypothesis strategies: random but valid platforms."""

from __future__ import annotations

import math

from hypothesis import assume
from hypothesis import strategies as st

from pushsafe.errors import PlatformError
from pushsafe.platform import Platform, Rotor, can_hover, symmetric_quad


@st.composite
def platforms(draw, n_rotors=None, km_zero=None, t_max=None):
    """A random platform: quadrotor (symmetric or skewed) or 5-8 rotors."""
    n = draw(st.sampled_from([4, 4, 4, 6, 8])) if n_rotors is None else n_rotors
    mass = draw(st.floats(0.5, 10.0))
    m_e = draw(st.floats(0.0, 1.0))
    b1 = draw(st.floats(0.0, 0.4))
    b2 = draw(st.floats(0.05, 1.5))
    zero_km = draw(st.booleans()) if km_zero is None else km_zero
    km = 0.0 if zero_km else draw(st.floats(0.005, 0.06))
    if n == 4 and draw(st.booleans()):
        rotors = symmetric_quad(draw(st.floats(0.1, 0.6)), km)
    else:
        rotors = []
        for i in range(n):
            ang = 2 * math.pi * (i + 0.5) / n + draw(st.floats(-0.25, 0.25))
            r = draw(st.floats(0.1, 0.6))
            rotors.append(Rotor(r * math.cos(ang), r * math.sin(ang), km * (-1) ** i))
        rotors = tuple(rotors)
    weight = (mass + m_e) * 9.81
    tm = draw(st.floats(1.3, 3.0)) * weight / n if t_max is None else t_max
    try:
        p = Platform(
            name="random", g=9.81, mass=mass, rotors=tuple(rotors), m_e=m_e, b1=b1, b2=b2, t_max=tm
        )
    except PlatformError:
        assume(False)
    assume(can_hover(p))  # what the platform file check refuses (pushsafe.platform.can_hover)
    return p
