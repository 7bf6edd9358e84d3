"""The MuJoCo rehearsal of the push (needs ``pushsafe[sim]`` to run an episode).

``scene`` (the rig and its physics), ``control`` (the interaction law, scalar
and batched), ``rollout`` (the one episode runner), ``judge`` (the rules
table), ``episode`` (results, files, the nominal run), ``render``.
"""

from .control import BatchInteractionController, Controller, InteractionController
from .episode import Episode, EpisodeConfig, run_episode
from .judge import Limits
from .rollout import EpisodePlan, run_batch, run_one
from .scene import ScenePhysics, build_scene

__all__ = [
    "BatchInteractionController",
    "Controller",
    "Episode",
    "EpisodeConfig",
    "EpisodePlan",
    "InteractionController",
    "Limits",
    "ScenePhysics",
    "build_scene",
    "run_batch",
    "run_episode",
    "run_one",
]
