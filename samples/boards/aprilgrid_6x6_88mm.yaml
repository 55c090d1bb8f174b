# Kalibr-style AprilGrid 6 x 6, tag36h11, 88 mm tags, spacing 0.3
type: aprilgrid
rows: 6
cols: 6
tag: 0.088
spacing: 0.3
family: tag36h11
first_id: 0
