"""The thresholds and criteria of the fold analysis, in units of l_c (docs/fold_analysis.md)."""

#: A particle lies on the ground if y < CONTACT_HEIGHT_LC l_c (resting particles sit at a
#: penetration m g / k_c ~ 1e-11 l_c; a loop of radius R touching the ground at a point has
#: sheet below this height over only 2 sqrt(2 R y_c) ~ 0.2 l_c for R ~ l_c/2).
CONTACT_HEIGHT_LC = 0.01
#: Line contact if the sheet lying on the ground within the fold exceeds LINE_CONTACT_LC l_c.
LINE_CONTACT_LC = 0.5
#: A touchdown starts a contact region more than this much sheet beyond the last landed
#: particle (the kernel's rule, feeding.initial_state).
TOUCH_GAP_LC = 0.25
#: Touchdowns closing a fold shorter than this (in l_c) are dropped (merged into the next).
MIN_FOLD_LC = 0.5
#: Steady-state criterion: K successive folds within TOL (relative) of their mean.
STEADY_K = 3
STEADY_TOL = 0.05

MEASURES = ("window", "close")
#: the fold sizes whose agreement defines the steady state
GEOMETRY_KEYS = ("fold_length", "fold_width", "fold_height")
