"""Every seed the project uses: the named ranges of terrain seeds and the rules that derive noise seeds.

Terrain seeds (`Terrain` of `hexdrake.world.terrain`), by what they are for; no range overlaps another:

  TRAINING      0-1      the campaign's training terrains (the `train` command's default trains on 0-2 and
                         re-scores no candidate; a config that re-scores may not train on its SELECTION);
  SELECTION     2-5      the validation terrains a run re-scores its best candidates on;
  TRAIN_HELDOUT 101-104  the `train` command's own held-out comparison after a run;
  CALIBRATION   500-539  the terrain calibration (bench/calibrate_terrains.py); nothing trains or evaluates there;
  COURSE_FIT    200-279  the courses (hexdrake.world.course) the terrain classifier is fitted on;
  EVALUATION    1000-    the held-out evaluation grid (hexdrake.experiment.grid), never trained on;
  COURSE_EVALUATION 3000-  the held-out courses the estimator and the switched policies are scored on.

Noise seeds (the observation noise of one episode) are derived from what the episode is, each purpose with its own
offset so that no two purposes share a noise seed; the four rules below are the ones every shipped number was made
with.
"""

from __future__ import annotations

from hexdrake.common.limits import SEED_LIMIT

TRAINING: tuple[int, ...] = (0, 1)
SELECTION: tuple[int, ...] = (2, 3, 4, 5)
TRAIN_HELDOUT: tuple[int, ...] = (101, 102, 103, 104)
CALIBRATION_BASE = 500
CALIBRATION_COUNT = 40
#: Held-out evaluation terrain seeds are EVALUATION_BASE + k; training seeds must stay below it.
EVALUATION_BASE = 1000
COURSE_FIT: tuple[int, ...] = tuple(range(200, 280))
#: Held-out course seeds are COURSE_EVALUATION_BASE + k.
COURSE_EVALUATION_BASE = 3000

_CMA_ES_LIMIT = 2**31  # CMA-ES's episodes keep the 31-bit range they were drawn in


def training_noise_seed(search_seed: int, generation: int, evaluation: int) -> int:
    """A CMA-ES generation's noise seed for its `evaluation`-th repetition: every candidate of the generation sees the
    same noise (common random numbers), each generation and search seed other noise."""
    return (search_seed * 1_000_003 + generation * 1009 + evaluation) % _CMA_ES_LIMIT


def selection_noise_seed(terrain_seed: int, evaluation: int) -> int:
    """The noise seed of the selection's re-scoring on validation terrain `terrain_seed`."""
    return (77_000 + 64 * terrain_seed + evaluation) % _CMA_ES_LIMIT


def train_heldout_noise_seed(terrain_seed: int) -> int:
    """The noise seed of the `train` command's held-out episode on `terrain_seed`."""
    return (10_000 + terrain_seed) % SEED_LIMIT


def evaluation_noise_seed(terrain_seed: int, evaluation: int) -> int:
    """The noise seed of evaluation `evaluation` on held-out terrain `terrain_seed` (the grid's)."""
    return (30_000 + 64 * terrain_seed + evaluation) % SEED_LIMIT


def course_noise_seed(course_seed: int) -> int:
    """The noise seed of every walk on held-out course `course_seed` (each policy sees the same noise there)."""
    return (90_000_000 + course_seed) % SEED_LIMIT


def course_evaluation_seeds(count: int) -> list[int]:
    return [COURSE_EVALUATION_BASE + k for k in range(count)]


def calibration_seeds() -> list[int]:
    return [CALIBRATION_BASE + k for k in range(CALIBRATION_COUNT)]
