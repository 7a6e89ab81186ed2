"""``--web [HOST:]PORT``: the flight in a browser (2D track, instruments, 3D) and tlog playback."""
