# KITTI odometry sequences 00-02, rectified left grey camera (P0 of calib.txt; ORB-SLAM2 KITTI00-02.yaml).
name: KITTI 00-02 cam0
width: 1241
height: 376
fx: 718.856
fy: 718.856
cx: 607.1928
cy: 185.2157
distortion: none
fps: 10.0
