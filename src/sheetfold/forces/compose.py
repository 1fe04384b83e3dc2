"""The forces of a model composed into the integrators' compiled kernels.

A model's forces reach a kernel as one argument: the tuple of its modules' constants, each
an instance of the ``Constants`` NamedTuple class its module defines (``forces[i]``).  The
tuple's numba type therefore names the modules, and the hooks below are numba overloads
that read it when the kernel is compiled: each generates straight-line code calling
exactly those modules' functions (inlined), in the model's order.  So a kernel is compiled
once per set of modules and cached on disk like any other numba function (the type is
made of importable classes), and a module that is left out costs nothing.

The hooks, by where a force acts (``ACTS_ON``):

* segment:  :func:`segment_tension`, :func:`advance_history`, :func:`spring_tension`, :func:`segment_stiffness`,
  :func:`segment_energy_change`; with history (rheologies) also :func:`keeps_history`,
  :func:`segment_stage_tension`, :func:`segment_advance_over` (the implicit methods)
* hinge:    :func:`hinge_shears` (with history, as segments), :func:`advance_hinge_history`,
  :func:`hinge_advance_over`
* particle: :func:`particle_force`, :func:`particle_impulse`, :func:`particle_work_error`
* pair:     :func:`has_pairs`, :func:`pair_forces` (terms between any two particles,
  found by the module's own search: self-contact)
* ground:   :func:`has_ground`, :func:`ground_force`, :func:`ground_stage_force`,
  :func:`ground_stage_stiffness`, :func:`ground_spring_energy`
* friction: :func:`friction_force`, :func:`friction_stage_bounds`

Each hook that dissipates also returns a tuple of ledger increments, one per ``LEDGER``
entry of the modules of that kind; :mod:`.ledger` adds such tuples and books them in the
state.  :func:`hook` is how a hook is declared (``ledger`` declares its own with it).
"""

from __future__ import annotations

import sys
from types import ModuleType
from typing import Any, Callable

from numba import types
from numba.extending import overload


#: numba compiles an inlined overload's implementation whole before inlining its IR, and
#: never uses the machine code: skip its optimisation and wrappers (cold-start compile time)
TYPING_ONLY = {"_dbg_optnone": True, "no_cfunc_wrapper": True}
#: a hook compiled apart: the kernels' arithmetic (see ``integrators.step.KERNEL_MATH``)
CALLED = {"fastmath": {"contract", "arcp", "nsz"}, "error_model": "numpy",
           "no_cfunc_wrapper": True}



def module_of(constants_type: types.Type) -> ModuleType:
    """The force module whose ``Constants`` class this numba type is."""
    return sys.modules[constants_type.instance_class.__module__]


def _of_kind(forces_type: types.BaseTuple, kind: str) -> list[tuple[int, ModuleType]]:
    """(index in the model, module) of the model's modules acting on ``kind``."""
    found = [(i, module_of(t)) for i, t in enumerate(forces_type.types)]
    return [(i, m) for i, m in found if m.ACTS_ON == kind]


def generate(name: str, args: str, lines: list[str], env: dict[str, Any]) -> Callable:
    """A function ``name(args)`` with this body (a hook's implementation for one model)."""
    source = f"def {name}({args}):\n" + "".join(f"    {line}\n" for line in lines)
    scope = dict(env)
    exec(compile(source, f"<sheetfold hook {name}>", "exec"), scope)
    return scope[name]


def _history_rows(forces_type: types.BaseTuple) -> list[int]:
    """Each module's first row in ``state.history``: a model's history rows are its
    modules' ``HISTORY_ROWS``, in model order (as ``Model.history_rows`` counts them)."""
    rows, row = [], 0
    for t in forces_type.types:
        rows.append(row)
        row += getattr(module_of(t), "HISTORY_ROWS", 0)
    return rows


def hook(kind: str, args: str, body: Callable[..., list[str]], history: bool = False,
          inline: bool = True):
    """Declare a hook over the modules of ``kind``: ``body(modules)`` writes its code
    (``history``: ``body(modules, rows)``, rows[k] the first history row of modules[k]).

    ``inline=False``: compiled as a function of its own that the kernels call, with the
    kernels' floating-point flags (for hooks outside the particle loops: numba's inlining
    of an overload costs more compile time than compiling it apart)."""
    def decorate(stub):
        def select(forces):
            if not isinstance(forces, types.BaseTuple):
                return None
            mods = _of_kind(forces, kind)
            if history:
                rows = _history_rows(forces)
                lines = body(mods, [rows[i] for i, _ in mods])
            else:
                lines = body(mods)
            return generate(stub.__name__, args, lines, {f"m{i}": m for i, m in mods})

        # numba wants the typing function's signature to be the implementation's
        typing = generate("typing", args, ["return select(forces)"], {"select": select})
        if inline:
            overload(stub, inline="always", jit_options=TYPING_ONLY)(typing)
        else:
            overload(stub, jit_options=CALLED)(typing)
        return stub
    return decorate


