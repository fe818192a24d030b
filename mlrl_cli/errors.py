"""The errors a user can cause. Each message is one line naming the file, field or value; the
CLI prints it and exits with code 2 (a traceback is a bug)."""
from __future__ import annotations


class ConfigError(Exception):
    """A user's mistake in a config file, an override or an option; the message is one line."""


class ResultsError(ConfigError):
    """A results folder that is missing, incomplete or corrupt."""
