"""The whole suite, and every `mlrl` it starts, caches part schemas in a folder of its own, so
that a test never reads what another session (or the user's runs) left in ~/.cache/mlrl."""
import os
import shutil
import tempfile


def pytest_configure(config):
    os.environ["MLRL_CACHE_DIR"] = config._mlrl_cache = tempfile.mkdtemp(prefix="mlrl-cache-")


def pytest_unconfigure(config):
    shutil.rmtree(getattr(config, "_mlrl_cache", ""), ignore_errors=True)
