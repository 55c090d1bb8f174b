# apps: the meshsteer program.
