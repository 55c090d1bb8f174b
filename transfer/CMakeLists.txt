# transfer: mesh sequences and their file formats (more stages follow).
