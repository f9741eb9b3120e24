"""Output writers: particle snapshots, gridded fields and checkpoints in NetCDF."""
