"""What pushes the sheet: one module per force (or contact law, or friction law).

A force module states what it needs and what it provides:

* ``ACTS_ON``: where it acts: ``"particle"`` (an external force on each particle),
  ``"segment"`` (between neighbours), ``"hinge"`` (three neighbours), ``"ground"`` (the
  contact law with the surface) or ``"friction"`` (the tangential law at the surface: a
  projection of the velocity given all other forces, a stage of its own);
* ``Constants``: a NamedTuple of the numbers its compiled functions read, and
  ``constants(setup)`` deriving them from the parameters (None: not part of this model);
* ``modes(k, setup)``: its (direction, where, K, C) contributions to the stiffness and
  damping of the highest per-particle modes; the model sums them per mode and the
  integrators take dt from the sums (:mod:`sheetfold.model`);
* ``STORED``: the name of its stored energy and a compiled ``energy(k, pos, n)``, or None;
* ``LEDGER``: the names of what it dissipates (energy-ledger entries); particle forces say
  ``DISSIPATIVE`` (their work is booked) or not (a potential: ``work_error``);
* its compiled functions for the integrators, by kind (see :mod:`.compose`), including
  the stiffness and damping the implicit stage takes (``stiffness``, ``stage_*``) and, for
  hinges, the 3-particle Hessian (``bending.hinge_stiffness``);
* history state: none of today's modules keeps any (the model's ``history`` rows are
  there for rheologies, see :mod:`sheetfold.model`).

* :mod:`.gravity`  uniform gravity (particle)
* :mod:`.air`      pressure drag and skin friction in still air (particle)
* :mod:`.axial`    Kelvin-Voigt stretching, Eqs. 1-2 (segment)
* :mod:`.bending`  elastic and viscous bending, Eqs. 3-5 (hinge)
* :mod:`.contact`  penalty ground contact, Eq. 6 (ground)
* :mod:`.friction` Coulomb friction (friction)

The integrators never name a module: they call the hooks of :mod:`.compose`, which the
model's tuple of constants resolves at compile time.
"""

from . import air, axial, bending, contact, friction, gravity

__all__ = ["air", "axial", "bending", "contact", "friction", "gravity"]