def _sum(call: str | Callable[[int, Any], str], mods, fallback: str, n: int = 1,
         ledger: bool = False, history: list[int] | None = None) -> list[str]:
    """Lines that add the ``n`` results of ``call`` (formatted with the module index, or
    ``call(index, module)``) over
    the modules in order, the first module's as it is (bit for bit what one module gives).

    With ``ledger``, each call also returns its module's ledger increments, one trailing
    scalar per ``LEDGER`` entry, and the hook returns them as one tuple (built outside any
    branch of the modules: a tuple flowing out of a branch stops the loop vectorising).
    """
    if not mods:
        return [f"return {fallback}"]
    names = [f"r{j}" for j in range(n)]
    lines, ledger_terms = [], []
    for k, (i, m) in enumerate(mods):
        own = [f"{v}_{i}" for v in names]
        entries = [f"l{e}_{i}" for e in range(len(m.LEDGER))] if ledger else []
        at = {"h": history[k]} if history is not None else {}
        text = call(i, m) if callable(call) else call.format(i=i, **at)
        lines.append(f"{', '.join(own + entries)} = {text}")
        lines += [f"{v} = {v}_{i}" if k == 0 else f"{v} = {v} + {v}_{i}" for v in names]
        ledger_terms += entries
    if ledger:
        names.append(f"({', '.join(ledger_terms)}{',' if ledger_terms else ''})")
    return lines + [f"return {', '.join(names)}"]


# -- segments -----------------------------------------------------------------------------

def segment_tension(forces, length, rate, history, j):
    """(tension, ledger) of segment j, of this length stretching at this rate; ``history``
    holds the internal variables of the modules that keep any (their rows: see
    :func:`history_rows`)."""


def _keeps_history(m: ModuleType) -> bool:
    return getattr(m, "HISTORY_ROWS", 0) > 0


hook("segment", "forces, length, rate, history, j",
      lambda mods, rows: _sum("m{i}.tension(forces[{i}], length, rate, history, {h}, j)",
                              mods, "0.0, ()", 1, True, rows), history=True
      )(segment_tension)


def _advance_lines(mods, rows, variables: str) -> list[str]:
    return [f"m{i}.advance_history(forces[{i}], history, {h}, j, {variables}, dt)"
            for (i, m), h in zip(mods, rows) if _keeps_history(m)] + ["return None"]


def advance_history(forces, history, j, length, rate, dt):
    """Advance the internal variables of segment j over a step (modules with history)."""


hook("segment", "forces, history, j, length, rate, dt",
      lambda mods, rows: _advance_lines(mods, rows, "length, rate"), history=True
      )(advance_history)


def keeps_history(forces_type: types.Type) -> bool:
    """Whether a model (the numba type of its forces) has a module with history: for an
    overload that generates no code at all without one (an integrator's rheology steps)."""
    return isinstance(forces_type, types.BaseTuple) and any(
        _keeps_history(module_of(t)) for t in forces_type.types)


def _over_lines(mods, rows) -> list[str]:
    """Each module with history advanced from the old to the new value of its variable
    (``advance_over``): (the change of their stored energy, the ledger tuple of all the
    modules of this kind, zero for those without history)."""
    lines, change, ledger = ["change = 0.0"], [], []
    for (i, m), h in zip(mods, rows):
        names = [f"l{e}_{i}" for e in range(len(m.LEDGER))]
        if _keeps_history(m):
            lines.append(f"c_{i}, {', '.join(names)}, = m{i}.advance_over(forces[{i}], history, "
                         f"{h}, j, old, new, dt)")
            lines.append(f"change = change + c_{i}")
        else:
            lines += [f"{name} = 0.0" for name in names]
        ledger += names
    return lines + [f"return change, ({', '.join(ledger)}{',' if ledger else ''})"]


def segment_advance_over(forces, history, j, old, new, dt):
    """Advance the history of segment j from length ``old`` to ``new`` over a step (the
    implicit methods): (change of the stored energy of the modules with history, the
    segments' ledger tuple of their dissipation)."""


hook("segment", "forces, history, j, old, new, dt", _over_lines, history=True
      )(segment_advance_over)


def segment_stage_tension(forces, length_old, length, history, j, dt, alpha):
    """The modules with history in the implicit stage: (their tension at this evaluation
    length, its derivative by the length, their tension with the history as it is)."""


