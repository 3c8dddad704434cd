"""``python -m mascot`` runs the command line."""

from .cli import main

main()
