"""Lecture example 2: the place-cell navigation robot (Strösslin et al. 2005; Sheynikhovich et al. 2009).

pixels (``camera``) → Gabor amplitudes (``gabor``) → view cells after rotation alignment (``view_cells``)
→ 120 action cells on a ring (``action_cells``), in a pymunk arena (``arena``); ``env`` is
``rlcourse/PlaceCellArena-v0`` and ``experiment`` runs exploration and trials; ``seed_runs`` keeps the
benchmark's per-seed runs that lecture 06 loads from data/.
"""

from rlcourse.navigation.action_cells import ring_update
from rlcourse.navigation.gabor import gabor_amplitudes, gabor_kernel
from rlcourse.navigation.view_cells import best_rotation, should_recruit

__all__ = ["gabor_kernel", "gabor_amplitudes", "best_rotation", "should_recruit", "ring_update"]
