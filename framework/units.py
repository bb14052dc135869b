"""loopdem's units (PHYSICS.md §1).

Length: the small radius ``a``; force: the critical load ``F0``; viscosity:
``eta0 = 1 / (6 pi)``; rate ``gd0 = F0 / (6 pi eta0 a^2) = 1``; time ``1 / gd0``;
internal stress ``F0 / a^2``; reported stress ``sigma0 = F0 / (6 pi a^2)``.
"""

from __future__ import annotations

import math

#: Solvent viscosity in code units (6 pi eta0 = 1).
SOLVENT_VISCOSITY = 1.0 / (6.0 * math.pi)

#: Factor from internal stress (F0 / a^2) to reported stress (sigma0).
STRESS_TO_SIGMA0 = 6.0 * math.pi
