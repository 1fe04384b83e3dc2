"""The energy budget against time: changes of the stored terms, the energy put in, the
cumulative dissipation and the budget residual."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..io import Trajectory
from .axes import fed_length_axis, in_style, new_axes

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes


#: energy curves: (label, keys summed, style); the stored terms are drawn as changes from t = 0
_STORED = [
    (r"$\Delta E_\mathrm{kin}$", ("kinetic",), dict(color="#e67e22")),
    (r"$\Delta E_\mathrm{grav}$", ("gravitational",), dict(color="#27ae60")),
    (r"$\Delta E_\mathrm{axial}$", ("axial",), dict(color="#8e44ad")),
    (r"$\Delta E_\mathrm{bend}$", ("bending",), dict(color="#2980b9")),
    (r"$\Delta E_\mathrm{contact}$", ("contact",), dict(color="#7f8c8d")),
]


def _energy_unit(scale: float) -> tuple[float, str]:
    for factor, unit in ((1.0, "J"), (1e-3, "mJ"), (1e-6, r"$\mu$J"), (1e-9, "nJ")):
        if scale >= 0.5 * factor:
            return factor, unit
    return 1e-9, "nJ"


@in_style
def plot_energy(traj: Trajectory, ax: "Axes | None" = None, *, legend: bool | str = "auto",
                dissipation_detail: bool = False, fed_axis: bool = True) -> "Axes":
    """The energy budget against time.

    Changes of the stored terms (kinetic, gravitational, axial, bending, contact) and of
    their total, the energy put in (work of the feed + energy of inserted particles), the
    cumulative dissipation and the residual  dE_stored - (W_in - D)  (the integration error).
    With ``dissipation_detail`` each dissipation channel is drawn too; ``legend="outside"``
    puts the legend to the right of the axes (the default on a new figure), True inside.  Faint vertical lines mark the touchdowns.
    """
    if legend == "auto":
        legend = "outside" if ax is None else True
    ax = new_axes(ax, (5.0, 3.0))
    e = traj.energy
    t = np.asarray(traj.time)
    zero = np.zeros_like(t)
    get = lambda k: np.asarray(e.get(k, zero), dtype=float)  # noqa: E731
    curves: list[tuple[str, np.ndarray, dict]] = []
    for label, keys, style in _STORED:
        if not any(k in e for k in keys):
            continue
        y = sum(get(k) for k in keys)
        y = y - y[0]
        if np.any(y != 0):
            curves.append((label, y, dict(lw=0.9, **style)))
    stored = get("stored_total") - get("stored_total")[0]
    w_in = get("input_total") if "input_total" in e else get("work_boundary") + get("energy_inserted")
    diss = get("dissipated_total")
    resid = get("residual") if "residual" in e else stored - (w_in - diss)
    curves += [
        (r"$\Delta E_\mathrm{stored}$", stored, dict(color="k", lw=1.6)),
        (r"$W_\mathrm{in}$ (input)", w_in, dict(color="k", lw=1.3, ls="--")),
        (r"$D$ (dissipated)", diss, dict(color="#c0392b", lw=1.6)),
    ]
    if dissipation_detail:
        for k in sorted(e):
            if k.startswith("dissipated_") and k != "dissipated_total" and np.any(get(k)):
                name = k.removeprefix("dissipated_").replace("_", " ")
                curves.append((f"$D$: {name}", get(k), dict(color="#c0392b", lw=0.7, ls=":")))
    curves.append((r"residual", resid, dict(color="0.45", lw=1.0, ls="-.")))
    scale = max((float(np.max(np.abs(y))) for _, y, _ in curves if len(y)), default=1.0)
    factor, unit = _energy_unit(scale)
    for label, y, style in curves:
        ax.plot(t, y / factor, label=label, **style)
    ax.axhline(0.0, color="0.75", lw=0.6, zorder=0)
    for td in traj.touchdown_time:
        ax.axvline(td, color="0.85", lw=0.6, ls=":", zorder=0)
    ax.set_xlim(t[0], t[-1] if t[-1] > t[0] else t[0] + 1.0)
    ax.set_xlabel(r"$t$ (s)")
    ax.set_ylabel(f"energy ({unit})")
    if fed_axis:
        fed_length_axis(ax, traj, "top", r"fed length / $l_c$")
        ax.tick_params(axis="x", which="both", top=False)
    if legend == "outside":
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), handlelength=1.8,
                  borderaxespad=0.0)
    elif legend:
        ax.legend(loc="best", ncol=2, handlelength=1.8, columnspacing=1.0)
    return ax
