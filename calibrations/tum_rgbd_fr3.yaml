# TUM RGB-D freiburg3 colour camera (published; the fr3 images are already undistorted; ORB-SLAM2 TUM3.yaml).
name: TUM RGB-D fr3
width: 640
height: 480
fx: 535.4
fy: 539.2
cx: 320.1
cy: 247.6
distortion: none
fps: 30.0
