"""``python -m auv_env.cli``: the ``auv`` command."""

from auv_env.cli.app import main

main()
