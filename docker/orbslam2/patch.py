"""Scripted edits that make ORB-SLAM2 f2e6f51 build on Debian 12 (OpenCV 4.6, Eigen 3.4, gcc 12) without Pangolin.

Every edit must apply (patchlib), or the build stops naming it.
Usage: python3 patch.py /src/ORB_SLAM2
"""

import sys
from pathlib import Path

sys.path.insert(0, "/src/harness/common")
from patchlib import Patcher  # noqa: E402

root = Path(sys.argv[1])
p = Patcher(root)
# 1. OpenCV 4's version file refuses "3.0" requests (bundled DBoW2; the library itself is built by our CMakeLists)
p.sub("Thirdparty/DBoW2/CMakeLists.txt", r"find_package\(OpenCV 3\.0 QUIET\)", "find_package(OpenCV QUIET)")
# 2. <opencv/cv.h> is gone in OpenCV 4
p.replace(
    "include/ORBextractor.h",
    "#include <opencv/cv.h>",
    "#include <opencv2/core/core.hpp>\n#include <opencv2/imgproc/imgproc.hpp>\n#include <opencv2/features2d/features2d.hpp>",
)
# 3. the legacy C API of PnPsolver is still shipped, in core_c.h
p.insert_after_first_include("include/PnPsolver.h", "#include <opencv2/core/core_c.h>")
# 4. renamed OpenCV constants
for old in ("CV_RGB2GRAY", "CV_BGR2GRAY", "CV_RGBA2GRAY", "CV_BGRA2GRAY"):
    p.sub("src/Tracking.cc", rf"\b{old}\b", "cv::COLOR_" + old[3:])
p.sub("src/FrameDrawer.cc", r"\bCV_GRAY2BGR\b", "cv::COLOR_GRAY2BGR")
p.sub("src/Sim3Solver.cc", r"\bCV_REDUCE_SUM\b", "cv::REDUCE_SUM")
# 5. usleep needs <unistd.h>
p.insert_after_first_include("include/System.h", "#include <unistd.h>")
# 6. libstdc++ 12: the map's allocator must have the map's value_type
p.sub("include/LoopClosing.h", r"std::pair<\s*const\s+KeyFrame\s*\*\s*,\s*g2o::Sim3\s*>", "std::pair<KeyFrame* const, g2o::Sim3>")
# 7. (examples are not built) 8. g2o must be C++11 like ORB-SLAM2 (C++17 aligned new against C++11 class new is a
# double free in BundleAdjustment): set on its cmake command line and checked after the build.
# Viewer compiled out: guard every Pangolin line outside Viewer.cc / MapDrawer.cc (replaced by nodraw.cc).
p.sub("include/MapDrawer.h", r"^([^\n]*pangolin[^\n]*)$", r"#ifndef ORB_SLAM2_NO_VIEWER\n\1\n#endif", min_count=2)
# System.cc: the Pangolin include, and the two-line `if(mpViewer) pangolin::BindToContext(...)` of Shutdown()
# together (guarding only the call would leave the `if` without a body).
p.sub("src/System.cc", r"^(#include <pangolin/pangolin\.h>)$", r"#ifndef ORB_SLAM2_NO_VIEWER\n\1\n#endif", min_count=1,
      max_count=1)
p.sub("src/System.cc", r"^([ \t]*if\s*\(\s*mpViewer\s*\)\s*\n[ \t]*pangolin::BindToContext\([^\n]*\);)$",
      r"#ifndef ORB_SLAM2_NO_VIEWER\n\1\n#endif", min_count=1, max_count=1)
for f in sorted((root / "src").glob("*.cc")) + sorted((root / "include").glob("*.h")):
    rel = str(f.relative_to(root))
    if rel in ("src/Viewer.cc", "src/MapDrawer.cc", "include/MapDrawer.h", "src/System.cc"):
        continue
    if "pangolin" in f.read_text(errors="replace"):
        p.sub(rel, r"^([^\n]*pangolin[^\n]*)$", r"#ifndef ORB_SLAM2_NO_VIEWER\n\1\n#endif")
# The driver needs the map and, for lockstep pacing, the local mapper (both private members of System): public
# accessors.
p.sub("include/System.h", r"^(\s*)public:\s*$",
      r"\1public:\n    Map* HarnessMap() { return mpMap; }\n    LocalMapping* HarnessLocalMapper() { return mpLocalMapper; }",
      max_count=1)
p.done("ORB-SLAM2")
