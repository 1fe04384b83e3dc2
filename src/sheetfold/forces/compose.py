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

and the energy ledger: each hook that dissipates returns a tuple of increments, one per
``LEDGER`` entry of the modules of that kind; :func:`ledger_plus` adds two such tuples
(as a reassociable sum: see ``_plus``), :func:`book` adds a step's tuples to ``state.acc``
at the modules' slots (:func:`ledger_slots`, the same layout the model builds).
"""

from __future__ import annotations

import sys
from types import ModuleType
from typing import Any, Callable

from numba import types
from numba.extending import intrinsic, overload

from ..state import ACC_FIXED


#: numba compiles an inlined overload's implementation whole before inlining its IR, and
#: never uses the machine code: skip its optimisation and wrappers (cold-start compile time)
_TYPING_ONLY = {"_dbg_optnone": True, "no_cfunc_wrapper": True}
#: a hook compiled apart: the kernels' arithmetic (see ``integrators.step.KERNEL_MATH``)
_CALLED = {"fastmath": {"contract", "arcp", "nsz"}, "error_model": "numpy",
           "no_cfunc_wrapper": True}


@intrinsic
def _plus(typingctx, total, x):
    """``total + x`` for a loop's ledger sum, free to be reassociated.

    The flag sits on this one addition only (numba's fastmath would put it on the whole
    kernel): the compiler may vectorise the loop, summing in several partial sums (a
    round-off change to the ledger), while the physics keeps its order of operations.
    """
    def codegen(context, builder, sig, args):
        return builder.fadd(args[0], args[1], flags=("reassoc", "nsz"))
    return types.float64(types.float64, types.float64), codegen


def module_of(constants_type: types.Type) -> ModuleType:
    """The force module whose ``Constants`` class this numba type is."""
    return sys.modules[constants_type.instance_class.__module__]


def _of_kind(forces_type: types.BaseTuple, kind: str) -> list[tuple[int, ModuleType]]:
    """(index in the model, module) of the model's modules acting on ``kind``."""
    found = [(i, module_of(t)) for i, t in enumerate(forces_type.types)]
    return [(i, m) for i, m in found if m.ACTS_ON == kind]


def ledger_slots(modules: list[ModuleType]) -> list[int]:
    """The ``state.acc`` slot of each module's first ledger entry, in model order."""
    slots, slot = [], ACC_FIXED
    for module in modules:
        slots.append(slot)
        slot += len(module.LEDGER)
    return slots


def _generate(name: str, args: str, lines: list[str], env: dict[str, Any]) -> Callable:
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


