"""The MuJoCo rehearsal of the push (needs ``pushsafe[sim]`` to run an episode).

``scene`` (the rig and its physics), ``control`` (the interaction law, scalar
and batched), ``controllers`` (the registry of controllers by name),
``result`` (an episode's timing and judged result), ``rollout`` (the one
episode runner), ``judge`` (the rules table), ``episode`` (the nominal run and
its files), ``executor`` (a campaign), ``render``.
"""

from .control import BatchInteractionController, Controller, InteractionController
from .episode import run_episode
from .judge import Limits
from .result import Episode, EpisodeConfig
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
