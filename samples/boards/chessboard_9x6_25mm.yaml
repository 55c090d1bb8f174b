# OpenCV sample chessboard (9 x 6 inner corners, 25 mm squares), lengths in metres
type: chessboard
cols: 9
rows: 6
square: 0.025