def _hook(kind: str, args: str, body: Callable[..., list[str]], history: bool = False,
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
            return _generate(stub.__name__, args, lines, {f"m{i}": m for i, m in mods})

        # numba wants the typing function's signature to be the implementation's
        typing = _generate("typing", args, ["return select(forces)"], {"select": select})
        if inline:
            overload(stub, inline="always", jit_options=_TYPING_ONLY)(typing)
        else:
            overload(stub, jit_options=_CALLED)(typing)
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


_hook("segment", "forces, length, rate, history, j",
      lambda mods, rows: _sum("m{i}.tension(forces[{i}], length, rate, history, {h}, j)",
                              mods, "0.0, ()", 1, True, rows), history=True
      )(segment_tension)


def _advance_lines(mods, rows, variables: str) -> list[str]:
    return [f"m{i}.advance_history(forces[{i}], history, {h}, j, {variables}, dt)"
            for (i, m), h in zip(mods, rows) if _keeps_history(m)] + ["return None"]


def advance_history(forces, history, j, length, rate, dt):
    """Advance the internal variables of segment j over a step (modules with history)."""


_hook("segment", "forces, history, j, length, rate, dt",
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


_hook("segment", "forces, history, j, old, new, dt", _over_lines, history=True
      )(segment_advance_over)


def segment_stage_tension(forces, length_old, length, history, j, dt, alpha):
    """The modules with history in the implicit stage: (their tension at this evaluation
    length, its derivative by the length, their tension with the history as it is)."""


_hook("segment", "forces, length_old, length, history, j, dt, alpha",
      lambda mods, rows: _sum(
          "m{i}.stage_tension(forces[{i}], length_old, length, history, {h}, j, dt, alpha)",
          [(i, m) for i, m in mods if _keeps_history(m)], "0.0, 0.0, 0.0", 3, False,
          [h for (i, m), h in zip(mods, rows) if _keeps_history(m)]), history=True
      )(segment_stage_tension)


def spring_tension(forces, length):
    """The elastic part of a segment's tension at this length."""


_hook("segment", "forces, length",
      lambda mods: _sum("m{i}.spring_tension(forces[{i}], length)", mods, "0.0")
      )(spring_tension)


def segment_stiffness(forces, inv_length):
    """(K along the segment, K across it, C along it) for the implicit stage."""


_hook("segment", "forces, inv_length",
      lambda mods: _sum("m{i}.stiffness(forces[{i}], inv_length)", mods, "0.0, 0.0, 0.0", 3)
      )(segment_stiffness)


def segment_energy(forces, length):
    """A segment's stored energy at this length."""


_hook("segment", "forces, length",
      lambda mods: _sum("m{i}.segment_energy(forces[{i}], length)", mods, "0.0")
      )(segment_energy)


def segment_energy_change(forces, length_old, length_new):
    """Change of a segment's stored energy between two lengths."""


_hook("segment", "forces, length_old, length_new",
      lambda mods: _sum("m{i}.energy_change(forces[{i}], length_old, length_new)", mods, "0.0")
      )(segment_energy_change)


# -- hinges -------------------------------------------------------------------------------

def hinge_shears(forces, theta, theta_dot, w1, w2, inv_l1, inv_l2, history, j):
    """(shear on the lower arm, on the upper arm, ledger) of hinge j; ``history`` as for
    :func:`segment_tension` (a module with history gets its rows and j)."""


_hook("hinge", "forces, theta, theta_dot, w1, w2, inv_l1, inv_l2, history, j",
      lambda mods, rows: _sum(
          "m{i}.shears(forces[{i}], theta, theta_dot, w1, w2, inv_l1, inv_l2{h})", mods,
          "0.0, 0.0, ()", 2, True,
          [f", history, {h}, j" if _keeps_history(m) else "" for (_, m), h in zip(mods, rows)]),
      history=True, inline=False)(hinge_shears)


def advance_hinge_history(forces, history, j, theta, theta_dot, dt):
    """Advance the internal variables of hinge j over a step (modules with history)."""


_hook("hinge", "forces, history, j, theta, theta_dot, dt",
      lambda mods, rows: _advance_lines(mods, rows, "theta, theta_dot"), history=True
      )(advance_hinge_history)


def hinge_advance_over(forces, history, j, old, new, dt):
    """As :func:`segment_advance_over`, for hinge j turning from ``old`` to ``new``."""


_hook("hinge", "forces, history, j, old, new, dt", _over_lines, history=True
      )(hinge_advance_over)


def hinge_energy(forces, theta):
    """A hinge's stored energy when turned by theta."""


_hook("hinge", "forces, theta",
      lambda mods: _sum("m{i}.hinge_energy(forces[{i}], theta)", mods, "0.0")
      )(hinge_energy)


def _zero_lines(mods, dissipative_only: bool = False) -> list[str]:
    size = sum(len(m.LEDGER) for _, m in mods if m.DISSIPATIVE or not dissipative_only)
    return [f"return ({'0.0, ' * size})"]


def zero_segment_ledger(forces):
    """The segments' ledger tuple, zero."""


def zero_hinge_ledger(forces):
    """The hinges' ledger tuple, zero."""


def zero_particle_ledger(forces):
    """The dissipative particle forces' ledger tuple, zero."""


_hook("segment", "forces", _zero_lines, inline=False)(zero_segment_ledger)
_hook("hinge", "forces", _zero_lines, inline=False)(zero_hinge_ledger)
_hook("particle", "forces", lambda mods: _zero_lines(mods, True), inline=False)(zero_particle_ledger)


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


_hook("particle", "forces, x, y, vx, vy, tx, ty, fx, fy",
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


_hook("particle", "forces, dt, x, y, vx, vy, tx, ty", _impulse_lines)(particle_impulse)


def particle_work(forces, dissipative, vbx, vby, dt):
    """Ledger increments of the dissipative particle forces: minus their work over a step
    with mean velocity (vbx, vby)."""


def _work_lines(mods) -> list[str]:
    kept = [i for i, m in mods if m.DISSIPATIVE]
    terms = [f"-(dissipative[{2 * k}] * vbx + dissipative[{2 * k + 1}] * vby) * dt"
             for k in range(len(kept))]
    return [f"return ({', '.join(terms)}{',' if terms else ''})"]


_hook("particle", "forces, dissipative, vbx, vby, dt", _work_lines)(particle_work)


def particle_work_error(forces, dt, vbx, vby, dx, dy):
    """Work of the conservative particle forces over a step plus the change of their
    potential (zero for a consistent step): what the implicit stage books as its error."""


_hook("particle", "forces, dt, vbx, vby, dx, dy",
      lambda mods: _sum("m{i}.work_error(forces[{i}], dt, vbx, vby, dx, dy)",
                        [(i, m) for i, m in mods if not m.DISSIPATIVE], "0.0")
      )(particle_work_error)


def particle_potential(forces, x, y):
    """Potential energy of a particle at (x, y) in the conservative particle forces."""


_hook("particle", "forces, x, y",
      lambda mods: _sum("m{i}.potential(forces[{i}], x, y)",
                        [(i, m) for i, m in mods if not m.DISSIPATIVE], "0.0")
      )(particle_potential)


# -- pairs ----------------------------------------------------------------------------------

def has_pairs(forces):
    """Whether the model has pair terms (a compile-time constant)."""


_hook("pair", "forces", lambda mods: [f"return {bool(mods)}"])(has_pairs)


def pair_forces(forces, pos, vel, lo, n, fx, fy, pairs):
    """Add the pair terms' forces on particles lo .. n-1 to the rows fx, fy (each module
    finds its own pairs; one with ``LISTED`` on the neighbour list ``pairs``, which
    :func:`pair_list` brought up to date); returns their ledger tuple (dashpot powers)."""


def _pair_call(i, m) -> str:
    if getattr(m, "LISTED", False):
        return f"m{i}.listed_forces(forces[{i}], pairs, pos, vel, lo, n, fx, fy)"
    return f"m{i}.forces(forces[{i}], pos, vel, lo, n, fx, fy)"


_hook("pair", "forces, pos, vel, lo, n, fx, fy, pairs",
      lambda mods: _sum(_pair_call, mods, "()", 0, True),
      inline=False)(pair_forces)


def pair_list(forces, pairs, pos, n):
    """The neighbour list of the pair module with ``LISTED`` (at most one) brought up to
    date for ``pos`` (``pairs`` itself, or a new one with more room); ``pairs`` as it is
    without one (no code)."""


def _pair_list_body(mods) -> list[str]:
    listed = [(i, m) for i, m in mods if getattr(m, "LISTED", False)]
    if len(listed) > 1:
        raise TypeError("a model has at most one pair module with a neighbour list")
    if not listed:
        return ["return pairs"]
    return [f"return m{listed[0][0]}.update_list(forces[{listed[0][0]}], pairs, pos, n)"]


_hook("pair", "forces, pairs, pos, n", _pair_list_body, inline=False)(pair_list)


# -- the ground and friction ----------------------------------------------------------------

def _single(mods, call: str, fallback: str) -> list[str]:
    """A law of which a model has at most one (the ground, friction)."""
    if len(mods) > 1:
        raise TypeError(f"a model has at most one module acting on {mods[0][1].ACTS_ON}")
    return [f"return {call.format(i=mods[0][0]) if mods else fallback}"]


def has_ground(forces):
    """Whether the model has a ground (a compile-time constant)."""


_hook("ground", "forces", lambda mods: [f"return {bool(mods)}"])(has_ground)


def ground_force(forces, y, vy):
    """(f_n, its dashpot part) of the ground on a particle at height y; (0, 0) without one."""


_hook("ground", "forces, y, vy",
      lambda mods: _single(mods, "m{i}.normal_force(forces[{i}], y, vy)", "0.0, 0.0")
      )(ground_force)


def ground_stage_force(forces, y_end, vy_end):
    """Normal force of an active contact at the end of an implicit step."""


_hook("ground", "forces, y_end, vy_end",
      lambda mods: _single(mods, "m{i}.stage_force(forces[{i}], y_end, vy_end)", "0.0")
      )(ground_stage_force)


def ground_stage_stiffness(forces, dt):
    """An active contact's term on its particle's y row of the implicit stage."""


_hook("ground", "forces, dt",
      lambda mods: _single(mods, "m{i}.stage_stiffness(forces[{i}], dt)", "0.0")
      )(ground_stage_stiffness)


def ground_spring_energy(forces, y):
    """The ground's stored energy for a particle at height y."""


_hook("ground", "forces, y",
      lambda mods: _single(mods, "m{i}.spring_energy(forces[{i}], y)", "0.0")
      )(ground_spring_energy)


def friction_force(forces, f_n, v_trial, mass, dt):
    """The tangential force of friction (0 without a friction law)."""


_hook("friction", "forces, f_n, v_trial, mass, dt",
      lambda mods: _single(mods, "m{i}.force(forces[{i}], f_n, v_trial, mass, dt)", "0.0")
      )(friction_force)


def friction_stage_bounds(forces, f_n):
    """(stick bound, slide force) of friction for an implicit stage (no friction: -1, 0)."""


_hook("friction", "forces, f_n",
      lambda mods: _single(mods, "m{i}.stage_bounds(forces[{i}], f_n)", "-1.0, 0.0")
      )(friction_stage_bounds)


# -- the ledger ------------------------------------------------------------------------------

def ledger_plus(a, b):
    """Two ledger tuples added entry by entry (reassociable: see :func:`_plus`)."""


@overload(ledger_plus, inline="always", jit_options=_TYPING_ONLY)
def _ledger_plus(a, b):
    if not isinstance(a, types.BaseTuple):
        return None
    terms = [f"_plus(a[{j}], b[{j}])" for j in range(len(a.types))]
    return _generate("ledger_plus", "a, b", [f"return ({', '.join(terms)}{',' if terms else ''})"],
                     {"_plus": _plus})


def ledger_add(a, b):
    """Two ledger tuples added entry by entry (in order)."""


def ledger_mean(a, b):
    """The mean of two ledger tuples, entry by entry."""


def _entrywise(stub, expression: str) -> None:
    @overload(stub, inline="always", jit_options=_TYPING_ONLY)
    def implement(a, b):
        if not isinstance(a, types.BaseTuple):
            return None
        terms = [expression.format(j=j) for j in range(len(a.types))]
        return _generate(stub.__name__, "a, b",
                         [f"return ({', '.join(terms)}{',' if terms else ''})"], {})


_entrywise(ledger_add, "a[{j}] + b[{j}]")
_entrywise(ledger_mean, "0.5 * (a[{j}] + b[{j}])")


def segment_ledger_of(forces, value):
    """A segments' ledger tuple with ``value`` in the first entry (an integrator that
    measures the segments' dissipation as a whole books it there)."""


_hook("segment", "forces, value",
      lambda mods: [_zero_lines(mods)[0].replace("return (0.0, ", "return (value, ", 1)],
      inline=False)(segment_ledger_of)


def keep_direction(forces, scratch, i, column, tx, ty):
    """Store the sheet's direction at particle i in two scratch columns, if a dissipative
    particle force will need it again (else nothing: no cost)."""


_hook("particle", "forces, scratch, i, column, tx, ty",
      lambda mods: (["scratch[i, column] = tx", "scratch[i, column + 1] = ty"]
                    if any(m.DISSIPATIVE for _, m in mods) else []) + ["return None"]
      )(keep_direction)


#: the kinds whose ledger tuples :func:`book` takes, in this order (particle: the
#: dissipative particle forces only)
BOOKED_KINDS = ("segment", "hinge", "particle", "ground", "friction", "pair")


def book(s, forces, ledgers, scales):
    """Add a step's ledger tuples to the state's slots: ``ledgers[k]`` (the tuple of the
    modules acting on ``BOOKED_KINDS[k]``) times ``scales[k]``.  One hook for every kind:
    each hook costs a compilation of its own on a cold start."""


@overload(book, jit_options=_CALLED)
def _book(s, forces, ledgers, scales):
    if not isinstance(forces, types.BaseTuple):
        return None
    found = [module_of(t) for t in forces.types]
    lines, taken = [], [0] * len(BOOKED_KINDS)
    for module, slot in zip(found, ledger_slots(found)):
        if module.ACTS_ON not in BOOKED_KINDS or (module.ACTS_ON == "particle"
                                                  and not module.DISSIPATIVE):
            continue
        k = BOOKED_KINDS.index(module.ACTS_ON)
        for e in range(len(module.LEDGER)):
            lines.append(f"s.acc[{slot + e}] += ledgers[{k}][{taken[k]}] * scales[{k}]")
            taken[k] += 1
    return _generate("book", "s, forces, ledgers, scales", lines + ["return None"], {})

