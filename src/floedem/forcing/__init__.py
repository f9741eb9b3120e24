"""External forcing: wind, current and sea-surface tilt fields, analytic or read from files."""
