"""``python -m systems.verify``: the report of the toolbox's loops."""

from . import main

main()