hook("segment", "forces, length_old, length, history, j, dt, alpha",
      lambda mods, rows: _sum(
          "m{i}.stage_tension(forces[{i}], length_old, length, history, {h}, j, dt, alpha)",
          [(i, m) for i, m in mods if _keeps_history(m)], "0.0, 0.0, 0.0", 3, False,
          [h for (i, m), h in zip(mods, rows) if _keeps_history(m)]), history=True
      )(segment_stage_tension)


def spring_tension(forces, length):
    """The elastic part of a segment's tension at this length."""


hook("segment", "forces, length",
      lambda mods: _sum("m{i}.spring_tension(forces[{i}], length)", mods, "0.0")
      )(spring_tension)


def segment_stiffness(forces, inv_length):
    """(K along the segment, K across it, C along it) for the implicit stage."""


hook("segment", "forces, inv_length",
      lambda mods: _sum("m{i}.stiffness(forces[{i}], inv_length)", mods, "0.0, 0.0, 0.0", 3)
      )(segment_stiffness)


def segment_energy(forces, length):
    """A segment's stored energy at this length."""


hook("segment", "forces, length",
      lambda mods: _sum("m{i}.segment_energy(forces[{i}], length)", mods, "0.0")
      )(segment_energy)


def segment_energy_change(forces, length_old, length_new):
    """Change of a segment's stored energy between two lengths."""


hook("segment", "forces, length_old, length_new",
      lambda mods: _sum("m{i}.energy_change(forces[{i}], length_old, length_new)", mods, "0.0")
      )(segment_energy_change)


# -- hinges -------------------------------------------------------------------------------

def hinge_shears(forces, theta, theta_dot, w1, w2, inv_l1, inv_l2, history, j):
    """(shear on the lower arm, on the upper arm, ledger) of hinge j; ``history`` as for
    :func:`segment_tension` (a module with history gets its rows and j)."""


hook("hinge", "forces, theta, theta_dot, w1, w2, inv_l1, inv_l2, history, j",
      lambda mods, rows: _sum(
          "m{i}.shears(forces[{i}], theta, theta_dot, w1, w2, inv_l1, inv_l2{h})", mods,
          "0.0, 0.0, ()", 2, True,
          [f", history, {h}, j" if _keeps_history(m) else "" for (_, m), h in zip(mods, rows)]),
      history=True, inline=False)(hinge_shears)


def advance_hinge_history(forces, history, j, theta, theta_dot, dt):
    """Advance the internal variables of hinge j over a step (modules with history)."""


hook("hinge", "forces, history, j, theta, theta_dot, dt",
      lambda mods, rows: _advance_lines(mods, rows, "theta, theta_dot"), history=True
      )(advance_hinge_history)


def hinge_advance_over(forces, history, j, old, new, dt):
    """As :func:`segment_advance_over`, for hinge j turning from ``old`` to ``new``."""


hook("hinge", "forces, history, j, old, new, dt", _over_lines, history=True
      )(hinge_advance_over)


def hinge_energy(forces, theta):
    """A hinge's stored energy when turned by theta."""


hook("hinge", "forces, theta",
      lambda mods: _sum("m{i}.hinge_energy(forces[{i}], theta)", mods, "0.0")
      )(hinge_energy)


# -- particles ----------------------------------------------------------------------------

def _particle_lines(call: str, mods) -> list[str]:
    """Add each particle module's (x, y) result to (fx, fy); collect the dissipative ones'
    forces (their work is booked by :func:`particle_work`)."""
    lines, kept = [], []
    for i, m in mods:
        lines += [f"ax{i}, ay{i} = {call.format(i=i)}", f"fx = fx + ax{i}", f"fy = fy + ay{i}"]
        if m.DISSIPATIVE:
            kept += [f"ax{i}", f"ay{i}"]
    return lines + [f"return fx, fy, ({', '.join(kept)}{',' if kept else ''})"]


def particle_force(forces, x, y, vx, vy, tx, ty, fx, fy):
    """(fx, fy) plus the particle forces; and the dissipative ones' forces (a tuple)."""


hook("particle", "forces, x, y, vx, vy, tx, ty, fx, fy",
      lambda mods: _particle_lines("m{i}.force(forces[{i}], x, y, vx, vy, tx, ty)", mods)
      )(particle_force)


def particle_impulse(forces, dt, x, y, vx, vy, tx, ty):
    """The particle forces' impulse over dt (the implicit stage's right-hand side), and the
    dissipative ones' forces (a tuple)."""


