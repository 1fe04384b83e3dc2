"""What pushes the sheet: one module per force.

Each module has a compiled ``energy`` (or dissipation) and the routine that adds its force
to a force array; the integrators call them in turn.

* :mod:`.axial`   Kelvin-Voigt stretching (Eqs. 1-2)
* :mod:`.bending` elastic and viscous bending (Eqs. 3-5)
* :mod:`.contact` penalty ground contact and Coulomb friction (Eq. 6)
* :mod:`.gravity` uniform gravity
"""

from . import axial, bending, contact, gravity

__all__ = ["axial", "bending", "contact", "gravity"]
