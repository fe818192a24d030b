"""mlrl: multi-layered reinforcement learning. Importing it registers the task kinds' Gymnasium
envs (`mlrl/Capture-v0`, `mlrl/Guiding-v0`; see mlrl_cli.tasks)."""
from gymnasium.envs.registration import register, registry

from mlrl_cli.tasks import gym_envs

__version__ = "0.1.0"

for _id, _entry_point in gym_envs().items():
    if _id not in registry:
        register(id=_id, entry_point=_entry_point)
