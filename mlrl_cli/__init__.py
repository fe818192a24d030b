"""mlrl: multi-layered reinforcement learning. Importing it registers the task kinds' Gymnasium
envs (`mlrl/Capture-v0`, `mlrl/Guiding-v0`; see mlrl_cli.tasks).

`MLRLAgent` is the learner for a loop of your own over any Gymnasium env (README, Python API),
imported when first asked for (PEP 562): the CLI, which imports this package, never uses it.
"""
from gymnasium.envs.registration import register, registry

from mlrl_cli.tasks import gym_envs

__version__ = "0.1.0"
__all__ = ["MLRLAgent"]


def __getattr__(name: str):
    if name == "MLRLAgent":
        from mlrl_cli.tasks.gymnasium.agent import MLRLAgent

        return MLRLAgent
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


for _id, _entry_point in gym_envs().items():
    if _id not in registry:
        register(id=_id, entry_point=_entry_point)
