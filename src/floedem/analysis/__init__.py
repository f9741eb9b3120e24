"""Analysis of model states and output: gridding, contact diagnostics, jam theory, run summaries."""
