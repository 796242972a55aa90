"""Scripted edits that make SVO 1.0 (rpg_svo d616106, vikit_common 10871da, fast 1153981, Sophus a621ff) build
and run on Debian 12 without ROS. Usage: python3 patch.py /src"""

import sys
from pathlib import Path

sys.path.insert(0, "/src/harness/common")
from patchlib import Patcher  # noqa: E402

src = Path(sys.argv[1])
# Sophus a621ff: std::complex::real() returns by value since C++11
p = Patcher(src / "Sophus")
p.sub("sophus/so2.cpp", r"unit_complex_\.real\(\)\s*=\s*1\.\s*;", "unit_complex_.real(1.);")
p.sub("sophus/so2.cpp", r"unit_complex_\.imag\(\)\s*=\s*0\.\s*;", "unit_complex_.imag(0.);")
p.done("Sophus")
# fast: gcc 12 defaults to C++17, which has no 'register' (and fast builds with -Werror); its CMAKE_CXX_FLAGS must
# keep the command line's (the portable -march)
p = Patcher(src / "fast")
p.sub("src/faster_corner_10_sse.cpp", r"\bregister\s+", "")
p.sub("CMakeLists.txt", r'SET\(CMAKE_CXX_FLAGS "-Wall -Werror', 'SET(CMAKE_CXX_FLAGS "${CMAKE_CXX_FLAGS} -Wall -Werror', max_count=1)
p.done("fast")
# vikit_common: no ROS, OpenCV 4 constants (its -march=native becomes the image's baseline, like Sophus's: march.py)
p = Patcher(src / "rpg_vikit" / "vikit_common")
p.sub("CMakeLists.txt", r"SET\(USE_ROS TRUE\)", "SET(USE_ROS FALSE)")
p.sub("src/pinhole_camera.cpp", r"\bCV_INTER_LINEAR\b", "cv::INTER_LINEAR")
p.sub("src/img_align.cpp", r"\bCV_WINDOW_AUTOSIZE\b", "cv::WINDOW_AUTOSIZE")
p.sub("src/homography.cpp", r"\bCV_RANSAC\b", "cv::RANSAC")
p.done("vikit_common")
# svo: no ROS, OpenCV 4 constants, Boost 1.74 placeholders
p = Patcher(src / "rpg_svo" / "svo")
p.sub("CMakeLists.txt", r"SET\(USE_ROS TRUE\)", "SET(USE_ROS FALSE)")
p.sub("src/sparse_img_align.cpp", r"\bCV_WINDOW_AUTOSIZE\b", "cv::WINDOW_AUTOSIZE")
p.insert_after_first_include(
    "src/frame_handler_mono.cpp", "#include <boost/bind/bind.hpp>\nusing namespace boost::placeholders;"
)
p.sub("test/test_feature_detection.cpp", r"\bCV_GRAY2RGB\b", "cv::COLOR_GRAY2RGB")
p.done("svo")
