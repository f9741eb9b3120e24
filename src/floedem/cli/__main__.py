"""python -m floedem.cli."""

from floedem.cli.entry import main

if __name__ == "__main__":  # not when a worker process (Dask's, multiprocessing's) imports it
    main()
