# calib: calibration targets and rig files.
