"""hexdrake: learning a structured locomotion algorithm for hexapod robots, as a Drake systems diagram.

The layout of the package is its architecture; each package imports only from those below it
(the import-linter contracts in pyproject.toml):

  commands      the command lines: argparse and `main` only (python -m hexdrake.<name>)
  experiment    Chapter 3: the held-out grid, results, statistics, report, findings, the campaign, the engines compared
  learning      CMA-ES: TrainConfig, train_run (a run directory's lifecycle), the trainer, held-out comparison
  simulation    the one diagram builder, episodes, runners (in process, process pool, Ray), replays, live teleop
  control | physics | scoring | viewing
                Algorithms 1-2 and 4, the networks and policies | Drake's plant, the terrain's collision
                pieces, Bullet | D, S_d, P_d, contact statistics, the reward | Meshcat, camera, teleop controls
  world         terrains (Table 2.12), the heightmap (Section 2.1.3), their systems
  robot         HexapodParams (Table 2.3, URDF), leg kinematics (FK, CCD and analytic IK)
  contract      the port table and vector layouts, named slices, frames, the commands of Table 2.1
  common        validation and caps, typed YAML, atomic writes and checked .npz files

The public API is importable from here; importing `hexdrake` loads nothing heavy
until a name is used.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

_API: dict[str, str] = {
    "HexapodParams": "hexdrake.robot.hexapod",
    "WalkConfig": "hexdrake.simulation.diagram",
    "WalkingDiagram": "hexdrake.simulation.diagram",
    "build_walking_diagram": "hexdrake.simulation.diagram",
    "COMMANDS": "hexdrake.contract.commands",
    "Episode": "hexdrake.simulation.episode",
    "EpisodeResult": "hexdrake.simulation.episode",
    "Termination": "hexdrake.simulation.episode",
    "GeneratorConfig": "hexdrake.control.movement",
    "NetworkConfig": "hexdrake.control.networks",
    "DrakePhysicsConfig": "hexdrake.physics.config",
    "BulletPhysicsConfig": "hexdrake.physics.config",
    "TrainConfig": "hexdrake.learning.config",
    "train_run": "hexdrake.learning.run",
    "RunResult": "hexdrake.learning.run",
    "Trainer": "hexdrake.learning.trainer",
    "Scores": "hexdrake.scoring.evaluator",
    "make_terrain": "hexdrake.world.terrain",
    "PRESET_NAMES": "hexdrake.world.terrain",
    "POLICY_NAMES": "hexdrake.control.policies",
    "SIGNALS": "hexdrake.contract.signals",
    "load_parameters": "hexdrake.common.files",
    "save_parameters": "hexdrake.common.files",
    "load_yaml": "hexdrake.common.config",
    "dump_yaml": "hexdrake.common.config",
}

__all__ = [
    "COMMANDS",
    "POLICY_NAMES",
    "PRESET_NAMES",
    "SIGNALS",
    "BulletPhysicsConfig",
    "DrakePhysicsConfig",
    "Episode",
    "EpisodeResult",
    "GeneratorConfig",
    "HexapodParams",
    "NetworkConfig",
    "Scores",
    "Termination",
    "TrainConfig",
    "Trainer",
    "WalkConfig",
    "WalkingDiagram",
    "build_walking_diagram",
    "dump_yaml",
    "load_parameters",
    "load_yaml",
    "make_terrain",
    "save_parameters",
    "train_run",
    "RunResult",
]
assert sorted(__all__) == sorted(_API)

if TYPE_CHECKING:
    from hexdrake.common.config import dump_yaml, load_yaml
    from hexdrake.common.files import load_parameters, save_parameters
    from hexdrake.contract.commands import COMMANDS
    from hexdrake.contract.signals import SIGNALS
    from hexdrake.control.movement import GeneratorConfig
    from hexdrake.control.networks import NetworkConfig
    from hexdrake.control.policies import POLICY_NAMES
    from hexdrake.learning.config import TrainConfig
    from hexdrake.learning.run import RunResult, train_run
    from hexdrake.learning.trainer import Trainer
    from hexdrake.physics.config import BulletPhysicsConfig, DrakePhysicsConfig
    from hexdrake.robot.hexapod import HexapodParams
    from hexdrake.scoring.evaluator import Scores
    from hexdrake.simulation.diagram import WalkConfig, WalkingDiagram, build_walking_diagram
    from hexdrake.simulation.episode import Episode, EpisodeResult, Termination
    from hexdrake.world.terrain import PRESET_NAMES, make_terrain


def __getattr__(name: str) -> Any:
    if name in _API:
        return getattr(importlib.import_module(_API[name]), name)
    raise AttributeError(f"module 'hexdrake' has no attribute {name!r}")
