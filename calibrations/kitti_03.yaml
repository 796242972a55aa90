# KITTI odometry sequence 03, rectified left grey camera (P0 of calib.txt; ORB-SLAM2 KITTI03.yaml).
name: KITTI 03 cam0
width: 1242
height: 375
fx: 721.5377
fy: 721.5377
cx: 609.5593
cy: 172.854
distortion: none
fps: 10.0
