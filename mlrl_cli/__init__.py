"""mlrl: multi-layered reinforcement learning. Importing it registers the task kinds' Gymnasium
envs (`mlrl/Capture-v0`, `mlrl/Guiding-v0`; see mlrl_cli.tasks).

`MLRLAgent` is the learner for a loop of your own over any Gymnasium env (README, Python API).
"""
from gymnasium.envs.registration import register, registry

from mlrl_cli.tasks import gym_envs
from mlrl_cli.tasks.gymnasium.agent import MLRLAgent

__version__ = "0.1.0"
__all__ = ["MLRLAgent"]

for _id, _entry_point in gym_envs().items():
    if _id not in registry:
        register(id=_id, entry_point=_entry_point)
