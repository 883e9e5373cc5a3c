"""The ``auv`` command, one module per verb.

* :mod:`~auv_env.cli.app`: the command, its lazy verb table (:data:`COMMANDS`) and exit statuses.
* :mod:`~auv_env.cli.common`: what the verbs share (``--set``, scenario arguments, one-line errors).
* :mod:`~auv_env.cli.run`, :mod:`~auv_env.cli.sweep`, :mod:`~auv_env.cli.listing`,
  :mod:`~auv_env.cli.report`, :mod:`~auv_env.cli.render`, :mod:`~auv_env.cli.assumptions`,
  :mod:`~auv_env.cli.bound`, :mod:`~auv_env.cli.leaderboard`, :mod:`~auv_env.cli.tune`: the verbs.
* :mod:`~auv_env.cli.docs`: the command-line reference page, generated from the verbs' help.
"""

from auv_env.cli.app import COMMANDS, main
from auv_env.cli.common import InputError, resolve_scenario

__all__ = ["COMMANDS", "InputError", "main", "resolve_scenario"]
