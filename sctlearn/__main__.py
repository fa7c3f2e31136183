"""``python -m sctlearn`` runs the command line."""

from sctlearn.cli import main

main()
