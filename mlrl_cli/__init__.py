"""mlrl: multi-layered reinforcement learning. Importing it registers the Gymnasium envs."""
from gymnasium.envs.registration import register, registry

__version__ = "0.1.0"

if "mlrl/Capture-v0" not in registry:
    register(id="mlrl/Capture-v0", entry_point="mlrl_cli.tasks.capture.env:CaptureEnv")
if "mlrl/Guiding-v0" not in registry:
    register(id="mlrl/Guiding-v0", entry_point="mlrl_cli.tasks.guiding.env:GuidingEnv")
