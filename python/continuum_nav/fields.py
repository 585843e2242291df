"""The artificial vector fields of section 11.3, exposed for analysis and property tests.

- :func:`magnetic_force` -- eq. 11.18 with the shadow current of eq. 11.20 and the 90-degree
  special case: ``F = c l_a x (r_o x l_o) f(|r_o|)``, ``f`` of eq. 11.26.
- :func:`electric_velocity` -- eq. 11.12 at a point subjected to potentials.
"""

from ._core import electric_velocity, magnetic_force

__all__ = ["electric_velocity", "magnetic_force"]
