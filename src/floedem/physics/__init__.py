"""Physics of the modified DEM: contact law, plasticity, forcing and the time step."""
