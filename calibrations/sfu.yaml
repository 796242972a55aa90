# TEMPLATE (SFU Mountain: use the per-sensor calibration shipped with the dataset): the resolution and frame rate are those of the paper's Table I; the intrinsics below are
# placeholders (focal length = width, centred principal point). Replace them with your own calibration of this
# camera (e.g. from OpenCV or Kalibr) and set user_supplied: false, or pass --calibration FILE when preparing.
name: SFU Mountain stereo left (template)
width: 752
height: 480
fx: 752.0
fy: 752.0
cx: 375.5
cy: 239.5
distortion: none
fps: 30.0
user_supplied: true
