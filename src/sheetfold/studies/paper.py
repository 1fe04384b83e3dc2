"""The numbers Pan, Phani & Green (2020) give, and those of Mahadevan & Keller (1999) they cite.

Only what the text states numerically is here: Figs. 6 and 8 have no tabulated points, so
their overlays are the laws (Eq. 13 with a phi of ours, Eq. 16), never invented data.
"""

from __future__ import annotations

#: Sec. III B, Fig. 3: quasistatic fold, w_f = 3.35 l_c, h_f = 0.904 l_c (V0 = 0.01 sqrt(gH))
QUASISTATIC_WIDTH_LC = 3.35
QUASISTATIC_HEIGHT_LC = 0.904
#: Mahadevan & Keller (1999), inextensible elastica, as quoted in Sec. III B
MK_WIDTH_LC = 3.2324
MK_HEIGHT_LC = 0.9066
#: Sec. III B: the quasistatic feed speed and numerical damping
QUASISTATIC_FROUDE = 0.01
QUASISTATIC_LAMBDA = 0.001
#: Sec. III C: the dynamic case (Figs. 4-5)
DYNAMIC_FROUDE = 0.5
DYNAMIC_VISCOSITY_RATIO = 2.0
HEIGHT_LC = 9.0
#: Eq. 14, h_f/l_c = m l_f/l_c + n (point contact, below l_fc); approximate (docs/paper-notes.md)
M, N = 0.23, 0.05
#: Eq. 15, w_f/l_c = p l_f/l_c + q (all folds)
P, Q = 0.46, -0.15
#: Sec. III E: critical fold length, line contact above, point contact below
CRITICAL_FOLD_LENGTH_LC = 4.65
#: Sec. III E: "h_f remains the same value as the quasistatic fold height (~0.9 l_c)"
HEIGHT_PLATEAU_LC = 0.9
#: Table I: paper-sheet properties
TABLE_I = {"youngs_modulus_pa": (100e6, 600e6), "thickness_m": (50e-6, 150e-6),
           "density_kg_m3": (250.0, 500.0), "viscosity_pa_s": (500.0, 2000.0),
           "speed_m_s": (5.0, 25.0)}
#: Eq. 13 target: l_f ~ 1/V0 in the inertial regime (log-log slope -1)
INERTIAL_SLOPE = -1.0


def eq13(phi: float, froude):
    """Eq. 13: l_f / l_c = phi / (V0 / sqrt(gH))."""
    return phi / froude


def eq14(fold_length_lc, m: float = M, n: float = N):
    return m * fold_length_lc + n


def eq15(fold_length_lc, p: float = P, q: float = Q):
    return p * fold_length_lc + q


def eq16(phi: float, critical_fold_length_lc: float = CRITICAL_FOLD_LENGTH_LC) -> float:
    """Eq. 16: V_c / sqrt(gH) = phi(mu) / 4.65 (l_fc in units of l_c)."""
    return phi / critical_fold_length_lc
