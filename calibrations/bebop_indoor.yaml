# TEMPLATE (Bebop Indoor: not public): the resolution and frame rate are those of the paper's Table I; the intrinsics below are
# placeholders (focal length = width, centred principal point). Replace them with your own calibration of this
# camera (e.g. from OpenCV or Kalibr) and set user_supplied: false, or pass --calibration FILE when preparing.
name: Bebop indoor (template)
width: 1920
height: 1080
fx: 1920.0
fy: 1920.0
cx: 959.5
cy: 539.5
distortion: none
fps: 30.0
user_supplied: true
