"""Exceptions that the CLI turns into one-line messages and exit codes."""


class TetherplanError(Exception):
    """Base class: every error the user can cause by input, reported without a traceback."""

    exit_code = 2


class ConfigError(TetherplanError):
    """A scene or task file is missing, malformed, or holds an invalid value."""


class UnreachableError(TetherplanError):
    """A requested pose has no collision-free IK solution."""
