// harness-svo-driver: SVO 1.0 on a canonical sequence, headless.
//   harness-svo-driver input=DIR camera=camera.yaml out=DIR [max_fts=120] [grid_size=30] [quality_min_fts=50]
//                      [quality_max_drop_fts=40] [n_pyr_levels=3] [init_min_disparity=50]
//                      [pacing=lockstep|realtime] [speed=1] [idle_ratio=0]
// SVO's depth filter runs in its own thread (DepthFilter::startThread in FrameHandlerMono::initialize) and drops
// queued frames when it falls behind (addFrame keeps at most 3). pacing=lockstep (default) stops that thread right
// after construction, so DepthFilter takes its own synchronous path (addFrame -> updateSeeds, addKeyframe ->
// initializeSeeds in the caller's thread) and addImage returns with the frame fully processed. pacing=realtime
// keeps the thread and waits out the frame interval at speed x real time.
// Per frame: stage and tracking quality -> state; pose T_f_w.inverse() when the stage is STAGE_DEFAULT_FRAME and
// the quality is not insufficient (as the benchmark node). Also writes SVO's benchmark traj_estimate.txt.
#include <fstream>
#include <iostream>
#include <map>
#include <set>

#include <opencv2/imgcodecs.hpp>
#include <svo/config.h>
#include <svo/depth_filter.h>
#include <svo/feature.h>
#include <svo/frame.h>
#include <svo/frame_handler_mono.h>
#include <svo/map.h>
#include <svo/point.h>
#include <vikit/atan_camera.h>
#include <vikit/pinhole_camera.h>

#include "harness_driver.h"

static harness::Pose to_pose(const Sophus::SE3& T_w_f) {
    Eigen::Matrix3d R = T_w_f.rotation_matrix();
    Eigen::Vector3d t = T_w_f.translation();
    harness::Pose p;
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) p.R[r][c] = R(r, c);
        p.t[r] = t[r];
    }
    return p;
}

// The vikit camera parameters written by harness.calibration_io.to_svo_yaml ("key: value" lines).
static vk::AbstractCamera* load_camera(const std::string& path) {
    std::ifstream f(path.c_str());
    if (!f) throw std::runtime_error("cannot read " + path);
    std::map<std::string, std::string> kv;
    std::string line;
    while (std::getline(f, line)) {
        size_t c = line.find(':');
        if (c == std::string::npos || line[0] == '#') continue;
        std::string v = line.substr(c + 1);
        v.erase(0, v.find_first_not_of(" \t"));
        kv[line.substr(0, c)] = v;
    }
    struct Get {
        std::map<std::string, std::string>& kv;
        const std::string& path;
        double operator()(const std::string& k, bool required = true, double def = 0) const {
            std::map<std::string, std::string>::const_iterator it = kv.find(k);
            if (it == kv.end()) {
                if (required) throw std::runtime_error(path + ": missing " + k);
                return def;
            }
            return std::atof(it->second.c_str());
        }
    } get = {kv, path};
    std::string model = kv["cam_model"];
    double w = get("cam_width"), h = get("cam_height");
    if (model == "Pinhole")
        return new vk::PinholeCamera(w, h, get("cam_fx"), get("cam_fy"), get("cam_cx"), get("cam_cy"),
                                     get("cam_d0", false), get("cam_d1", false), get("cam_d2", false),
                                     get("cam_d3", false));
    if (model == "ATAN")
        return new vk::ATANCamera(w, h, get("cam_fx"), get("cam_fy"), get("cam_cx"), get("cam_cy"), get("cam_d0"));
    throw std::runtime_error(path + ": cam_model must be Pinhole or ATAN, got '" + model + "'");
}

