# TEMPLATE (Hillwood, Parrot AR.Drone: not public): the resolution and frame rate are those of the paper's Table I; the intrinsics below are
# placeholders (focal length = width, centred principal point). Replace them with your own calibration of this
# camera (e.g. from OpenCV or Kalibr) and set user_supplied: false, or pass --calibration FILE when preparing.
name: Hillwood AR.Drone (template)
width: 320
height: 240
fx: 320.0
fy: 320.0
cx: 159.5
cy: 119.5
distortion: none
fps: 15.0
user_supplied: true
