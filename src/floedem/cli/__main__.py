"""python -m floedem.cli."""

from floedem.cli.entry import main

main()
