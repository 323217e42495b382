"""``python -m auvctl`` runs the command line."""

from auvctl.cli import main

main()