def _impulse_lines(mods) -> list[str]:
    if not mods:
        return ["return 0.0, 0.0, ()"]
    lines, kept = [], []
    for k, (i, m) in enumerate(mods):
        lines.append(f"bx{i}, by{i} = m{i}.impulse(forces[{i}], dt, x, y, vx, vy, tx, ty)")
        lines += ([f"bx = bx{i}", f"by = by{i}"] if k == 0
                  else [f"bx = bx + bx{i}", f"by = by + by{i}"])
        if m.DISSIPATIVE:
            lines.append(f"ax{i}, ay{i} = m{i}.force(forces[{i}], x, y, vx, vy, tx, ty)")
            kept += [f"ax{i}", f"ay{i}"]
    return lines + [f"return bx, by, ({', '.join(kept)}{',' if kept else ''})"]


hook("particle", "forces, dt, x, y, vx, vy, tx, ty", _impulse_lines)(particle_impulse)


def particle_work(forces, dissipative, vbx, vby, dt):
    """Ledger increments of the dissipative particle forces: minus their work over a step
    with mean velocity (vbx, vby)."""


def _work_lines(mods) -> list[str]:
    kept = [i for i, m in mods if m.DISSIPATIVE]
    terms = [f"-(dissipative[{2 * k}] * vbx + dissipative[{2 * k + 1}] * vby) * dt"
             for k in range(len(kept))]
    return [f"return ({', '.join(terms)}{',' if terms else ''})"]


hook("particle", "forces, dissipative, vbx, vby, dt", _work_lines)(particle_work)


def particle_work_error(forces, dt, vbx, vby, dx, dy):
    """Work of the conservative particle forces over a step plus the change of their
    potential (zero for a consistent step): what the implicit stage books as its error."""


hook("particle", "forces, dt, vbx, vby, dx, dy",
      lambda mods: _sum("m{i}.work_error(forces[{i}], dt, vbx, vby, dx, dy)",
                        [(i, m) for i, m in mods if not m.DISSIPATIVE], "0.0")
      )(particle_work_error)


def particle_potential(forces, x, y):
    """Potential energy of a particle at (x, y) in the conservative particle forces."""


hook("particle", "forces, x, y",
      lambda mods: _sum("m{i}.potential(forces[{i}], x, y)",
                        [(i, m) for i, m in mods if not m.DISSIPATIVE], "0.0")
      )(particle_potential)


# -- pairs ----------------------------------------------------------------------------------

def has_pairs(forces):
    """Whether the model has pair terms (a compile-time constant)."""


hook("pair", "forces", lambda mods: [f"return {bool(mods)}"])(has_pairs)


def pair_forces(forces, pos, vel, lo, n, fx, fy, pairs):
    """Add the pair terms' forces on particles lo .. n-1 to the rows fx, fy (each module
    finds its own pairs; one with ``LISTED`` on the neighbour list ``pairs``, which
    :func:`pair_list` brought up to date); returns their ledger tuple (dashpot powers)."""


def _pair_call(i, m) -> str:
    if getattr(m, "LISTED", False):
        return f"m{i}.listed_forces(forces[{i}], pairs, pos, vel, lo, n, fx, fy)"
    return f"m{i}.forces(forces[{i}], pos, vel, lo, n, fx, fy)"


hook("pair", "forces, pos, vel, lo, n, fx, fy, pairs",
      lambda mods: _sum(_pair_call, mods, "()", 0, True),
      inline=False)(pair_forces)


def pair_split_forces(forces, pos, vel, lo, n, fx, fy, parts, pairs):
    """:func:`pair_forces`, each ledger entry's part of the forces also added to ``parts``
    (capacity, 2 per entry of the pair modules' ledger tuple, in its order: x, y), for an
    integrator that books their work itself (``split_forces``/``listed_split_forces``)."""


def _split_lines(mods) -> list[str]:
    lines, column = [], 0
    for i, m in mods:
        name = "listed_split_forces" if getattr(m, "LISTED", False) else "split_forces"
        if not hasattr(m, name):
            raise TypeError(f"pair module {m.__name__} has no {name} (the fast methods "
                            "book its ledger entries from it)")
        given = "pairs, " if name.startswith("listed") else ""
        width = 2 * len(m.LEDGER)
        lines.append(f"m{i}.{name}(forces[{i}], {given}pos, vel, lo, n, fx, fy, "
                     f"parts[:, {column}:{column + width}])")
        column += width
    return lines + ["return None"]


hook("pair", "forces, pos, vel, lo, n, fx, fy, parts, pairs", _split_lines,
     inline=False)(pair_split_forces)


