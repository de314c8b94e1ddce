"""``python -m vinenav`` runs the command line."""

from vinenav.cli import main

main()
