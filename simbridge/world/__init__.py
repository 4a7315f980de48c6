"""The simulated world: the track on the floor (strips and end marker) and its raster."""
