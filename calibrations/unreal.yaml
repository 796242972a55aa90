# TEMPLATE (Unreal Engine render: set from your render camera's field of view): the resolution and frame rate are those of the paper's Table I; the intrinsics below are
# placeholders (focal length = width, centred principal point). Replace them with your own calibration of this
# camera (e.g. from OpenCV or Kalibr) and set user_supplied: false, or pass --calibration FILE when preparing.
name: Unreal forest (template)
width: 640
height: 480
fx: 640.0
fy: 640.0
cx: 319.5
cy: 239.5
distortion: none
fps: 30.0
user_supplied: true
