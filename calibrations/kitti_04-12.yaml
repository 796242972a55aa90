# KITTI odometry sequences 04-12, rectified left grey camera (P0 of calib.txt; ORB-SLAM2 KITTI04-12.yaml).
name: KITTI 04-12 cam0
width: 1226
height: 370
fx: 707.0912
fy: 707.0912
cx: 601.8873
cy: 183.1104
distortion: none
fps: 10.0
