"""Field-aware route planning: free space (shapely), legs checked by rolling the controller forward,
plot order (OR-Tools). Pure geometry: imports nothing of the drivers, fsm or sim."""
