"""The exceptions a user can act on; the CLI maps each to one line and exit status 2."""


class RtneatError(Exception):
    """Base of every error rtneat reports to a user."""


class ConfigError(RtneatError):
    """A config key or value is wrong; the message names the key, the value and what is allowed."""


class InvalidGenomeError(RtneatError):
    """A genome breaks an invariant (cycle, duplicate pair, dangling node id, ...)."""


class CheckpointError(RtneatError):
    """A genome, checkpoint or results file is corrupt, truncated or of an unknown format."""


class FitnessError(RtneatError):
    """A task returned a fitness that proportional selection cannot use (negative or non-finite)."""


class OutputError(RtneatError):
    """An output path cannot be written: taken by another run, locked, or not a usable path."""


class UnknownEnvError(ConfigError):
    """`task.env_id` names no registered Gymnasium environment (or one that cannot be made)."""


class EnvSpaceError(ConfigError):
    """A Gymnasium environment's observation or action space does not fit a network."""


class ConfigWarning(UserWarning):
    """A config that runs, but perhaps not as meant (a setting kept from another task)."""
