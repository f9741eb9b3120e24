"""python -m floedem.cli."""

from floedem.cli.main import main

main()
