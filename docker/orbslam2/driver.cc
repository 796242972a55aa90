// harness-orbslam2-driver: ORB-SLAM2 monocular on a canonical sequence, headless.
//   harness-orbslam2-driver vocab=ORBvoc.txt settings=settings.yaml input=DIR out=DIR
//                           [pacing=lockstep|realtime] [speed=1] [idle_ratio=0]
// Local mapping and loop closing run in their own threads. pacing=lockstep (default) feeds the next frame only when
// local mapping has taken every queued keyframe and is idle again (LocalMapping::AcceptKeyFrames() with an empty
// queue: the state Tracking::NeedNewKeyFrame reads), so the map a frame is tracked against never depends on the
// machine's speed. pacing=realtime feeds frames at speed x their real rate (speed=0: as fast as tracking returns),
// as upstream's mono examples do: a tracker that outruns local mapping loses the map.
// Writes driver_frames.csv (every frame: TrackMonocular's pose, GetTrackingState, tracked map points),
// keyframes.tum and points.ply from the final map, and ORB-SLAM2's own KeyFrameTrajectory.txt.
#include <algorithm>
#include <chrono>
#include <iostream>
#include <thread>

#include <opencv2/imgcodecs.hpp>

#include "KeyFrame.h"
#include "LocalMapping.h"
#include "Map.h"
#include "MapPoint.h"
#include "System.h"
#include "Tracking.h"
#include "harness_driver.h"

using harness::State;

static harness::Pose pose_from_Tcw(const cv::Mat& Tcw) {
    double m[16];
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) m[r * 4 + c] = Tcw.at<float>(r, c);
    return harness::pose_from_inverse_rowmajor(m);
}

static bool kf_less(ORB_SLAM2::KeyFrame* a, ORB_SLAM2::KeyFrame* b) { return a->mnId < b->mnId; }

int main(int argc, char** argv) {
    try {
        harness::Options opt(argc, argv);
        const std::string vocab = opt.str("vocab"), settings = opt.str("settings"), out = opt.str("out");
        harness::Sequence seq = harness::read_canonical(opt.str("input"));
        const harness::PacingOptions pacing(opt);
        opt.check_all_used();

        ORB_SLAM2::System slam(vocab, settings, ORB_SLAM2::System::MONOCULAR, false);
        harness::FramesWriter frames(out + "/driver_frames.csv");
        harness::SegmentCounter segments;
        ORB_SLAM2::LocalMapping* mapper = slam.HarnessLocalMapper();
        harness::IdleWait lockstep;
        double slept_s = 0.0;
        for (size_t i = 0; i < seq.images.size(); ++i) {
            cv::Mat im = cv::imread(seq.images[i], cv::IMREAD_UNCHANGED);
            if (im.empty()) throw std::runtime_error("cannot read image " + seq.images[i]);
            std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
            cv::Mat Tcw = slam.TrackMonocular(im, seq.timestamps_s[i]);
            double ms = harness::ms_since(t0);
            int st = slam.GetTrackingState();
            State state = st == ORB_SLAM2::Tracking::OK     ? State::ok
                          : st == ORB_SLAM2::Tracking::LOST ? State::lost
                                                            : State::not_initialised;
            int segment = segments.update(st == ORB_SLAM2::Tracking::OK || st == ORB_SLAM2::Tracking::LOST);
            std::vector<ORB_SLAM2::MapPoint*> tracked = slam.GetTrackedMapPoints();
            int n_tracked = 0;
            for (size_t k = 0; k < tracked.size(); ++k) n_tracked += tracked[k] != 0;
            if (!Tcw.empty() && state == State::ok) {
                harness::Pose pose = pose_from_Tcw(Tcw);
                frames.write(static_cast<int>(i), seq.timestamps_s[i], state, segment, n_tracked, ms, &pose);
            } else {
                frames.write(static_cast<int>(i), seq.timestamps_s[i], state, segment, n_tracked, ms, 0);
            }
            if (pacing.pacing == harness::Pacing::lockstep)
                lockstep([mapper]() { return mapper->AcceptKeyFrames() && mapper->KeyframesInQueue() == 0; });
            else  // wait out the frame interval (mono_tum.cc), at least idle_ratio x ms
                slept_s += harness::wait_realtime(seq, i, t0, ms, pacing.speed, pacing.idle_ratio);
        }
        lockstep.waited_s += slept_s;
        std::cout << lockstep.summary(pacing.pacing) << std::endl;
        slam.Shutdown();
        slam.SaveKeyFrameTrajectoryTUM(out + "/KeyFrameTrajectory.txt");

        ORB_SLAM2::Map* map = slam.HarnessMap();
        std::vector<ORB_SLAM2::KeyFrame*> kfs = map->GetAllKeyFrames();
        std::sort(kfs.begin(), kfs.end(), kf_less);
        std::vector<harness::StampedPose> kf_poses;
        for (size_t k = 0; k < kfs.size(); ++k) {
            if (kfs[k]->isBad()) continue;
            harness::StampedPose sp = {kfs[k]->mTimeStamp, pose_from_Tcw(kfs[k]->GetPose())};
            kf_poses.push_back(sp);
        }
        harness::write_tum(out + "/keyframes.tum", kf_poses);
        std::vector<ORB_SLAM2::MapPoint*> mps = map->GetAllMapPoints();
        std::vector<harness::Point> pts;
        for (size_t k = 0; k < mps.size(); ++k) {
            if (mps[k]->isBad()) continue;
            cv::Mat p = mps[k]->GetWorldPos();
            harness::Point q = {p.at<float>(0), p.at<float>(1), p.at<float>(2), 200, 200, 200};
            pts.push_back(q);
        }
        size_t n = harness::write_ply(out + "/points.ply", pts);
        std::cout << "harness: " << seq.images.size() << " frames, " << kf_poses.size() << " keyframes, " << n
                  << " map points" << std::endl;
    } catch (const std::exception& e) {
        std::cerr << "harness-orbslam2-driver: error: " << e.what() << std::endl;
        return 2;
    }
    return 0;
}
