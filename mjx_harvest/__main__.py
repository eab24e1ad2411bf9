"""``python -m mjx_harvest`` runs the command line."""

from mjx_harvest.cli import main

main()
