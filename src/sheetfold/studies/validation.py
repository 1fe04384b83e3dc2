"""Study ``validation`` (Appendices B, C): the clamped elastica (Fig. 11) and the damped beam
(Tables II-IV).  Not fed-sheet runs: the two validations run their own chains
(``sheetfold.validation``), not through the case cache, so they run again every time."""

from __future__ import annotations

import time
from typing import Any

from .common import compare
from .figures import plot_validation
from .study import Context, Study


def _comparison(elastica: dict[str, Any], beam: dict[str, Any]) -> list[dict[str, Any]]:
    """The paper-vs-ours rows: Fig. 11's error, Table II's f_d and zeta_1, Table IV's zeta_1."""
    rows = [compare("Fig. 11: max |zeta/h error| vs shooting", elastica["max_abs_error"],
                    None, "paper: 'match very well' (graph only)",
                    target="< 1 %", passed=elastica["pass"])]
    for r in beam["rows"]:
        p = r.get("paper") or {}
        rows.append(compare(f"Table II nu = {r['viscosity']:g}: f_d sim [Hz]",
                            r["frequency_sim_hz"], p.get("frequency_sim_hz"),
                            f"theory {r['frequency_theory_hz']:.4f}",
                            target="0.5 % of theory", passed=r["pass"]))
        rows.append(compare(f"Table II nu = {r['viscosity']:g}: zeta_1 sim",
                            r["damping_ratio_sim"], p.get("damping_ratio_sim"),
                            f"theory {r['damping_ratio_theory']:.6f}",
                            target="0.5 % of theory + 1e-5", passed=r["pass"]))
    for r in beam["convergence"]:
        rows.append(compare(f"Table IV N = {r['particles']}: zeta_1 sim",
                            r["damping_ratio_sim"], r.get("paper_table_iv_damping_ratio_sim"),
                            f"theory {r['damping_ratio_theory']:.6f}", passed=r["pass"]))
    return rows


def run(ctx: Context) -> dict[str, Any]:
    from ..params import Sheet
    from ..validation import damped_beam as db
    from ..validation import elastica as el

    s = ctx.settings
    if ctx.dry:
        return {}
    t0 = time.perf_counter()
    film = {**db.TABLE_III, "thickness": s["elastica_thickness"], "length": 1.0}
    sheet = Sheet(youngs_modulus=film["youngs_modulus"], thickness=film["thickness"],
                  density=film["density"], width=film["width"])
    ctx.log(f"Appendix B: clamped film, {s['elastica_particles']} particles")
    elastica, extras = el.validate(sheet, film["length"], s["elastica_particles"],
                                   s["elastica_end_shortening"],
                                   el.Relaxation(numerical_damping=s["elastica_lambda"]))
    ctx.log(f"Appendix C: damped beam, N = {s['beam_particles']}")
    beam, _ = db.validate(db.Beam(), s["beam_viscosities"], s["beam_particles"],
                          s["convergence_particles"], s["convergence_viscosity"])
    beam["pass"] = all(r["pass"] for r in beam["rows"] + beam["convergence"])
    br = extras["branch"]
    elastica["theory_curve"] = [[round(float(d), 5), round(float(z), 5)] for d, z in
                                zip(br.end_shortening, br.deflection_h)]
    return {"elastica": elastica, "damped_beam": beam,
            "pass": bool(elastica["pass"] and beam["pass"]),
            "comparison": _comparison(elastica, beam),
            "wall_seconds_validations": time.perf_counter() - t0,
            "note": "not fed-sheet runs: the two validations run their own chains "
                    "(sheetfold.validation), not through the sweep engine"}


STUDY = Study(
    "validation", "Appendix validations: elastica (Fig. 11), damped beam (Tables II-IV)",
    "Fig. 11, Tables II-IV",
    defaults={"elastica_particles": 201, "elastica_thickness": 0.025,
              "elastica_end_shortening": None, "elastica_lambda": 0.001,
              "beam_particles": 51, "beam_viscosities": [0.0, 10.0, 2000.0, 4000.0, 8000.0],
              "convergence_particles": [21, 51, 71], "convergence_viscosity": 2000.0},
    quick={"elastica_particles": 41, "elastica_end_shortening": [0.05, 0.3],
           "beam_particles": 21, "beam_viscosities": [0.0, 2000.0],
           "convergence_particles": []},
    run=run, plot=plot_validation)
