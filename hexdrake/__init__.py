"""hexdrake: learning a structured locomotion algorithm for hexapod robots, as a Drake systems diagram.

The layout of the package is its architecture:

  contract      signals (port table, vector layouts), layout (the named-slices idiom), frames (rotations)
  robot         hexapod (HexapodParams, URDF, leg orders), kinematics (DH FK, CCD and analytic IK)
  world         terrain (Table 2.12 presets), heightmap (Section 2.1.3), perception (their systems)
  physics       physics (configs, PhysicsBlock protocol), plant (Drake), bullet (pybullet)
  controller    movement (Algorithms 1-2 as pure stages), generator (its LeafSystem), tripod (Algorithm 4),
                networks (GP, TH, LH, LUA), policies (the six variants)
  scoring       evaluator (Eq. 2.26-2.29), contact_stats (engine-neutral contact statistics)
  diagram       diagram (WalkConfig, the one builder), episode (reset, simulate, terminate)
  learning      train (TrainConfig, CLI), trainer (the CMA-ES loop), reward, heldout, gait,
                rundir (lock, checkpoint, resume), parallel (episode runners:
                serial, process pool), ray_backend (Ray actors and their watchdog)
  edges         limits (validation and caps), config (typed YAML), files (atomic writes, checked .npz files),
                cli, replay (Meshcat), walk, compare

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
    "COMMANDS": "hexdrake.simulation.diagram",
    "Episode": "hexdrake.simulation.episode",
    "EpisodeResult": "hexdrake.simulation.episode",
    "Termination": "hexdrake.simulation.episode",
    "GeneratorConfig": "hexdrake.control.movement",
    "NetworkConfig": "hexdrake.control.networks",
    "DrakePhysicsConfig": "hexdrake.physics.config",
    "BulletPhysicsConfig": "hexdrake.physics.config",
    "TrainConfig": "hexdrake.learning.run",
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
    "COMMANDS", "POLICY_NAMES", "PRESET_NAMES", "SIGNALS", "BulletPhysicsConfig", "DrakePhysicsConfig", "Episode",
    "EpisodeResult", "GeneratorConfig", "HexapodParams", "NetworkConfig", "Scores", "Termination", "TrainConfig",
    "Trainer", "WalkConfig", "WalkingDiagram", "build_walking_diagram", "dump_yaml", "load_parameters", "load_yaml",
    "make_terrain", "save_parameters",
]
assert sorted(__all__) == sorted(_API)

if TYPE_CHECKING:
    from hexdrake.common.config import dump_yaml, load_yaml
    from hexdrake.common.files import load_parameters, save_parameters
    from hexdrake.contract.signals import SIGNALS
    from hexdrake.control.movement import GeneratorConfig
    from hexdrake.control.networks import NetworkConfig
    from hexdrake.control.policies import POLICY_NAMES
    from hexdrake.learning.run import TrainConfig
    from hexdrake.learning.trainer import Trainer
    from hexdrake.physics.config import BulletPhysicsConfig, DrakePhysicsConfig
    from hexdrake.robot.hexapod import HexapodParams
    from hexdrake.scoring.evaluator import Scores
    from hexdrake.simulation.diagram import COMMANDS, WalkConfig, WalkingDiagram, build_walking_diagram
    from hexdrake.simulation.episode import Episode, EpisodeResult, Termination
    from hexdrake.world.terrain import PRESET_NAMES, make_terrain


def __getattr__(name: str) -> Any:
    if name in _API:
        return getattr(importlib.import_module(_API[name]), name)
    raise AttributeError(f"module 'hexdrake' has no attribute {name!r}")
