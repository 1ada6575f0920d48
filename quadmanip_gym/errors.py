"""The errors a user can cause, each printed by the CLI as one line naming the bad value (anything else that
goes wrong is a bug and keeps its traceback), and the one-line refusal of a missing optional dependency."""

from __future__ import annotations


class UserError(ValueError):
    """Bad input from a user: a file, a flag, an option, a checkpoint. The CLI prints it as one line;
    anything else that goes wrong is a bug and keeps its traceback."""


def require(module: str, extra: str, what: str):
    """Import an optional dependency, or fail in one line naming the extra that installs it."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise UserError(f"{what} needs the [{extra}] extra: pip install 'quadmanip-gym[{extra}]' "
                        f"(in a checkout: pip install -e '.[{extra}]')") from None


class ConfigError(UserError):
    """A config value is missing, unknown or out of its valid range."""


class OptionError(UserError):
    """A reset option is unknown or out of its valid range."""