int main(int argc, char** argv) {
    try {
        harness::Options opt(argc, argv);
        const std::string out = opt.str("out");
        harness::Sequence seq = harness::read_canonical(opt.str("input"));
        vk::AbstractCamera* cam = load_camera(opt.str("camera"));
        svo::Config::maxFts() = opt.integer("max_fts", 120);
        svo::Config::gridSize() = opt.integer("grid_size", 30);
        svo::Config::qualityMinFts() = opt.integer("quality_min_fts", 50);
        svo::Config::qualityMaxFtsDrop() = opt.integer("quality_max_drop_fts", 40);
        svo::Config::nPyrLevels() = opt.integer("n_pyr_levels", 3);
        svo::Config::initMinDisparity() = opt.num("init_min_disparity", 50);
        const harness::PacingOptions pacing(opt);
        opt.check_all_used();

        svo::FrameHandlerMono* vo = new svo::FrameHandlerMono(cam);
        if (pacing.pacing == harness::Pacing::lockstep) vo->depthFilter()->stopThread();
        vo->start();
        double slept_s = 0.0;
        harness::FramesWriter frames(out + "/driver_frames.csv");
        std::FILE* traj = std::fopen((out + "/traj_estimate.txt").c_str(), "w");
        if (!traj) throw std::runtime_error("cannot write traj_estimate.txt");
        harness::SegmentCounter segments;
        for (size_t i = 0; i < seq.images.size(); ++i) {
            cv::Mat im = cv::imread(seq.images[i], cv::IMREAD_GRAYSCALE);
            if (im.empty()) throw std::runtime_error("cannot read image " + seq.images[i]);
            std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
            vo->addImage(im, seq.timestamps_s[i]);
            double ms = harness::ms_since(t0);
            svo::FrameHandlerBase::Stage stage = vo->stage();
            svo::FrameHandlerBase::TrackingQuality quality = vo->trackingQuality();
            bool in_map = stage == svo::FrameHandlerBase::STAGE_DEFAULT_FRAME ||
                          stage == svo::FrameHandlerBase::STAGE_RELOCALIZING;
            int segment = segments.update(in_map);
            harness::State state = harness::State::not_initialised;
            if (stage == svo::FrameHandlerBase::STAGE_RELOCALIZING) state = harness::State::lost;
            if (stage == svo::FrameHandlerBase::STAGE_DEFAULT_FRAME)
                state = quality == svo::FrameHandlerBase::TRACKING_INSUFFICIENT ? harness::State::recently_lost
                                                                                 : harness::State::ok;
            int n_obs = static_cast<int>(vo->lastNumObservations());
            if (state == harness::State::ok && vo->lastFrame()) {
                Sophus::SE3 T_w_f = vo->lastFrame()->T_f_w_.inverse();
                harness::Pose pose = to_pose(T_w_f);
                frames.write(static_cast<int>(i), seq.timestamps_s[i], state, segment, n_obs, ms, &pose);
                Eigen::Quaterniond q = T_w_f.unit_quaternion();
                Eigen::Vector3d t = T_w_f.translation();
                std::fprintf(traj, "%.15f %.6f %.6f %.6f %.6f %.6f %.6f %.6f\n", seq.timestamps_s[i], t.x(), t.y(),
                             t.z(), q.x(), q.y(), q.z(), q.w());
                std::fflush(traj);
            } else {
                frames.write(static_cast<int>(i), seq.timestamps_s[i], state, segment, n_obs, ms, 0);
            }
            if (pacing.pacing == harness::Pacing::realtime)
                slept_s += harness::wait_realtime(seq, i, t0, ms, pacing.speed, pacing.idle_ratio);
        }
        std::fclose(traj);
        harness::IdleWait lockstep;  // nothing to wait for in lockstep: the depth filter ran in addImage
        lockstep.waited_s = slept_s;
        std::cout << lockstep.summary(pacing.pacing) << std::endl;

        std::vector<harness::StampedPose> kfs;
        std::vector<harness::Point> pts;
        std::set<int> seen;
        const std::list<svo::FramePtr>& keyframes = vo->map().keyframes_;
        for (std::list<svo::FramePtr>::const_iterator it = keyframes.begin(); it != keyframes.end(); ++it) {
            harness::StampedPose sp = {(*it)->timestamp_, to_pose((*it)->T_f_w_.inverse())};
            kfs.push_back(sp);
            for (svo::Features::const_iterator f = (*it)->fts_.begin(); f != (*it)->fts_.end(); ++f) {
                if ((*f)->point == NULL || !seen.insert((*f)->point->id_).second) continue;
                Eigen::Vector3d p = (*f)->point->pos_;
                harness::Point q = {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()),
                                    200, 200, 200};
                pts.push_back(q);
            }
        }
        std::sort(kfs.begin(), kfs.end(), [](const harness::StampedPose& a, const harness::StampedPose& b) { return a.t < b.t; });
        harness::write_tum(out + "/keyframes.tum", kfs);
        size_t n = harness::write_ply(out + "/points.ply", pts);
        std::cout << "harness: " << kfs.size() << " keyframes, " << n << " points" << std::endl;
        delete vo;
        delete cam;
    } catch (const std::exception& e) {
        std::cerr << "harness-svo-driver: error: " << e.what() << std::endl;
        return 2;
    }
    return 0;
}
