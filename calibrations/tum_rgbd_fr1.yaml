# TUM RGB-D freiburg1 colour camera (published calibration; ORB-SLAM2 TUM1.yaml).
name: TUM RGB-D fr1
width: 640
height: 480
fx: 517.306408
fy: 516.469215
cx: 318.643040
cy: 255.313989
distortion: radtan
distortion_coeffs: [0.262383, -0.953104, -0.005358, 0.002628, 1.163314]
fps: 30.0
