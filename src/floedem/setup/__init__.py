"""Setting a run up: map projection, coastlines and initial ice from files."""
