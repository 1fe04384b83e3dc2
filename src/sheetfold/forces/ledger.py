"""The energy ledger inside the kernels: the tuples of increments the hooks of
:mod:`.compose` return, added up over a step and booked in ``state.acc``.

A dissipating hook returns one increment per ``LEDGER`` entry of the modules it covers, in
model order.  :func:`ledger_plus` adds two such tuples as a reassociable sum (:func:`plus`:
a particle loop's ledger may vectorise without changing the physics' order of operations),
:func:`ledger_add` and :func:`ledger_mean` in order, and :func:`book` adds a step's tuples
to the modules' slots of ``state.acc`` (:func:`ledger_slots`, the layout the model builds).
"""

from __future__ import annotations

from types import ModuleType

from numba import types
from numba.extending import intrinsic, overload

from ..state import ACC_FIXED
from .compose import CALLED, TYPING_ONLY, generate, hook, module_of


@intrinsic
def plus(typingctx, total, x):
    """``total + x`` for a loop's ledger sum, free to be reassociated.

    The flag sits on this one addition only (numba's fastmath would put it on the whole
    kernel): the compiler may vectorise the loop, summing in several partial sums (a
    round-off change to the ledger), while the physics keeps its order of operations.
    """
    def codegen(context, builder, sig, args):
        return builder.fadd(args[0], args[1], flags=("reassoc", "nsz"))
    return types.float64(types.float64, types.float64), codegen


def ledger_slots(modules: list[ModuleType]) -> list[int]:
    """The ``state.acc`` slot of each module's first ledger entry, in model order."""
    slots, slot = [], ACC_FIXED
    for module in modules:
        slots.append(slot)
        slot += len(module.LEDGER)
    return slots


def _zero_lines(mods, dissipative_only: bool = False) -> list[str]:
    size = sum(len(m.LEDGER) for _, m in mods if m.DISSIPATIVE or not dissipative_only)
    return [f"return ({'0.0, ' * size})"]


def zero_segment_ledger(forces):
    """The segments' ledger tuple, zero."""


def zero_hinge_ledger(forces):
    """The hinges' ledger tuple, zero."""


def zero_particle_ledger(forces):
    """The dissipative particle forces' ledger tuple, zero."""


hook("segment", "forces", _zero_lines, inline=False)(zero_segment_ledger)
hook("hinge", "forces", _zero_lines, inline=False)(zero_hinge_ledger)
hook("particle", "forces", lambda mods: _zero_lines(mods, True), inline=False)(zero_particle_ledger)


def zero_pair_ledger(forces):
    """The pair terms' ledger tuple, zero (what ``compose.pair_forces`` returns when idle)."""


hook("pair", "forces", _zero_lines, inline=False)(zero_pair_ledger)


def pair_ledger_of(forces, sums):
    """The pair terms' ledger tuple of the array ``sums`` (one entry each, in order)."""


hook("pair", "forces, sums", lambda mods: [
    f"return ({''.join(f'sums[{e}], ' for e in range(sum(len(m.LEDGER) for _, m in mods)))})"],
     inline=False)(pair_ledger_of)


def ledger_plus(a, b):
    """Two ledger tuples added entry by entry (reassociable: see :func:`plus`)."""


@overload(ledger_plus, inline="always", jit_options=TYPING_ONLY)
def _ledger_plus(a, b):
    if not isinstance(a, types.BaseTuple):
        return None
    terms = [f"plus(a[{j}], b[{j}])" for j in range(len(a.types))]
    return generate("ledger_plus", "a, b", [f"return ({', '.join(terms)}{',' if terms else ''})"],
                     {"plus": plus})


def ledger_add(a, b):
    """Two ledger tuples added entry by entry (in order)."""


def ledger_mean(a, b):
    """The mean of two ledger tuples, entry by entry."""


def _entrywise(stub, expression: str) -> None:
    @overload(stub, inline="always", jit_options=TYPING_ONLY)
    def implement(a, b):
        if not isinstance(a, types.BaseTuple):
            return None
        terms = [expression.format(j=j) for j in range(len(a.types))]
        return generate(stub.__name__, "a, b",
                         [f"return ({', '.join(terms)}{',' if terms else ''})"], {})


_entrywise(ledger_add, "a[{j}] + b[{j}]")
_entrywise(ledger_mean, "0.5 * (a[{j}] + b[{j}])")


def segment_ledger_of(forces, value):
    """A segments' ledger tuple with ``value`` in the first entry (an integrator that
    measures the segments' dissipation as a whole books it there)."""


hook("segment", "forces, value",
      lambda mods: [_zero_lines(mods)[0].replace("return (0.0, ", "return (value, ", 1)],
      inline=False)(segment_ledger_of)


#: the kinds whose ledger tuples :func:`book` takes, in this order (particle: the
#: dissipative particle forces only)
BOOKED_KINDS = ("segment", "hinge", "particle", "ground", "friction", "pair")


def book(s, forces, ledgers, scales):
    """Add a step's ledger tuples to the state's slots: ``ledgers[k]`` (the tuple of the
    modules acting on ``BOOKED_KINDS[k]``) times ``scales[k]``.  One hook for every kind:
    each hook costs a compilation of its own on a cold start."""


@overload(book, jit_options=CALLED)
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
    return generate("book", "s, forces, ledgers, scales", lines + ["return None"], {})
