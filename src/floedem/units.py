"""Units floedem converts to and from: everything inside is SI (m, kg, s)."""

HOUR = 3600.0
"""One hour (s)."""
DAY = 86400.0
"""One day (s)."""
