"""``python -m reboundfit`` runs the ``rebound`` command line."""

from reboundfit.cli.app import main

main()
