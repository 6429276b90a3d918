"""Sub-commands of the ``tfs`` command line, one module each (named in :data:`COMMAND_MODULES`).

Every module exposes the same two functions:

``register(subparsers)``
    adds its parser to the ``tfs`` parser's sub-command set (an ``argparse._SubParsersAction``) and sets the
    parser's ``func`` default to ``run``;
``run(args) -> int``
    runs the command with the parsed ``argparse.Namespace`` and returns the exit status (0 on success);
    a failure raises, and :func:`tfs.app.main.main` reports it in one line with its exit status.
"""

COMMAND_MODULES = ("fit", "rollout", "info", "simulate", "verify", "demo", "report", "compare", "classify",
                   "campaign", "view")
