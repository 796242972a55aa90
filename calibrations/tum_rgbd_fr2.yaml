# TUM RGB-D freiburg2 colour camera (published calibration; ORB-SLAM2 TUM2.yaml).
name: TUM RGB-D fr2
width: 640
height: 480
fx: 520.908620
fy: 521.007327
cx: 325.141442
cy: 249.701764
distortion: radtan
distortion_coeffs: [0.231222, -0.784899, -0.003257, -0.000105, 0.917205]
fps: 30.0
