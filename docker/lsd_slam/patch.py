"""Scripted edits that make lsd_slam_core d1e6f0e build on Debian 12 without ROS: building-on-debian12.md §3.
Usage: python3 patch.py /src/lsd_slam/lsd_slam_core"""

import re
import sys
from pathlib import Path

sys.path.insert(0, "/src/harness/common")
from patchlib import Patcher, PatchError  # noqa: E402

root = Path(sys.argv[1])
p = Patcher(root)
# 1. Boost 1.74 bind placeholders (IndexThreadReduce.h is included by every user, DepthMap.cpp among them)
p.insert_after_first_include(
    "src/util/IndexThreadReduce.h", "#include <boost/bind/bind.hpp>\nusing namespace boost::placeholders;"
)
# 2. libstdc++ 12: allocator value_type must match the container's
p.sub("src/DataStructures/Frame.h", r"pair<\s*const\s+Frame\s*\*\s*,\s*Sim3\s*>", "pair<Frame* const, Sim3>")
p.sub(
    "src/GlobalMapping/KeyFrameGraph.h",
    r"(std::vector<\s*KFConstraintStruct\s*\*\s*,\s*Eigen::aligned_allocator<\s*)FramePoseStruct(\s*\*\s*>)",
    r"\1KFConstraintStruct\2",
)
p.sub("src/SlamSystem.cpp", r"(aligned_allocator<\s*(?:std::)?pair<\s*)Frame\s*\*\s*,\s*Sim3\s*>", r"\1Frame* const, Sim3>")


# 3. OpenCV 4 constants, wherever they occur in the core sources
def everywhere(pattern: str, repl: str) -> None:
    total = 0
    for f in sorted((root / "src").rglob("*")):
        if f.suffix not in (".cpp", ".h") or "/ROS/" in str(f):
            continue
        text = f.read_text(errors="surrogateescape")
        new, n = re.subn(pattern, repl, text)
        if n:
            f.write_text(new, errors="surrogateescape")
            total += n
    if total == 0:
        raise PatchError(f"patch: no occurrence of {pattern!r} in {root}/src")
    p.applied += 1


everywhere(r"\bCV_GRAY2RGB\b", "cv::COLOR_GRAY2RGB")
everywhere(r"\bCV_RGB2GRAY\b", "cv::COLOR_RGB2GRAY")
everywhere(r"\bCV_FONT_HERSHEY_SIMPLEX\b", "cv::FONT_HERSHEY_SIMPLEX")
everywhere(r"\bcvPoint\(", "cv::Point(")
# 4. Lockstep pacing: trackFrame(blockUntilMapped) waits for the mapping queue only; the driver also waits until
# the constraint search has taken and processed every new keyframe. A flag set while it searches one, and a public
# query of both queues.
p.sub("src/SlamSystem.h", r"(\n\tvoid trackFrame\(uchar\* image, unsigned int frameID, bool blockUntilMapped, double timestamp\);)",
      r"\1\n\n\t// harness: true when mapping has taken the last tracked frame and its keyframe request, and the constraint\n"
      r"\t// search has no new keyframe queued or in hand\n\tbool harnessBackEndIdle();\n\tbool harnessSearching = false;",
      max_count=1)
p.sub("src/SlamSystem.cpp", r"(\n(\s*)newKeyFrames\.pop_front\(\);)", r"\1\n\2harnessSearching = true;", max_count=1)
p.sub("src/SlamSystem.cpp", r"(\n(\s*)FrameMemory::getInstance\(\)\.pruneActiveFrames\(\);\s*\n\s*lock\.lock\(\);)",
      r"\1\n\2harnessSearching = false;", max_count=1)
p.sub("src/SlamSystem.cpp", r"(\nvoid SlamSystem::trackFrame\()",
      "\nbool SlamSystem::harnessBackEndIdle()\n{\n"
      "\tif(trackingIsGood)\n\t{\n"
      "\t\tif(createNewKeyFrame) return false;\n"
      "\t\tboost::unique_lock<boost::mutex> lock(unmappedTrackedFramesMutex);\n"
      "\t\tif(unmappedTrackedFrames.size() > 0) return false;\n"
      "\t}\n"
      "\tboost::unique_lock<boost::mutex> lock(newKeyFrameMutex);\n"
      "\treturn newKeyFrames.size() == 0 && !harnessSearching;\n}\n\\1",
      max_count=1)
p.done("LSD-SLAM")