def pair_list(forces, pairs, pos, n, moved):
    """The neighbour list of the pair module with ``LISTED`` (at most one) brought up to
    date for ``pos`` (``pairs`` itself, or a new one with more room); ``pairs`` as it is
    without one (no code).  ``moved``: a bound on every particle's displacement since the
    last call, or inf (``pair_list.update``)."""


def _pair_list_body(mods) -> list[str]:
    listed = [(i, m) for i, m in mods if getattr(m, "LISTED", False)]
    if len(listed) > 1:
        raise TypeError("a model has at most one pair module with a neighbour list")
    if not listed:
        return ["return pairs"]
    return [f"return m{listed[0][0]}.update_list(forces[{listed[0][0]}], pairs, pos, n, moved)"]


hook("pair", "forces, pairs, pos, n, moved", _pair_list_body, inline=False)(pair_list)


def pair_list_kept(forces, pairs, n, moved):
    """Whether :func:`pair_list` need not be called after a step that moved every
    particle by at most ``moved`` (the list's cheap test, inline: ``pair_list.kept``;
    True without a list)."""


def pairs_idle(forces, pairs, n):
    """Whether :func:`pair_forces` would add nothing (zero forces, zero powers: the only
    pair module's list, up to date, holds no pair), so that it need not be called."""


def _listed_only(mods, call: str, fallback: str) -> list[str]:
    listed = [i for i, m in mods if getattr(m, "LISTED", False)]
    return [f"return {call.format(i=listed[0]) if listed and len(mods) == 1 else fallback}"]


hook("pair", "forces, pairs, n, moved", lambda mods: _listed_only(
    mods, "m{i}.list_kept(pairs, n, moved)", "True"))(pair_list_kept)
hook("pair", "forces, pairs, n", lambda mods: _listed_only(
    mods, "m{i}.list_empty(pairs, n)", "False"))(pairs_idle)


# -- the ground and friction ----------------------------------------------------------------

def _single(mods, call: str, fallback: str) -> list[str]:
    """A law of which a model has at most one (the ground, friction)."""
    if len(mods) > 1:
        raise TypeError(f"a model has at most one module acting on {mods[0][1].ACTS_ON}")
    return [f"return {call.format(i=mods[0][0]) if mods else fallback}"]


def has_ground(forces):
    """Whether the model has a ground (a compile-time constant)."""


hook("ground", "forces", lambda mods: [f"return {bool(mods)}"])(has_ground)


def ground_force(forces, y, vy):
    """(f_n, its dashpot part) of the ground on a particle at height y; (0, 0) without one."""


hook("ground", "forces, y, vy",
      lambda mods: _single(mods, "m{i}.normal_force(forces[{i}], y, vy)", "0.0, 0.0")
      )(ground_force)


def ground_stage_force(forces, y_end, vy_end):
    """Normal force of an active contact at the end of an implicit step."""


hook("ground", "forces, y_end, vy_end",
      lambda mods: _single(mods, "m{i}.stage_force(forces[{i}], y_end, vy_end)", "0.0")
      )(ground_stage_force)


def ground_stage_stiffness(forces, dt):
    """An active contact's term on its particle's y row of the implicit stage."""


hook("ground", "forces, dt",
      lambda mods: _single(mods, "m{i}.stage_stiffness(forces[{i}], dt)", "0.0")
      )(ground_stage_stiffness)


def ground_spring_energy(forces, y):
    """The ground's stored energy for a particle at height y."""


hook("ground", "forces, y",
      lambda mods: _single(mods, "m{i}.spring_energy(forces[{i}], y)", "0.0")
      )(ground_spring_energy)


def friction_force(forces, f_n, v_trial, mass, dt):
    """The tangential force of friction (0 without a friction law)."""


hook("friction", "forces, f_n, v_trial, mass, dt",
      lambda mods: _single(mods, "m{i}.force(forces[{i}], f_n, v_trial, mass, dt)", "0.0")
      )(friction_force)


def friction_stage_bounds(forces, f_n):
    """(stick bound, slide force) of friction for an implicit stage (no friction: -1, 0)."""


hook("friction", "forces, f_n",
      lambda mods: _single(mods, "m{i}.stage_bounds(forces[{i}], f_n)", "-1.0, 0.0")
      )(friction_stage_bounds)


def keep_direction(forces, scratch, i, column, tx, ty):
    """Store the sheet's direction at particle i in two scratch columns, if a dissipative
    particle force will need it again (else nothing: no cost)."""


hook("particle", "forces, scratch, i, column, tx, ty",
      lambda mods: (["scratch[i, column] = tx", "scratch[i, column + 1] = ty"]
                    if any(m.DISSIPATIVE for _, m in mods) else []) + ["return None"]
      )(keep_direction)


