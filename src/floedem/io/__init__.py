"""Input and output: NetCDF particle snapshots."""
