"""Sub-commands of the ``tfs`` command line; each module exposes ``register(subparsers)``."""

COMMAND_MODULES = ("fit", "rollout", "info", "simulate", "verify", "demo", "report", "compare", "classify")
