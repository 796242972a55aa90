"""Scripted edits that make DSO 7b0c99f build on Debian 12 (Boost 1.74, OpenCV 4.6): Debian 12 fixes.
Usage: python3 patch.py /src/dso"""

import sys
from pathlib import Path

sys.path.insert(0, "/src/harness/common")
from patchlib import Patcher  # noqa: E402

p = Patcher(Path(sys.argv[1]))
# 1. Boost 1.74 no longer injects the bind placeholders globally; every user includes IndexThreadReduce.h
p.insert_after_first_include(
    "src/util/IndexThreadReduce.h", "#include <boost/bind/bind.hpp>\nusing namespace boost::placeholders;"
)
# 2. OpenCV 4 constants
for old, new in (("CV_LOAD_IMAGE_GRAYSCALE", "cv::IMREAD_GRAYSCALE"), ("CV_LOAD_IMAGE_UNCHANGED", "cv::IMREAD_UNCHANGED"),
                 ("CV_LOAD_IMAGE_COLOR", "cv::IMREAD_COLOR")):  # fmt: skip
    p.sub("src/IOWrapper/OpenCV/ImageRW_OpenCV.cpp", rf"\b{old}\b", new)
# 3. no debug info: -g makes libdso.a 332 MB and the build slower, and the image keeps no debugger
p.sub("CMakeLists.txt", r"-O3 -g -std=c\+\+0x", "-O3 -std=c++0x")
p.done("DSO")
