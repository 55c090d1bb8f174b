# ChArUco 5 x 7 squares, 40 mm squares, 30 mm DICT_4X4_50 markers (OpenCV 4.6 layout)
type: charuco
squares_x: 5
squares_y: 7
square: 0.04
marker: 0.03
dict: DICT_4X4_50
legacy: 0
